"""One evaluator from the posture to the canonical blocks: the posture kinematics (a
``PostureBlocks`` of ``fundamental.robots.posture``, used here only through its attributes)
composed with a canonical form's lowering into one CasADi function, whose C ``emit`` writes
as it writes any evaluator.

The blocks the kinematics produce (G, J, Q, U, ...) stop being inputs; the posture inputs
(q, the object or base pose, f_0) take their place, and the stiffnesses and synergies stay
inputs. Blocks may be outputs too (``blocks=("G", "J")``), beside the maps. The test program's
reference is computed the other way: the blocks by the toolkit's numeric path (pinocchio, the
screws) at a posture near the reference, then the symbolic canonical form on them.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from fundamental.checks import progress
from fundamental.errors import ParameterError

from . import graph
from .graph import InputSpec, OutputSpec

QUATERNION_MIN = 1e-6  # robots.posture.QUATERNION_MIN (codegen does not import the robots: a test keeps them equal)
PERTURBATION = 0.02  # rad (and m of the object or base pose): the test posture's distance from the reference


def sizes_of(cf, kinematics, sizes) -> dict:
    """The sizes the kinematics fix (n_c, n_q, n_s read off the blocks and parameters); sizes
    given must agree with them."""
    found = {}
    for b, value in {**kinematics.blocks, **kinematics.parameters}.items():
        p = cf.system.parameters.get(b)
        if p is None:
            continue
        for dim, n in zip((p.rows, p.cols), value.shape, strict=True):
            if getattr(dim, "is_Symbol", False):
                found.setdefault(str(dim), int(n))
    for k, v in (sizes or {}).items():
        if k in found and v != found[k]:
            raise ParameterError(f"sizes: {k}={v} given, but the {kinematics.kind} kinematics have {k}={found[k]}")
    return {**found, **(sizes or {})}


def check(cf, kinematics, structure: dict, blocks) -> list:
    """The produced blocks, after checking that the kinematics fit this canonical form: every
    produced block a parameter of the system, none declared with a structure, requested block
    outputs among those produced."""
    params = cf.system.parameters
    produced = [b for b in kinematics.blocks if b in params]
    if not produced:
        raise ParameterError(f"the {kinematics.kind} kinematics produce {sorted(kinematics.blocks)}, none of which is "
                             f"a parameter of {cf.system.title} ({sorted(params)})")
    declared = sorted(b for b in produced if structure.get(b, "dense") != "dense")
    if declared:
        raise ParameterError(f"structure: {declared} are computed from the posture and cannot be declared "
                             f"{[structure[b] for b in declared]}; declare only the other inputs")
    unknown = sorted(set(blocks) - set(kinematics.blocks))
    if unknown:
        raise ParameterError(f"blocks: {unknown} are not produced by the {kinematics.kind} kinematics; "
                             f"they produce {sorted(kinematics.blocks)}")
    return produced


def compose(fn: ca.Function, spec, kinematics, produced: list, blocks) -> tuple:
    """The evaluator's function of (posture inputs, remaining inputs) and its Spec."""
    X = ca.SX if spec.shape == "sx" else ca.MX
    posture = [X.sym(i.name, i.rows) for i in kinematics.inputs]
    rest = [i for i in spec.inputs if i.name not in produced]
    rest_syms = {i.name: X.sym(i.name, i.sparsity) for i in rest}
    wanted = list(dict.fromkeys([*produced, *blocks]))
    made = dict(zip(wanted, kinematics.function(wanted).call(posture), strict=True))
    core = fn.call([made[i.name] if i.name in produced else rest_syms[i.name] for i in spec.inputs])
    n_maps = len(spec.outputs)
    outs = core[:n_maps] + [ca.densify(made[b]) for b in blocks] + core[n_maps:]
    inputs = [InputSpec(i.name, i.rows, 1, "dense", i.meaning, getattr(i, "quaternion", None))
              for i in kinematics.inputs] + rest
    names = [o.name for o in spec.outputs]
    c_names = [i.name for i in inputs] + names + [block_name(b) for b in blocks]
    clash = sorted({n for n in c_names if [m.upper() for m in c_names].count(n.upper()) > 1})
    if clash:  # the header's size macros are upper case: q and Q would define one macro twice
        raise ParameterError(f"inputs and outputs {clash} would share a C name; rename the evaluator's outputs")
    opts = {"cse": True} if X is ca.SX else {}
    composed = ca.Function(fn.name(), posture + [rest_syms[i.name] for i in rest], outs,
                           [i.name for i in inputs], names + [block_name(b) for b in blocks] + list(graph.HEALTH), opts)
    block_specs = [OutputSpec(block_name(b), b, "", *kinematics.blocks[b].shape, "", kinematics.meanings[b]) for b in blocks]
    title = f"{spec.title}, from the posture ({', '.join(kinematics.names)})"
    return composed, dataclasses.replace(spec, title=title, inputs=inputs, outputs=spec.outputs + block_specs)


