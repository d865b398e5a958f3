"""C sources from CasADi and the templates: one .c and one .h per evaluator, a test program
with values computed in Python at generation time, CMakeLists.txt, a Makefile and a README.

CasADi writes the numerical core; this module tidies it into a self-contained C99 translation
unit (static helpers, a name prefix, no exported CasADi API, unused parameters cast away) and
the templates wrap it in the documented entry points. Same inputs, same bytes.
"""

from __future__ import annotations

import keyword
import re
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from fundamental.checks import IDENTIFIER, MAX_IDENTIFIER, MAX_MAGNITUDE, arguments, identifier
from fundamental.checks import progress as check_progress
from fundamental.core.dense import numeric_canonical_form
from fundamental.core.gerome import check_inputs
from fundamental.core.maps import Maps
from fundamental.core.params import random_params
from fundamental.core.sizes import size_values
from fundamental.core.tolerance import ACCURACY_RTOL, C_PIVOT_RTOL, RESIDUAL_RTOL, STRUCTURE_RTOL, SYMMETRY_RTOL
from fundamental.errors import ParameterError, SingularPivot
from fundamental.templating import render
from fundamental.version import __version__

from . import estimate, footprint, graph, kernels, layout, posture, split
from . import forces as force_stage
from .folder import MANIFEST_VERSION, check_out_dir, write_atomically
from .toolchain import OPT

# Above this many SX instructions flattened code bloats: gcc -O2 took 2 s for 13k, 9 s for 52k
# and 21 s for 73k instructions here (benchmarks/evaluate.py; -O1, which flattened code is
# compiled with, about a third of that); use compact kernel calls.
AUTO_SX_LIMIT = 50_000
AUTO_ESTIMATE_MARGIN = 8
# The accuracy estimate's growth factor g (g * eps * sum of the kappas): this many times the order
# of the largest factorization, at least ACCURACY_GROWTH_LEAST (calibrated: tests/test_three_way.py)
ACCURACY_GROWTH_PER_ORDER = 10
ACCURACY_GROWTH_LEAST = 10
# The smallest nonzero input magnitude the C takes: below it products underflow (all stiffnesses
# times 1e-110 gave C_g 99% off with status 0; times 1e-100 it is right to 1e-14: benchmarks and
# tests/c_codegen/test_units_range.py). The Python paths scale their units and take it.
C_MIN_MAGNITUDE = 1e-100
C_KEYWORDS = set("""auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union unsigned void
volatile while _Bool _Complex _Imaginary""".split())



# Target names CMake reserves (its policy CMP0037), lower-cased: a library named so does not configure
CMAKE_RESERVED = {"all", "clean", "help", "install", "test", "package", "package_source", "edit_cache",
                  "rebuild_cache", "list_install_components", "install_local", "install_strip", "all_build",
                  "zero_check", "run_tests"}


def check_name(name: str) -> str:
    """A valid, non-reserved C identifier, refused (with a suggestion) otherwise."""
    if not isinstance(name, str) or len(name) > MAX_IDENTIFIER:
        identifier(name, "name")  # refused with the bound (a file system limit otherwise, as a raw OSError)
    if name.lower() in CMAKE_RESERVED:
        raise ParameterError(f"name {name!r} is a target name CMake reserves (the folder's CMakeLists.txt would not "
                             f"configure); try {name + '_ev'!r}")
    ok = IDENTIFIER.match(name) and name not in C_KEYWORDS
    if not ok or name.startswith("casadi") or keyword.iskeyword(name):
        suggestion = re.sub(r"[^A-Za-z0-9_]", "_", name or "evaluator").lstrip("_0123456789") or "evaluator"
        if suggestion in C_KEYWORDS or suggestion.startswith("casadi"):
            suggestion = "fge_" + suggestion
        raise ParameterError(f"name {name!r} is not a valid C identifier for the evaluator "
                             f"(letters, digits, underscores, starting with a letter; no C keyword); "
                             f"try {suggestion!r}")
    return name


