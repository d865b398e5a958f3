"""The ``fundamental`` command.

    fundamental derive grasp [--levels L] [--no-preload] [--inputs a,b] [--latex F] [--markdown F]
                             [--trace] [--check N]
    fundamental compare grasp [--levels L] [--no-preload] --random N --seed S [--sizes n_c=9,...]
                              [--backend c]
    fundamental codegen grasp [--levels L] [--no-preload] --sizes n_c=12,n_q=16,n_s=2 --out DIR
                              [--structure K_c=diagonal,...] [--outputs named|all|f:sigma_r,...]
                              [--name NAME] [--shape sx|mx|auto] [--force]
    fundamental codegen grasp --robot allegro_right_hand [--contacts link_3.0_tip,...] [--blocks G,J] --out DIR
    fundamental codegen grasp --example precision-grasp --out DIR
    fundamental codegen humanoid --robot talos [--contacts feet,hands] --out DIR

    fundamental humanoid push|slope|controllability [--robot talos] [--mu 0.1,0.5] [--cone exact|inner|outer]
                                                    [--facets K] [--out DIR]
    fundamental humanoid stance|forces [--contacts feet,hands,knees,torso] [--posture NAME]
                                       [--objective margin|min_norm|barrier] [--cone ...]

    fundamental manifold EXAMPLE equilibrium|path|regulation|plan [--synergies] [--vsa] [--load object|world]
                         [--set NAME=v1,v2,...] [--friction MU] [--scale S --entries i,j;k,l | --eigenvalues ...]
                         [--rotate A --move x,y --seed S --time T] [--out DIR]

Exit codes: 0 success, 1 a comparison above its tolerance, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from . import files, models
from .analysis.verification import DEFAULT_TOL, compare, default_sizes
from .canonical import canonical_form
from .core.tolerance import RANK_RTOL
from .errors import FundamentalError, ParameterError
from .version import __version__


class _Parser(argparse.ArgumentParser):
    """argparse, with a bad argument reported as one line (no usage block) and exit code 2."""

    def error(self, message):
        self.exit(2, f"error: {message}\n")


def _typed(kind, ok, what: str):
    """An argparse type: ``kind`` of the text, refused (one line, the flag named) unless ``ok``."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text}")
        return value
    return parse


_count = _typed(int, lambda v: v >= 1, "a positive integer")
_seed = _typed(int, lambda v: 0 <= v < 2**32, "an integer seed from 0 to 2**32 - 1 (numpy's range)")
_fraction = _typed(float, lambda v: 0 < v < 1, "a relative tolerance strictly between 0 and 1")
_facets = _typed(int, lambda v: 3 <= v <= 64, "a pyramid facet count from 3 to 64")


def _model_args(p: argparse.ArgumentParser):
    p.add_argument("model", choices=["grasp", "humanoid", "humanoid-box"],
                   help="grasp: the FGE of docs/theory/fge.md; humanoid: the FLME of docs/theory/flme.md; humanoid-box: the "
                        "whole-body equation of docs/theory/flme.md for a humanoid carrying a box (feet on the ground, "
                        "hands on the box)")
    p.add_argument("--levels", default=None,
                   help="grasp: a named stack (rigid, elastic, hard_synergy, soft_synergy, soft_synergy_elastic, "
                        "adaptive_synergy, vsa, soft_synergy_vsa) or comma-separated levels; default "
                        "soft_synergy_elastic")
    p.add_argument("--no-preload", action="store_true", help="grasp: drop the preload terms Q, U, Sigma")
    p.add_argument("--planar", action="store_true", help="grasp: planar (n_w = 3) instead of spatial (n_w = 6)")
    p.add_argument("--object-jacobian", action="store_true", help="grasp: keep the object Jacobian J_o as a symbol")
    p.add_argument("--world-load", action="store_true",
                   help="grasp: the reference load is fixed in the world (the object's weight): the term W u")
    p.add_argument("--joints", choices=["elastic", "rigid"], default=None, help="humanoid: joints (default elastic)")
    p.add_argument("--no-geometric", action="store_true", help="humanoid: drop the geometric and gravity terms")
    p.add_argument("--no-com", action="store_true", help="humanoid: no centre-of-mass row")
    p.add_argument("--inputs", help="comma-separated input variables (default: the model's)")


def _humanoid_only(args) -> list:
    """The humanoid model's flags that were given."""
    return [f for f, on in (("--joints", args.joints is not None), ("--no-geometric", args.no_geometric),
                            ("--no-com", args.no_com)) if on]


def _inputs(args):
    """--inputs as a tuple of names, or None (the model's)."""
    return tuple(i.strip() for i in args.inputs.split(",")) if args.inputs else None


def _build(args):
    system = _system(args)
    return system, canonical_form(system, _inputs(args))