# Composed with the kinematics, the flattened code is far smaller than the canonical form's alone
# (the blocks' zeros are known: TALOS feet and hands 510k instructions before, 191k after), but on
# a microcontroller, which the folder is for, flattened code is the larger: the Allegro posture
# evaluator (114k instructions) is 1.01 MB of Cortex-M7 text flattened (in parts, codegen.split)
# against 0.61 MB as kernel calls, for about the same stack (5.5 and 6.7 kB), the same host time
# per call (45 us) and compile times (15 and 18 s host, 20 and 23 s cross); the kernel calls need
# a larger work buffer (92 against 25 kB of RAM), a smaller cost than 400 kB of flash on parts that
# have two to four times more flash than RAM. The loop kernels (``kernel``, codegen.kernels) beat
# both there: 0.17 MB of Cortex-M7 text, 65 kB of work, 21 us a call (CPU time; flattened and
# kernel calls 62 and 66 us, measured side by side), a 6 s host build (26 and 16 s) and a 7 s cross
# build (34 and 30 s). ``auto`` flattens up to this size (some 450 kB of text), as for a canonical
# form (emit.AUTO_SX_LIMIT); larger ones are loop kernels, and ``shape="sx"`` or ``"mx"`` still
# give the others.
POSTURE_SX_LIMIT = 50_000
LARGE = "kernel"  # auto's shape past the limit


def build(cf, sizes: dict, structure: dict, outputs, shape: str, name: str, kinematics, produced: list,
          blocks, say=None) -> tuple:
    """The composed function and Spec in the requested shape; ``auto`` flattens unless the
    composed code exceeds ``POSTURE_SX_LIMIT`` instructions. ``say`` is told each lowering."""
    if shape not in graph.SHAPES:
        raise ParameterError(f"shape must be one of {graph.SHAPES}, got {shape!r}")
    say = progress(say)

    def composed(to):
        say(f"lowering the canonical form to CasADi ({graph.SHAPE_WORDS[to]}), composed with the {kinematics.kind} "
            "kinematics")
        return compose(*graph.build(cf, sizes, structure, outputs, to, name), kinematics, produced, blocks)

    fn, spec = composed(shape if shape in ("mx", "kernel") else "sx")
    if shape == "auto" and fn.n_instructions() > POSTURE_SX_LIMIT:
        say(f"flattened it is {fn.n_instructions()} instructions, over {POSTURE_SX_LIMIT}")
        fn, spec = composed(LARGE)
    return fn, spec


def block_name(block: str) -> str:
    """The C name of a block output (``block_Q``: the input ``q`` and the output ``Q`` would
    share the header's upper-case size macro)."""
    return f"block_{block}"


def test_posture(kinematics, seed: int) -> dict:
    """The test program's posture: the reference moved by the seed's perturbation (the forces stay
    those of the reference)."""
    rng = np.random.default_rng(seed)
    given = {}
    for i in kinematics.inputs:
        v = np.array(kinematics.reference[i.name], dtype=float)
        if i.name != "f_0":
            v = v + PERTURBATION * rng.standard_normal(v.shape)
        given[i.name] = v
    return given


def test_values(cf, spec, kinematics, seed: int) -> tuple[dict, dict]:
    """The test program's inputs (a posture near the reference, by seed) and its expected
    outputs, by the numeric path: the blocks from pinocchio or the screws, the maps from the
    symbolic canonical form on them."""
    given = test_posture(kinematics, seed)
    params = {**kinematics.parameters, **kinematics.numeric(**given)}
    values = kinematics.evaluator_params([i.name for i in spec.inputs], **given)
    maps = cf.evaluate({k: v for k, v in params.items() if k in cf.system.parameters})
    expected = {o.name: np.asarray(params[o.out] if o.inp == "" else maps.map(o.out, o.inp), dtype=float)
                for o in spec.outputs}
    return values, expected