def choose_shape(cf, sizes, structure, outputs, shape, name, say=None):
    """Build the graph in the requested shape; ``auto`` keeps SX unless it is too large (then the
    loop kernels, ``posture.LARGE``: at Allegro's and 4 times its sizes 5 to 8 times faster than
    kernel calls, benchmarks/evaluate.py). ``say`` is told each lowering as it begins."""
    if shape not in graph.SHAPES:
        raise ParameterError(f"shape must be one of {graph.SHAPES}, got {shape!r}")
    say = check_progress(say)

    def lowered(to):
        say(f"lowering the canonical form to CasADi ({graph.SHAPE_WORDS[to]})")
        return graph.build(cf, sizes, structure, outputs, to, name)

    if shape in ("sx", "mx", "kernel"):
        return lowered(shape)
    # The flop estimate is within a factor 0.15-1.2 of the SX instruction count (measured on the
    # grasp and humanoid stacks): far from the limit it decides alone, near it the graph is built
    # and counted. A large system is never flattened just to learn that it is too large.
    estimate = graph.estimated_flops(cf, sizes, structure, outputs)
    if estimate > AUTO_ESTIMATE_MARGIN * AUTO_SX_LIMIT:
        return lowered(posture.LARGE)
    fn, spec = lowered("sx")
    if estimate >= AUTO_SX_LIMIT / AUTO_ESTIMATE_MARGIN and fn.n_instructions() > AUTO_SX_LIMIT:
        say(f"flattened it is {fn.n_instructions()} instructions, over {AUTO_SX_LIMIT}")
        return lowered(posture.LARGE)
    return fn, spec


def core_source(fn: ca.Function, prefix: str, shape: str = "sx") -> tuple[str, int]:
    """CasADi's C for ``fn``, tidied into static functions (with the ``kernel`` shape's kernels,
    kernels.rewrite); returns (code, top function index)."""
    cg = ca.CodeGenerator(f"{prefix}core.c", {"with_header": False, "with_export": False, "verbose": False,
                                              "casadi_int": "int", "casadi_real": "double", "main": False,
                                              "mex": False, "cpp": False, "indent": 2})
    cg.add(fn)
    src = cg.dump()
    api = re.search(rf"^int {re.escape(fn.name())}\(const casadi_real\*\* arg.*?\n\}}\n", src, flags=re.M | re.S)
    top = int(re.search(r"return casadi_f(\d+)\(arg, res, iw, w, mem\);", api.group(0)).group(1))
    src = src[:api.start()]
    src = re.sub(r"/\* Configuration this file was compiled with \*/.*?(?=\nstatic const|\n/\*)", "", src,
                 flags=re.S)
    src = re.sub(r"^(casadi_real|casadi_int|void|int) (casadi_\w+\()", r"static \1 \2", src, flags=re.M)
    src = re.sub(r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                 r"casadi_real\* w, int mem\) \{\n)", r"\1  (void)arg; (void)res; (void)iw; (void)w; (void)mem;\n",
                 src)
    if shape == "kernel":
        src = kernels.rewrite(src, prefix)
    keep = f"casadi_f{top}"  # called by the template's entry point, not in the core itself
    src = _drop_unused_constants(_drop_unused_functions(_drop_unused_constants(src), keep))
    return split.split_core(src, prefix).rstrip() + "\n", top


def _drop_unused_functions(src: str, keep: str) -> str:
    """CasADi's runtime brings helpers (e.g. of its QR solver) that this evaluator never calls;
    static and unused, they would fail -Werror. Drop them, until none is left."""
    while True:
        for m in re.finditer(r"^static [\w *]+?\b(casadi_\w+)\(", src, flags=re.M):
            name = m.group(1)
            if name == keep or len(re.findall(rf"\b{name}\b", src)) > 2:  # more than #define and definition
                continue
            body = src.index("{", m.end())
            depth, i = 0, body
            while True:
                depth += {"{": 1, "}": -1}.get(src[i], 0)
                i += 1
                if depth == 0:
                    break
            src = src[:m.start()] + src[i:].lstrip("\n")
            src = re.sub(rf"^#define {name} CASADI_PREFIX\(\w+\)\n", "", src, flags=re.M)
            break
        else:
            return src