def _system(args):
    """The block system the model flags describe (each family's flags refused on the other)."""
    grasp_only = [f for f, on in (("--levels", args.levels is not None), ("--no-preload", args.no_preload),
                                  ("--planar", args.planar), ("--object-jacobian", args.object_jacobian),
                                  ("--world-load", args.world_load)) if on]
    humanoid_only = _humanoid_only(args)
    if args.model in ("humanoid", "humanoid-box"):
        if grasp_only:
            raise FundamentalError(f"{', '.join(grasp_only)}: options of the grasp model, not of {args.model}")
        build = models.humanoid if args.model == "humanoid" else models.humanoid_with_box
        system = build(args.joints or "elastic", geometric=not args.no_geometric, com=not args.no_com)
    else:
        if humanoid_only:
            raise FundamentalError(f"{', '.join(humanoid_only)}: options of the humanoid model, not of grasp")
        # one name is a named stack unless it is a level; a comma-separated list is levels
        levels = args.levels or "soft_synergy_elastic"
        if "," in levels or levels in models.LEVELS:
            levels = [lv.strip() for lv in levels.split(",") if lv.strip()]
        system = models.grasp(levels, preload=not args.no_preload, n_w=3 if args.planar else 6,
                              object_jacobian=args.object_jacobian, world_load=args.world_load)
    return system


def _target(path: str, flag: str, force: bool = False) -> Path | None:
    """Where a --latex / --markdown / --plot file goes, checked before any work (``files.target``):
    None for "-" (standard output)."""
    return None if path == "-" else files.target(path, flag, force)


def _out_dir(path: str | None, flag: str = "--out", force: bool = False) -> Path | None:
    """A report folder, checked before any work (``files.out_folder``)."""
    return None if path is None else files.out_folder(path, flag, force)


def _plot(args) -> Path | None:
    """The checked --plot file (a PNG: standard output is not offered)."""
    if not args.plot:
        return None
    if args.plot == "-":
        raise FundamentalError("--plot: a figure is written to a file, not to standard output")
    return _target(args.plot, "--plot", args.force)


def _write(target: Path | None, text: str, what: str):
    """Write ``text`` to the checked target (stdout for None), atomically."""
    if target is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return
    files.write(target, text, what)
    print(f"wrote {what} to {target}")


def _run_compare(cf, n, seed, sizes, tol, backend="python") -> int:
    if backend == "c":
        import tempfile

        import codegen

        with tempfile.TemporaryDirectory(prefix="fundamental-compare-") as tmp:
            at = {**default_sizes(cf.system), **(sizes or {})}
            out = codegen.generate(cf, sizes=at, outputs="all", name="compare_eval", out_dir=tmp)
            report = compare(cf, n, seed, sizes, tol, extra={"c": codegen.load(out)})
    else:
        report = compare(cf, n, seed, sizes, tol)
    print(report.table(cf.system.named_blocks))
    return 0 if report.ok else 1


def parse_sizes(text: str) -> dict:
    """'n_c=9,n_q=8' -> {'n_c': 9, 'n_q': 8} (for the command line)."""
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not value.strip().isdigit() or int(value) < 1:
            raise ParameterError(f"--sizes: expected name=positive-integer items, got {item!r}")
        if key.strip() in out:
            raise ParameterError(f"--sizes: {key.strip()} is given twice")
        out[key.strip()] = int(value)
    if not out:
        raise ParameterError(f"--sizes: no sizes in {text!r}")
    return out


def parse_structure(text: str) -> dict:
    """'K_c=diagonal,K_q=diagonal' -> {'K_c': 'diagonal', 'K_q': 'diagonal'}."""
    out = {}
    for item in filter(None, (t.strip() for t in (text or "").split(","))):
        key, sep, value = item.partition("=")
        if not sep:
            raise FundamentalError(f"--structure: expected name=kind items, got {item!r}")
        if key.strip() in out:
            raise FundamentalError(f"--structure: {key.strip()} is given twice")
        out[key.strip()] = value.strip()
    return out


def cmd_codegen(args) -> int:
    """``fundamental codegen``: generate a C evaluator."""
    import codegen
    from codegen.emit import check_name
    from codegen.folder import check_out_dir

    check_name(args.name)
    if not args.outputs.strip():
        raise FundamentalError("--outputs: empty; give named, all, or out:inp pairs")
    posture = bool(args.robot or args.example)
    if not posture and not args.sizes:
        raise FundamentalError("--sizes: required, unless --robot or --example gives them")
    if args.blocks and not posture:
        raise FundamentalError("--blocks: outputs of the posture kinematics; give --robot or --example too")
    sizes, structure = parse_sizes(args.sizes) if args.sizes else None, parse_structure(args.structure)
    blocks = tuple(b.strip() for b in (args.blocks or "").split(",") if b.strip())
    check_out_dir(args.out, args.force)  # before the derivation: a bad folder costs nothing
    kinematics = None
    if posture:
        from .robots.posture import posture_blocks

        system, model = _posture_model(args)
        print(f"kinematics of {model.name if hasattr(model, 'name') else args.robot} in CasADi ...", file=sys.stderr)
        kinematics = posture_blocks(model)
        cf = canonical_form(system, _inputs(args))
    else:
        _, cf = _build(args)
    command = "fundamental " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["codegen"] else None
    out = codegen.generate(cf, sizes=sizes, structure=structure,
                           outputs=args.outputs, name=args.name, out_dir=args.out, shape=args.shape,
                           seed=args.seed, force=args.force, command=command, kinematics=kinematics, blocks=blocks)
    meta = codegen.read_manifest(out)
    print(f"wrote {args.name}.h, {args.name}.c, test_{args.name}.c, CMakeLists.txt, Makefile, README.md to {out}")
    print(f"inputs {', '.join(i['name'] for i in meta['inputs'])}")
    print(f"shape {meta['shape']}; outputs " + ", ".join(f"{o['name']} = M[{o['out']}, {o['inp']}]" if o["inp"]
                                                         else f"{o['name']} (the block {o['out']})"
                                                         for o in meta["outputs"]))
    print(f"build and test: make -C {out} check")
    return 0