def _drop_unused_constants(src: str) -> str:
    """Sparsity patterns CasADi wrote for its (dropped) introspection API are unused here."""
    for m in list(re.finditer(r"^static const casadi_(?:int|real) (casadi_\w+)\[\d+\] =[^;]*;\n", src, flags=re.M)):
        name = m.group(1)
        uses = len(re.findall(rf"\b{name}\b", src))
        if uses <= 2:  # its #define and its declaration
            src = src.replace(m.group(0), "")
            src = re.sub(rf"^#define {name} CASADI_PREFIX\(\w+\)\n", "", src, flags=re.M)
    return src


def singular_inputs(cf, spec) -> list:
    """The inputs of the row that pivots the first floating body's displacement (the object's,
    or the base's): zeroed, nothing holds the body, and the test program checks that this
    instance returns the error code."""
    import sympy as sp

    body = cf.system.bodies[0][0] if cf.system.bodies else None
    row = next((s.row for s in cf.steps if s.column == body), None)
    names = {x.name for (e, _), b in cf.system.blocks.items() if e == row
             for x in b.free_symbols if isinstance(x, sp.MatrixSymbol)}
    return [i.name for i in spec.inputs if i.name in names]


def test_instance(cf, spec, structure, seed: int) -> dict:
    """Random admissible parameters shaped by the declared structure."""
    sizes = {k: v for k, v in spec.sizes.items() if k not in cf.system.fixed_sizes}
    p = random_params(cf.system, sizes, np.random.default_rng(seed))
    for name, kind in structure.items():
        if kind == "diagonal":
            p[name] = np.diag(np.abs(np.diag(p[name])) + 0.5)
        elif kind == "zero":
            p[name] = np.zeros_like(p[name])
    return p


def pack_stack(spec_input, a: np.ndarray) -> np.ndarray:
    """The values the C entry point reads for a stack of instances of one input (count x
    values): the nonzeros of its pattern, column-major."""
    if spec_input.structure == "diagonal":
        return np.diagonal(a, axis1=1, axis2=2)
    if spec_input.structure == "symmetric":
        cols, rows = np.triu_indices(spec_input.rows)  # column-major lower triangle: row >= col, by column
        return a[:, rows, cols]
    return np.swapaxes(a, 1, 2).reshape(a.shape[0], -1)


def pack(spec_input, a: np.ndarray) -> np.ndarray:
    """``pack_stack`` for one instance."""
    return pack_stack(spec_input, np.asarray(a)[None])[0]


def c_array(values) -> str:
    """Values as a C initializer list (round-trip exact reprs)."""
    return ", ".join(repr(float(v)) for v in np.ravel(values)) or "0.0"