def _choice(name: str, known, what: str) -> str:
    """``name`` if it is one of ``known``; else a one-line error with the closest names."""
    import difflib

    if name not in known:
        close = difflib.get_close_matches(name, list(known), n=3)
        raise FundamentalError(f"{what}: unknown {name!r}; known: {sorted(known)}"
                               + (f" (closest: {close})" if close else ""))
    return name


def _posture_model(args):
    """The system and the Grasp or Stance a posture evaluator is generated from."""
    from .robots.humanoid import HUMANOIDS, Humanoid
    from .robots.urdf import HANDS
    from .studies.examples import EXAMPLES, allegro_sphere

    if args.model == "humanoid-box":
        raise FundamentalError("--robot: posture evaluators cover grasp and humanoid, not humanoid-box")
    if args.model == "humanoid":
        if args.example:
            raise FundamentalError("--example: an example grasp; a humanoid takes --robot")
        robot = Humanoid(_choice(args.robot, HUMANOIDS, "--robot"))
        stance = robot.stance(robot.contact_set([n.strip() for n in (args.contacts or "feet,hands").split(",")
                                                 if n.strip()]))
        return _system(args), stance
    if _humanoid_only(args):
        raise FundamentalError(f"{', '.join(_humanoid_only(args))}: options of the humanoid model, not of grasp")
    fixed = [f for f, on in (("--levels", args.levels is not None), ("--planar", args.planar),
                             ("--object-jacobian", args.object_jacobian), ("--world-load", args.world_load)) if on]
    if fixed:
        raise FundamentalError(f"{', '.join(fixed)}: the grasp of --robot / --example fixes its model")
    if args.robot and args.example:
        raise FundamentalError("--robot and --example: give one")
    if args.example:
        if args.contacts:
            raise FundamentalError("--contacts: the example fixes its contacts; use --robot to choose them")
        from .studies.examples import load

        grasp = load(_choice(args.example, EXAMPLES, "--example"))
    else:
        tips = [n.strip() for n in args.contacts.split(",") if n.strip()] if args.contacts else None
        grasp = allegro_sphere(robot=_choice(args.robot, HANDS, "--robot"), **({"tips": tips} if tips else {}))
    return grasp.system(preload=False if args.no_preload else None), grasp


def cmd_derive(args) -> int:
    """``fundamental derive``: print (and optionally write and check) a canonical form."""
    latex = _target(args.latex, "--latex", args.force) if args.latex else False
    markdown = _target(args.markdown, "--markdown", args.force) if args.markdown else False
    sizes = parse_sizes(args.sizes) if args.sizes else None
    system, cf = _build(args)
    print(cf.text())
    if args.trace:
        print()
        print(cf.trace())
    if latex is not False:
        from .printing import latex_document
        _write(latex, latex_document(cf, "fundamental " + " ".join(sys.argv[1:])), "LaTeX")
    if markdown is not False:
        _write(markdown, cf.markdown(), "Markdown")
    if args.check:
        print()
        return _run_compare(cf, args.check, args.seed, sizes, args.tol)
    return 0


def cmd_compare(args) -> int:
    """``fundamental compare``: symbolic maps against the dense solve on random instances."""
    _, cf = _build(args)
    return _run_compare(cf, args.random, args.seed, parse_sizes(args.sizes) if args.sizes else None, args.tol,
                        args.backend)


def cmd_example(args) -> int:
    """``fundamental example``: a thesis grasp example end to end."""
    from .studies.grasp_report import run_example, symbolic_example, write_symbolic

    out = _out_dir(args.out, force=args.force)
    if args.symbolic:
        form = symbolic_example(args.name, progress=lambda line: print(line, file=sys.stderr, flush=True))
        if out is None:
            sys.stdout.write(form.text())
            return 0
        for path in write_symbolic(form, out, "fundamental " + " ".join(sys.argv[1:])):
            print(f"wrote {path}")
        return 0
    print(run_example(args.name, out))
    if args.out:
        print(f"wrote {args.out}/report.md and its figures")
    return 0


def cmd_tasks(args) -> int:
    """``fundamental tasks``: every named task of an example."""
    import numpy as np

    from .analysis import tasks
    from .studies import examples

    grasp = examples.load(args.name)
    if args.identity_synergies:  # one synergy per joint, each with its own stiffness
        kwargs = {"synergies": np.eye(grasp.n_q)}
        if args.name == "precision-grasp":
            kwargs["preload"] = None  # the reference case of docs/theory/tasks.md: 3 kinematic grasp displacements
        grasp = examples.load(args.name, **kwargs)
    params, system = grasp.parameters(), grasp.system()
    print(f"{grasp.name}: {system.title}; tolerance {args.rtol:g} (relative, scale-aware)")
    print("grasp classes: " + ", ".join(f"{k} {'yes' if yes else 'no'} (dim {d})"
                                        for k, (yes, d) in tasks.grasp_classes(params, args.rtol).items()))
    for name, t in tasks.all_named_tasks(system, params, args.rtol).items():
        print(f"\n{name}: {t}")
        if t.feasible:
            for v in (*t.nonzero, *[v for v in ("f", "u", "q") if v not in t.nonzero]):
                if v in t.basis:
                    block = np.array2string(np.asarray(t.basis[v], dtype=float), precision=3, suppress_small=True)
                    print(f"  {v}:\n" + textwrap.indent(block, "    "))
    return 0


def cmd_taxonomy(args) -> int:
    """``fundamental taxonomy``: the complete taxonomy of an example."""
    from .analysis.taxonomy import taxonomy
    from .figures import labyrinth
    from .studies import examples

    plot = _plot(args)
    grasp = examples.load(args.name)
    tax = taxonomy(grasp.system(), grasp.parameters(), progress=True)
    print(f"{grasp.name}: {tax.tested} patterns tested, {tax.pruned} pruned by the equations")
    for level in tax.levels:
        print(f"\n{level} level: {len(tax.feasible[level])} feasible patterns down to here; classes of its variables:")
        print(tax.table(level))
    if plot:
        labyrinth(tax, plot)
        print(f"\nwrote {plot}")
    return 0


def cmd_design(args) -> int:
    """``fundamental design``: gripper designs compared by their ellipsoids."""
    from .studies.designs import compare_designs

    print(compare_designs(_plot(args))[0])
    return 0


def _floats(text: str, what: str) -> tuple:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise FundamentalError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise FundamentalError(f"{what}: no values in {text!r}")
    return values


def cmd_humanoid(args) -> int:
    """``fundamental humanoid``: the thesis humanoid studies on a URDF humanoid."""
    from .robots.humanoid import Humanoid
    from .studies import humanoid_report as hr

    mus = _floats(args.mu, "--mu") if args.mu else hr.DEFAULT_MUS
    bad = [m for m in mus if not 0 < m <= 10]
    if bad:
        raise FundamentalError(f"--mu: friction coefficients lie in (0, 10], got {bad}")
    args.out = _out_dir(args.out, force=args.force)
    robot = Humanoid(args.robot, posture=args.posture)
    cones = (args.cone,) if args.cone else ("exact", "inner")
    print(f"{args.robot}: {robot.n_q} joints, {robot.mass:.2f} kg, posture {args.posture or robot.info['posture']}")
    if args.example in ("stance", "forces"):
        stance = robot.stance(robot.contact_set([n.strip() for n in args.contacts.split(",") if n.strip()]))
        if args.example == "stance":
            print(hr.stance_report(stance))
        else:
            objectives = (args.objective,) if args.objective else ("margin", "min_norm", "barrier")
            print(hr.forces_report(stance, objectives, cones, args.facets))
    elif args.example == "push":
        print(hr.push_report(robot, mus, cones, args.facets, args.out))
    elif args.example == "slope":
        print(hr.slope_report(robot, mus, cones, args.facets, args.out, grid=not args.no_grid))
    else:
        print(hr.controllability_report(robot, args.out))
    return 0


MANIFOLD_ONLY = {"equilibrium": ("set",), "path": ("set", "friction"),
                 "regulation": ("friction", "scale", "entries", "eigenvalues", "directions", "values"),
                 "plan": ("friction", "rotate", "move", "seed", "time")}
MANIFOLD_FLAGS = sorted({f for flags in MANIFOLD_ONLY.values() for f in flags})


def cmd_quality(args) -> int:
    """``fundamental quality``: the quality indices and ellipsoids of an example grasp."""
    import numpy as np

    from .analysis import quality as Q
    from .studies import examples

    which = [_choice(w.strip(), Q.INDICES, "--index") for w in args.index.split(",") if w.strip()] \
        if args.index else None
    if not (np.isfinite(args.mu) and args.mu >= 0):
        raise FundamentalError(f"--mu: a finite, non-negative friction coefficient, got {args.mu}")
    grasp = examples.load(args.example)
    values = Q.indices(grasp, mu=args.mu, k=args.facets, which=which)
    print(f"{grasp.name}: quality indices (friction {args.mu}, {args.facets}-facet pyramids, L1 wrench space)")
    for name, value in values.items():
        print(f"  {name:24s} {value:.6g}")
    if which is None:
        G, J = grasp.grasp_matrix(), grasp.jacobian()
        print(f"  {Q.rigid_body_ellipsoid(G, J)}")
        for e in Q.force_ellipsoids(grasp).values():
            print(f"  {e}")
    return 0