@arguments()
def generate(cf, sizes: dict | None = None, structure: dict | None = None, outputs="named", name: str | None = None,
             out_dir=None, shape: str = "auto", seed: int = 0, force: bool = False, command: str | None = None,
             kinematics=None, blocks=(), forces: str | None = None, cone: str | None = None, facets: int | None = None,
             mu: float | None = None, f_min: float | None = None, torsion: float | None = None,
             f_max: float | None = None, progress=None) -> Path:
    """Write a C evaluator of ``cf`` at the given sizes into ``out_dir`` and return its path.

    Args:
        cf: the canonical form (``fundamental.canonical_form``).
        sizes: an integer for every size symbol (``{"n_c": 12, "n_q": 16, "n_s": 2}``).
        structure: parameter -> ``dense``, ``diagonal``, ``symmetric`` or ``zero`` (default dense).
        outputs: ``named`` (the named blocks), ``all``, or ``out:inp`` pairs.
        name: the C identifier prefix of the evaluator; default from the model (``default_name``),
            so that two folders can be linked into one firmware.
        out_dir: the folder to write (required; refused if it holds files the generator did not
            write, unless ``force``).
        shape: ``sx`` (flattened scalar code), ``mx`` (kernel calls), ``kernel`` (loop kernels of
            fixed sizes that a compiler vectorizes: codegen.kernels), ``auto`` (sx unless too large;
            with kinematics, judged on the composed code: ``posture.POSTURE_SX_LIMIT``).
        seed: the seed of the test program's reference instance.
        force: write into a folder holding other files.
        command: how the evaluator was made, for the banner (default: this call).
        kinematics: a ``fundamental.robots.posture.PostureBlocks`` (``grasp_blocks(grasp)``,
            ``humanoid_blocks(stance)``): the evaluator then starts from the posture (q, the
            object or base pose, f_0) and computes the blocks it produces itself; ``sizes``
            default to the robot's.
        blocks: produced blocks to output beside the maps (``("G", "J")``), with kinematics.
        forces: the force stage's objective, ``min_norm`` (the smallest forces) or ``margin`` (the
            largest smallest margin), with a humanoid's or a spatial grasp's kinematics: the folder
            then holds ``<name>_forces.h`` / ``.c`` (posture blocks to contact forces: the basis of
            range R_f in ker G_b and the optimum, ``min_norm`` over pyramids by the vendored DAQP,
            whose sources and licence the folder carries, every other pair by the folder's own
            interior point: docs/theory/forces.md) and their test program. The map
            R_f (f:q_r; a grasp with synergies f:sigma_r) and the equilibrium block (a stance's
            G_b, a grasp's G), which the stage reads, are added to the outputs if they are not
            asked for. A grasp's forces are the hand's on the object in the contact frames, each
            contact pushing along its inward normal (``Grasp.inward_normals``).
        cone: the friction cones of the force stage: ``inner`` (or ``pyramid``: the default) or
            ``outer`` pyramids, or ``exact`` second-order cones.
        facets: the pyramids' facets (3 to 64; default 4); refused with exact cones.
        mu: a grasp's friction coefficient (0 < mu <= 10; default 0.5, ``embedded.GRASP_MU``); a
            humanoid's contacts carry their own, so it is refused there.
        f_min: a grasp contact's smallest normal force in N (default 0.1, ``embedded.GRASP_F_MIN``:
            at 0 the smallest forces let go of an object they need not hold); refused for a humanoid.
        torsion: a grasp's soft-finger torsion coefficient in m (required with soft fingers,
            refused without).
        f_max: a grasp contact's largest normal force in N (default none; required with
            ``margin``, whose optimum it bounds); refused for a humanoid.
        progress: None (silent), or a callable of one line of text told each stage of the
            generation as it begins, once the arguments are checked (``fundamental.checks.progress``).

    Returns:
        The folder, holding ``<name>.h``, ``<name>.c``, ``test_<name>.c``, ``CMakeLists.txt``,
        ``Makefile``, ``README.md`` and the manifest.

    Raises:
        ParameterError: a bad name, size, structure, output, shape or output folder; sizes at
            which the evaluator would hold more than ``graph.MAX_ELEMENTS`` elements (its C
            could not be generated and built), a progress that is neither None nor a callable,
            before any work.
    """
    say = check_progress(progress)
    name, chosen, outputs, blocks, sizes, resolved, produced, out = _request(
        cf, sizes, structure, outputs, name, out_dir, force, kinematics, blocks,
        dict(forces=forces, cone=cone, facets=facets, mu=mu, f_min=f_min, torsion=torsion, f_max=f_max))
    if kinematics is not None:
        fn, spec = posture.build(cf, sizes, resolved, outputs, shape, name, kinematics, produced, blocks, say)
        say(f"the test program's reference instance (seed {seed})")
        params, expected = posture.test_values(cf, spec, kinematics, seed)
    else:
        fn, spec = choose_shape(cf, sizes, resolved, outputs, shape, name, say)
        say(f"the test program's reference instance (seed {seed})")
        params = test_instance(cf, spec, resolved, seed)
        expected = graph.reference_values(cf, spec, params)
    say(f"CasADi writing the C of {fn.n_instructions()} instructions (flattened scalar code)" if spec.shape == "sx"
        else f"CasADi writing the C ({graph.SHAPE_WORDS[spec.shape]})")  # other shapes count kernel calls
    core, top = core_source(fn, f"{name}_", spec.shape)
    command = command or (f"codegen.generate(cf, sizes={dict(sizes)}, structure={structure}, "
                          f"outputs={outputs!r}, name={name!r}, shape={shape!r})")
    spd = _spd(cf)
    scratch_size = estimate_scratch(spec)
    work = work_size(spec, fn.sz_w())
    starts = packed_offsets(spec.inputs)
    packed = starts[-1]
    scratch = max([i.rows * i.rows for i in spec.inputs if i.name in spd], default=0)  # one Cholesky at a time
    ctx = dict(
        spec=spec, name=name, NAME=name.upper(), version=__version__, command=command,
        core=core, top=top, sz_w=fn.sz_w(), sz_iw=fn.sz_iw(), sz_arg=fn.sz_arg(), sz_res=fn.sz_res(),
        pivot_rtol=C_PIVOT_RTOL, residual_rtol=RESIDUAL_RTOL, max_magnitude=f"{MAX_MAGNITUDE:g}",
        min_magnitude=f"{C_MIN_MAGNITUDE:g}", quaternion_min=f"{posture.QUATERNION_MIN:g}", structure=resolved,
        work_size=work,
        estimate_scratch=scratch_size, accuracy_rtol=ACCURACY_RTOL, accuracy_growth=accuracy_growth(spec),
        test_inputs={i.name: c_array(pack(i, params[i.name])) for i in spec.inputs},
        test_outputs={o.name: c_array(expected[o.name].flatten(order="F")) for o in spec.outputs},
        n_instructions=fn.n_instructions(),
        singular_inputs=[] if kinematics is not None else singular_inputs(cf, spec),
        spd_inputs=spd, packed_size=packed,
        packed_offsets=dict(zip([i.name for i in spec.inputs], starts[:-1], strict=True)),
        symmetry_rtol=SYMMETRY_RTOL, structure_rtol=STRUCTURE_RTOL, raw_work_size=work + packed + scratch,
        optimize=OPT.get(spec.shape, "-O2"), part=split.PART,
        unroll_max=estimate.UNROLL_MAX,
        unrolled_estimate=lambda index, factor: estimate.function(name, index, factor, f"{name.upper()}_ESTIMATE_STEPS"),
        in_params=", ".join(f"const double *{i.name}" for i in spec.inputs),
        out_params=", ".join(f"double *{o.name}" for o in spec.outputs),
    )
    if chosen is not None:
        say(f"the force stage ({chosen['objective']}, {chosen['cone']} cones)")
    stage = force_stage.stage(spec, kinematics, chosen) if chosen is not None else None
    ctx.update(forces=stage.context() if stage else None, force_sources=stage.manifest()["sources"] if stage else [],
               layout=layout.layout(spec, kinematics, stage) if kinematics is not None else None)
    say(f"the sources from the templates, written to {out}")
    rendered = {
        f"{name}.h": render("evaluator.h.j2", **ctx),
        f"{name}.c": render("evaluator.c.j2", **ctx),
        f"test_{name}.c": render("test_evaluator.c.j2", **ctx),
        f"bench_{name}.c": render("bench_evaluator.c.j2", **ctx),
        "CMakeLists.txt": render("CMakeLists.txt.j2", **ctx),
        "Makefile": render("Makefile.j2", **ctx),
        "stack.awk": render("stack.awk.j2", **ctx),
        "README.md": "",  # below: it states the force stage's sizes, from its header
    }
    if kinematics is not None:
        rendered["layout.json"] = layout.text(spec, kinematics, stage)
    if stage is not None:
        named = {o.name: expected[o.name] for o in spec.outputs}
        expected_forces = force_stage.reference(stage, np.ravel(params["f_0"]), named[stage.R_f], named[stage.G_b])
        rendered.update(force_stage.files(name, stage, ctx, expected_forces))
    memory = footprint.evaluator(spec, work, work + packed + scratch)
    if stage is not None:
        memory += footprint.forces(rendered[f"{name}_forces.h"], rendered.get("daqp_types.h"), stage.n_f, stage.m, name)
    rendered["README.md"] = render("README.md.j2", **ctx, memory=memory)
    return write_atomically(out, rendered, manifest(cf, spec, list(rendered), resolved, work, command,
                                                    work + packed + scratch, stage))


def _request(form, sizes, structure, outputs, name, out_dir, force, kinematics, blocks, stage: dict) -> tuple:
    """Every check of ``generate`` before its work, on the canonical form or (``check_request``) on
    a stand-in that knows the system, its inputs and outputs only: (name, force stage, outputs,
    blocks, sizes, structure, produced blocks, folder)."""
    name = check_name(default_name(form, kinematics) if name is None else name)
    chosen = force_stage.options(stage["forces"], stage["cone"], stage["facets"], kinematics, tuple(form.inputs),
                                 **{k: stage[k] for k in ("mu", "f_min", "torsion", "f_max")})
    if chosen is not None:
        force_stage.check_name(name)
        outputs, blocks = force_stage.needs(outputs, blocks, chosen["equilibrium"], chosen["command"])
    if kinematics is not None:
        sizes = posture.sizes_of(form, kinematics, sizes)
    elif blocks:
        raise ParameterError("blocks: outputs of the posture kinematics; pass kinematics= too")
    if sizes is None:
        raise ParameterError("sizes: required (an integer for every size symbol), unless kinematics give them")
    size_values(form.system, sizes)  # sizes that do not fit the system fail here, before any work
    resolved = graph.resolve_structure(form.system, structure)
    derived = form if hasattr(form, "poly") else None  # a stand-in has no maps: its outputs are resolved alone
    if kinematics is None:  # sizes whose C could not be built (a posture's sizes are its robot's)
        graph.check_elements(form.system, sizes, "sizes", derived, resolved, outputs)
    if derived is None:
        graph.resolve_outputs(form, outputs)
    blocks = tuple(blocks)
    produced = posture.check(form, kinematics, resolved, blocks) if kinematics is not None else []
    out = check_out_dir(out_dir, force, written_files(name, chosen is not None, kinematics is not None))
    return name, chosen, outputs, blocks, sizes, resolved, produced, out