def _manifold_inputs(eqs, items, default_step: float) -> dict:
    """--set NAME=v1,v2,... as the inputs (default: the command's first entry moved by the step)."""
    import numpy as np

    if not items:
        return {eqs.command: default_step * (np.arange(dict(eqs.inputs)[eqs.command]) == 0)}
    out = {}
    for text in items:
        name, sep, value = text.partition("=")
        if not sep:
            raise FundamentalError(f"--set {text!r}: expected NAME=v1,v2,... (inputs {[n for n, _ in eqs.inputs]})")
        out[name.strip()] = _floats(value, f"--set {name.strip()}")
    return out


def _pairs(text: str, flag: str, width: int) -> list:
    """'0,0;2,2' -> [(0, 0), (2, 2)] (indices) or rows of floats, each ``width`` long."""
    rows = [_floats(part, flag) for part in text.split(";") if part.strip()]
    if not rows or any(len(r) != width for r in rows):
        raise FundamentalError(f"{flag} {text!r}: expected ;-separated groups of {width} numbers")
    return rows


def cmd_manifold(args) -> int:
    """``fundamental manifold``: equilibria, paths, compliance regulation and planning of an example."""
    import numpy as np

    from .manifold import EquilibriumEquations
    from .studies import manifold_report as mr

    given = [f for f in MANIFOLD_FLAGS if getattr(args, f) not in (None, [])]
    foreign = [f for f in given if f not in MANIFOLD_ONLY[args.action]]
    if foreign:
        raise FundamentalError(f"{', '.join('--' + f for f in foreign)}: not an option of manifold {args.action}")
    if args.friction is not None and not args.friction > 0:
        raise FundamentalError(f"--friction: a positive friction coefficient, got {args.friction}")
    out = _out_dir(args.out, force=args.force)
    eqs = EquilibriumEquations(mr.grasp_for(args.example, args.synergies, args.vsa, args.load))
    if args.action in ("equilibrium", "path"):  # the inputs are checked before any equation is built
        inputs = eqs.check_inputs(_manifold_inputs(eqs, args.set, 0.05))
        if args.action == "path" and not args.set:
            inputs = {eqs.command: np.full(dict(eqs.inputs)[eqs.command], 0.3)}
    if args.action == "plan":
        move = _floats(args.move, "--move") if args.move else (0.0, -0.3) if eqs.planar else (0.0, 0.0, 0.0)
        goal = mr.goal_pose(eqs, 0.2 if args.rotate is None else args.rotate, move)
    if args.action == "regulation":
        target = _regulation_target(args, eqs)
    if out is not None:
        files.folder(out)
    if args.action == "equilibrium":
        print(mr.equilibrium_report(eqs, inputs))
    elif args.action == "path":
        print(mr.path_report(eqs, inputs, args.friction, out))
    elif args.action == "regulation":
        print(mr.regulation_report(eqs, *target, args.friction, out))
    else:
        print(mr.plan_report(eqs, goal, args.friction, 1 if args.seed is None else args.seed, args.time or 10.0, out))
    return 0


def _regulation_target(args, eqs):
    """(target, kind, entries, directions) from --scale/--entries, --eigenvalues or --directions/--values."""
    import numpy as np

    C0 = eqs.compliance(eqs.reference())
    chosen = [f for f in ("scale", "eigenvalues", "directions") if getattr(args, f) is not None]
    if len(chosen) > 1:
        raise FundamentalError(f"{', '.join('--' + f for f in chosen)}: give one kind of target")
    if args.eigenvalues is not None:
        return np.array(_floats(args.eigenvalues, "--eigenvalues")), "eigenvalues", None, None
    if args.directions is not None:
        if args.values is None:
            raise FundamentalError("--directions: give the target compliances with --values")
        d = _pairs(args.directions, "--directions", eqs.n_w)
        return np.array(_floats(args.values, "--values")), "directions", None, np.array(d)
    if args.values is not None:
        raise FundamentalError("--values: the compliances along --directions")
    scale = 0.8 if args.scale is None else args.scale
    if not scale > 0:
        raise FundamentalError(f"--scale: a positive factor on C_g, got {scale}")
    entries = [tuple(int(v) for v in r) for r in _pairs(args.entries, "--entries", 2)] if args.entries else [(0, 0)]
    return scale * C0, "matrix", entries, None


def parser() -> argparse.ArgumentParser:
    """The argument parser of the ``fundamental`` command."""
    top = _Parser(prog="fundamental", description=__doc__.split("\n")[0])
    top.add_argument("--version", action="version", version=f"fundamental {__version__}")
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser("derive", help="derive a canonical form with GEROME-B and print its maps")
    _model_args(d)
    d.add_argument("--latex", metavar="FILE", help="write a standalone LaTeX document of the formulas (- for stdout)")
    d.add_argument("--markdown", metavar="FILE", help="write the formulas as Markdown (- for stdout)")
    d.add_argument("--force", action="store_true", help="replace an existing --latex / --markdown file")
    d.add_argument("--trace", action="store_true", help="print the pivot plan (step, column, row, pivot)")
    d.add_argument("--check", type=_count, default=0, metavar="N",
                   help="then compare against the dense numeric solve on N random instances")
    d.add_argument("--seed", type=_seed, default=0)
    d.add_argument("--sizes", help="sizes for --check, e.g. n_c=9,n_q=8,n_s=2,n_w=6")
    d.add_argument("--tol", type=_fraction, default=DEFAULT_TOL)
    d.set_defaults(func=cmd_derive)

    c = sub.add_parser("compare", help="symbolic maps against the dense numeric solve on random instances")
    _model_args(c)
    c.add_argument("--random", type=_count, default=20, metavar="N", help="number of random instances (default 20)")
    c.add_argument("--seed", type=_seed, default=0)
    c.add_argument("--sizes", help="e.g. n_c=9,n_q=8,n_s=2,n_w=6 (default: those, filtered to the model)")
    c.add_argument("--tol", type=_fraction, default=DEFAULT_TOL, help=f"relative tolerance (default {DEFAULT_TOL:g})")
    c.add_argument("--backend", choices=["python", "c"], default="python",
                   help="c: also generate, compile and run a C evaluator (a third column)")
    c.set_defaults(func=cmd_compare)

    g = sub.add_parser("codegen", help="generate an embedded C evaluator of canonical-form blocks")
    _model_args(g)
    g.add_argument("--sizes", help="e.g. n_c=12,n_q=16,n_s=2 (n_w follows --planar); required without --robot "
                                   "or --example, which fix them")
    g.add_argument("--robot", help="start from the posture: a hand (grasp: allegro_right_hand, allegro_left_hand) "
                                   "or a humanoid (humanoid: talos); the evaluator's inputs are then q, the object "
                                   "or base pose and f_0 (docs/theory/posture.md)")
    g.add_argument("--example", help="grasp: start from the posture of an example grasp (precision-grasp, "
                                     "power-grasp, allegro-sphere)")
    g.add_argument("--contacts", help="with --robot: a hand's contact frames (default the four fingertips; at least "
                                      "three hold the sphere, two leave it free to turn about their line), or a "
                                      "humanoid's contact sets (feet, soles, hands, knees, torso; default feet,hands)")
    g.add_argument("--blocks", help="with --robot / --example: blocks to output too, e.g. G,J,Q,U or G_b,J,J_g")
    g.add_argument("--structure", default="", help="e.g. K_c=diagonal,K_q=symmetric,Q=zero (default dense)")
    g.add_argument("--outputs", default="named", help="named, all, or out:inp pairs such as f:sigma_r,u:w_e")
    g.add_argument("--name", default="evaluator", help="C identifier prefix of the evaluator")
    g.add_argument("--out", required=True, metavar="DIR", help="directory to write to")
    g.add_argument("--shape", choices=["sx", "mx", "auto"], default="auto",
                   help="sx: flattened scalar code; mx: compact kernel calls; auto: sx unless too large")
    g.add_argument("--seed", type=_seed, default=0, help="seed of the test program's reference instance")
    g.add_argument("--force", action="store_true", help="write into a directory holding other files")
    g.set_defaults(func=cmd_codegen)

    e = sub.add_parser("example", help="run a thesis grasp example end to end")
    from .studies.examples import EXAMPLES
    e.add_argument("name", choices=sorted(EXAMPLES))
    e.add_argument("--out", metavar="DIR", help="write report.md and figures there (a new or empty folder)")
    e.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    e.add_argument("--symbolic", action="store_true",
                   help="the entry-level symbolic model: the named blocks in closed form in the example's symbols "
                        "(with --out: closed-forms.tex, a complete document; closed-forms-fragment.tex, "
                        "an align* to \\input; closed-forms.md)")
    e.set_defaults(func=cmd_example)

    t = sub.add_parser("tasks", help="every named manipulation task of an example: feasible, dimension, basis")
    t.add_argument("name", choices=sorted(EXAMPLES))
    t.add_argument("--rtol", type=_fraction, default=RANK_RTOL, help=f"relative rank tolerance (default {RANK_RTOL:g})")
    t.add_argument("--identity-synergies", action="store_true",
                   help="one synergy per joint (S = I, k_sigma as in the example; the precision grasp without preload)")
    t.set_defaults(func=cmd_tasks)

    x = sub.add_parser("taxonomy", help="the complete taxonomy of zero / non-zero patterns of an example")
    x.add_argument("name", choices=sorted(EXAMPLES))
    x.add_argument("--plot", metavar="FILE", help="draw the taxonomic labyrinth (PNG)")
    x.add_argument("--force", action="store_true", help="replace an existing --plot file")
    x.set_defaults(func=cmd_taxonomy)

    d = sub.add_parser("design", help="compare gripper designs (active surfaces, synergies) by their ellipsoids")
    d.add_argument("--plot", metavar="FILE", help="draw the ellipses side by side (PNG)")
    d.add_argument("--force", action="store_true", help="replace an existing --plot file")
    d.set_defaults(func=cmd_design)

    from .robots.humanoid import HUMANOIDS
    h = sub.add_parser("humanoid", help="the thesis humanoid examples on a URDF humanoid (docs/theory/flme.md, forces.md)")
    h.add_argument("example", choices=["push", "slope", "controllability", "stance", "forces"],
                   help="push: largest push on a heavy object over foot friction; slope: steepest slope over "
                        "friction; controllability: rank R_f against n_c - 6 with knee and torso contacts; "
                        "stance: the FLME numbers of --contacts checked (equilibrium, finite differences, ranks); "
                        "forces: rigid-body and compliance-aware force optima of --contacts side by side")
    h.add_argument("--robot", choices=sorted(HUMANOIDS), default="talos")
    h.add_argument("--posture", help="a reference posture of the robot's SRDF (default: the robot's documented one)")
    h.add_argument("--contacts", default="feet,hands",
                   help="stance, forces: comma-separated from feet (sole corners), soles (6-D), hands, knees, torso")
    h.add_argument("--objective", choices=["margin", "min_norm", "barrier"], help="forces: one objective (default all)")
    h.add_argument("--mu", help="comma-separated foot friction coefficients (default 0.1,0.15,0.2,0.3,0.5,0.8)")
    h.add_argument("--cone", choices=["exact", "inner", "outer"], help="friction cone model (default: exact and inner)")
    h.add_argument("--facets", type=_facets, default=4, help="facets of a pyramid cone (default 4)")
    h.add_argument("--no-grid", action="store_true", help="slope: skip the left/right friction grid")
    h.add_argument("--out", metavar="DIR", help="write the tables (Markdown) and figures (PNG) there (a new or empty folder)")
    h.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    h.set_defaults(func=cmd_humanoid)

    from .studies.examples import EXAMPLES
    qa = sub.add_parser("quality", help="grasp quality indices and ellipsoids of an example grasp "
                                        "(docs/theory/quality.md)")
    qa.add_argument("example", choices=sorted(EXAMPLES))
    qa.add_argument("--mu", type=float, default=0.5, help="friction coefficient of the wrench space (default 0.5)")
    qa.add_argument("--facets", type=_facets, default=8, help="facets of the friction pyramids in space (default 8)")
    qa.add_argument("--index", help="comma-separated indices (default all, with the ellipsoids)")
    qa.set_defaults(func=cmd_quality)

    m = sub.add_parser("manifold", help="the equilibrium manifold of an example grasp: a nonlinear equilibrium, a "
                                        "path with events, compliance regulation, a planned motion (docs/theory/manifold.md)")
    m.add_argument("example", choices=sorted(EXAMPLES))
    m.add_argument("action", choices=["equilibrium", "path", "regulation", "plan"],
                   help="equilibrium: Newton at --set inputs against the canonical form's prediction; path: "
                        "continuation to the --set inputs and back, with pull/slip/singular events; regulation: reach "
                        "a grasp compliance with the object still; plan: OMPL moves the object through equilibria")
    m.add_argument("--synergies", action="store_true", help="the example's two-synergy variant")
    m.add_argument("--vsa", action="store_true", help="variable stiffness joints (inputs p)")
    m.add_argument("--load", choices=["object", "world"], default="object",
                   help="the frame the reference load is fixed in (world: the object's weight)")
    m.add_argument("--set", action="append", default=[], metavar="NAME=v1,v2,...",
                   help="equilibrium: the inputs; path: the target inputs (variations from the reference)")
    m.add_argument("--friction", type=float, help="path: slip events; regulation, plan: forces kept in the cones")
    m.add_argument("--scale", type=float, help="regulation: target S times the reference C_g (default 0.8)")
    m.add_argument("--entries", help="regulation: the entries i,j;k,l of C_g to match (default 0,0)")
    m.add_argument("--eigenvalues", help="regulation: target eigenvalues of sym(C_g), smallest first")
    m.add_argument("--directions", help="regulation: directions a,b,c;... with --values their target compliances")
    m.add_argument("--values", help="regulation: the compliances along --directions")
    m.add_argument("--rotate", type=float, help="plan: turn the object by this angle about z (rad, default 0.2)")
    m.add_argument("--move", help="plan: and move it by x,y(,z) in the palm frame (default 0,-0.3 in the plane)")
    m.add_argument("--seed", type=_typed(int, lambda v: 1 <= v < 2**32, "an integer seed from 1 to 2**32 - 1 (OMPL's)"),
                   help="plan: OMPL's seed (default 1)")
    m.add_argument("--time", type=_typed(float, lambda v: 0 < v <= 600, "seconds in (0, 600]"),
                   help="plan: OMPL's time limit (default 10 s)")
    m.add_argument("--out", metavar="DIR", help="write the figure there (a new or empty folder)")
    m.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    m.set_defaults(func=cmd_manifold)

    w = sub.add_parser("sweep", help="a grid or random design over a problem's parameters, on Dask (a local cluster "
                                     "by default), written chunk by chunk as a table",
                       epilog=_sweep_parameters(), formatter_class=argparse.RawDescriptionHelpFormatter)
    w.add_argument("problem", help="allegro-compliance, talos-push or precision-tasks")
    w.add_argument("--grid", action="append", default=[], metavar="NAME=A:B:N|V1,V2,...",
                   help="a grid axis: N values from A to B, or a list of values (repeat the flag for more axes)")
    w.add_argument("--random", action="append", default=[], metavar="NAME=LO:HI",
                   help="a random axis, drawn uniformly --samples times per grid point")
    w.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a fixed parameter")
    w.add_argument("--samples", type=_count, default=1, help="random draws per grid point (default 1)")
    w.add_argument("--seed", type=_seed, default=0)
    w.add_argument("--metrics", help="comma-separated metrics (default: all of the problem's)")
    w.add_argument("--out", metavar="DIR", help="results.parquet, results.csv, figure.png, the chunks (a new folder)")
    w.add_argument("--resume", action="store_true", help="go on with the sweep --out holds (skips its finished chunks)")
    w.add_argument("--force", action="store_true", help="write into a non-empty folder that holds no sweep")
    w.add_argument("--scheduler", default="local",
                   help="local (a Dask cluster on this machine, default), serial (no Dask), or a scheduler's address")
    w.add_argument("--workers", type=_count, help="processes of the local cluster (default: one per core)")
    w.add_argument("--chunk", type=_count, default=32, help="instances per task (default 32)")
    w.add_argument("--evaluator", metavar="DIR", help="a generated evaluator of the problem's model: its C batch "
                                                      "evaluates each task (allegro-compliance)")
    w.add_argument("--simd", action="store_true", help="run --evaluator's batch across SIMD lanes (built once for this "
                                                       "machine, slower to compile; the same table)")
    w.set_defaults(func=cmd_sweep)
    return top