def check_request(system, inputs=None, sizes=None, structure=None, outputs="named", name=None, out_dir=None,
                  force=False, kinematics=None, blocks=(), seed: int = 0, **stage) -> None:
    """What ``generate`` would refuse of these arguments, refused from ``system`` and its ``inputs``
    alone (``stage``: forces, cone, facets, mu, f_min, torsion, f_max), so that the command line
    refuses before the derivation and its stages: with kinematics, a posture whose whole system is
    singular at the test program's posture too (one dense solve: two fingertips leave a sphere free
    to turn). What needs the maps (their element count, a singular pivot) is left to ``generate``."""
    form = Maps()
    form.system, form.inputs = system, check_inputs(system, inputs)
    form.outputs = tuple(v for v in system.variable_names if v not in form.inputs)
    stage = {k: stage.get(k) for k in ("forces", "cone", "facets", "mu", "f_min", "torsion", "f_max")}
    _request(form, sizes, structure, outputs, name, out_dir, force, kinematics, blocks, stage)
    if kinematics is not None:
        at = {**kinematics.parameters, **kinematics.numeric(**posture.test_posture(kinematics, seed))}
        with warnings.catch_warnings():  # the verdict only: an inaccurate solve is generate's to tell
            warnings.simplefilter("ignore")
            try:
                numeric_canonical_form(system, {k: v for k, v in at.items() if k in system.parameters}, form.inputs)
            except SingularPivot as e:
                raise SingularPivot(f"the test posture (seed {seed}): {e}", e.block, e.rank, e.size) from None


def estimate_scratch(spec) -> int:
    """Doubles the condition estimates need: a vector and a sign vector (with one more slot), the
    reciprocals of a triangular factor's diagonal and the scaling, of the largest factorization,
    and an LU (with its row swaps) of the largest linear-solver block."""
    big, lu = spec.largest_factor, spec.lu_factor
    return 2 * (big + 1) + 2 * big + lu * lu + lu if big else 0