def _sweep_parameters() -> str:
    """The sweep problems' parameters, for ``fundamental sweep --help``."""
    from .sweeps.problems import PROBLEMS

    lines = ["parameters (default):"]
    for name, prob in PROBLEMS.items():
        lines.append(f"  {name}:")
        for par, spec in prob.parameters.items():
            choices = f"; one of {', '.join(spec.choices)}" if spec.choices else ""
            lines.append(textwrap.fill(f"{par} ({spec.default}): {spec.meaning}{choices}", 100,
                                       initial_indent="    ", subsequent_indent="      "))
    return "\n".join(lines)


def _axis(text: str, flag: str):
    """NAME=A:B:N (a range), NAME=V1,V2 (values) or NAME=LO:HI: (name, parts), checked."""
    from .sweeps import linspace

    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise FundamentalError(f"{flag} {text!r}: expected NAME=VALUES")
    name = name.strip()
    if flag == "--random":
        parts = value.split(":")
        if len(parts) != 2:
            raise FundamentalError(f"--random {text!r}: expected NAME=LO:HI")
        return name, tuple(parts)
    if flag == "--set":
        return name, value
    if ":" in value:
        parts = value.split(":")
        if len(parts) != 3:
            raise FundamentalError(f"--grid {text!r}: expected NAME=START:STOP:NUM or NAME=V1,V2,...")
        try:
            num = int(parts[2])
        except ValueError:
            raise FundamentalError(f"--grid {name}: the number of values {parts[2]!r} is not an integer") from None
        return name, linspace(f"--grid {name}", parts[0], parts[1], num)
    return name, tuple(v for v in value.split(",") if v.strip())