def work_size(spec, sz_w: int) -> int:
    """The work buffer of the embedded entry point: the estimate, the kappas, the pivots, the
    residuals, the conditioning output, the estimator's scratch, then CasADi's work."""
    return 1 + len(spec.factors) + spec.n_pivots + spec.n_residuals + spec.n_conditioning + estimate_scratch(spec) + sz_w


def accuracy_growth(spec) -> int:
    """The growth factor of the accuracy estimate (evaluator.h.j2, Accuracy): ACCURACY_GROWTH_PER_ORDER
    times the order of the largest factorization, at least ACCURACY_GROWTH_LEAST."""
    return max(ACCURACY_GROWTH_LEAST, ACCURACY_GROWTH_PER_ORDER * spec.largest_factor)


def default_name(cf, kinematics=None) -> str:
    """The evaluator's name when none is given: the robot's (``talos``), the grasp's
    (``allegro_sphere``), or the model's (``soft_synergy_elastic``), as a C identifier."""
    source = getattr(kinematics, "source", None)
    if source is not None and hasattr(source, "robot"):
        base = source.robot.name
    elif source is not None and getattr(source, "name", None):
        base = source.name
    else:
        tag = re.search(r"\[(\w+)\]", getattr(cf.system, "title", "") or "")
        base = tag.group(1) if tag else "evaluator"
    base = re.sub(r"\W+", "_", str(base)).strip("_").lower() or "evaluator"
    return (base if base[0].isalpha() else f"m_{base}")[:MAX_IDENTIFIER]


def written_files(name: str, forces: bool = False, posture: bool = False) -> list:
    """The files ``generate`` writes for an evaluator called ``name`` (the manifest aside), with
    the force stage's if ``forces`` and the layout of a posture evaluator if ``posture``."""
    made = [f"{name}.h", f"{name}.c", f"test_{name}.c", f"bench_{name}.c", "CMakeLists.txt", "Makefile", "stack.awk",
            "README.md"]
    made += ["layout.json"] if posture else []
    return made + ([f"{name}_forces.h", f"{name}_forces.c", f"test_{name}_forces.c", *force_stage.vendored_names()]
                   if forces else [])


def _spd(cf) -> set:
    """The stiffnesses among the parameters (declared symmetric positive definite)."""
    return {n for n, p in cf.system.parameters.items() if p.structure == "spd"}


def packed_offsets(inputs) -> list:
    """Where each input's packed values start in the packed block of the host entry points,
    then the block's size (inputs: ``InputSpec`` in the entry points' order)."""
    starts = [0]
    for i in inputs:
        starts.append(starts[-1] + i.nnz)
    return starts


def manifest(cf, spec, files, structure, work_size: int, command: str, raw_work_size: int, stage=None) -> dict:
    """What ``build.load`` needs to call the evaluator from Python, and to trust the folder."""
    spd = _spd(cf)
    zero = {n: list(graph.shape_at(cf.system.parameters[n], spec.sizes)) for n, k in structure.items() if k == "zero"}
    return {
        "version": MANIFEST_VERSION, "command": command, "work_size": work_size, "raw_work_size": raw_work_size,
        "zero": sorted(zero), "zero_shapes": zero,
        "name": spec.name, "shape": spec.shape, "title": spec.title, "files": files,
        "inputs_of_map": list(spec.inputs_of_map), "sizes": spec.sizes,
        "inputs": [dict(name=i.name, rows=i.rows, cols=i.cols, structure=i.structure, spd=i.name in spd,
                        **({"quaternion": list(i.quaternion)} if i.quaternion else {})) for i in spec.inputs],
        "outputs": [dict(name=o.name, out=o.out, inp=o.inp, rows=o.rows, cols=o.cols, physical=o.physical)
                    for o in spec.outputs],
        "n_pivots": spec.n_pivots, "n_conditioning": spec.n_conditioning, "accuracy_rtol": ACCURACY_RTOL,
        "factors": [f.name for f in spec.factors],
        **({"forces": stage.manifest()} if stage is not None else {}),
    }