def cmd_sweep(args) -> int:
    """``fundamental sweep``: a design on Dask, its table and figure."""
    from .sweeps import Design, sweep

    axes = {flag: dict(_axis(t, flag) for t in getattr(args, flag[2:])) for flag in ("--grid", "--random", "--set")}
    design = Design(args.problem, grid=axes["--grid"], random=axes["--random"], samples=args.samples, seed=args.seed,
                    fixed=axes["--set"])
    metrics = [m.strip() for m in args.metrics.split(",")] if args.metrics else None
    table = sweep(design, args.out, metrics, scheduler=args.scheduler, workers=args.workers, chunk=args.chunk,
                  resume=args.resume, force=args.force, evaluator=args.evaluator, simd=args.simd)
    failed = int((table["status"] != "ok").sum())
    print(table.to_string(max_rows=20))
    print(f"{len(table)} instances, {failed} failed" + (f"; wrote {args.out}/results.parquet, results.csv, figure.png"
                                                        if args.out else ""))
    return 0


def main(argv=None) -> int:
    """Run the command line; returns the exit code (2 on bad input, with one line on stderr)."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as e:  # a bad argument (exit 2, one line), --help or --version (exit 0)
        return e.code
    try:
        return args.func(args)
    except FundamentalError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)  # one line
        return 2


if __name__ == "__main__":
    sys.exit(main())
