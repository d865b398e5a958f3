"""``fundamental manifold``: equilibria, paths, compliance regulation and planning of an example
grasp on its equilibrium manifold."""

from __future__ import annotations

import contextlib
import math

from .. import files
from ..errors import FundamentalError
from .common import count_type, floats, groups, integers, out_dir, real_type

MANIFOLD_ONLY = {"equilibrium": ("set",), "path": ("set", "friction"),
                 "regulation": ("friction", "scale", "entries", "eigenvalues", "directions", "values"),
                 "plan": ("friction", "rotate", "move", "seed", "time", "constraint")}


MANIFOLD_FLAGS = sorted({f for flags in MANIFOLD_ONLY.values() for f in flags})


def cmd_manifold(args) -> int:
    """``fundamental manifold``: equilibria, paths, compliance regulation and planning of an example."""
    import numpy as np

    from ..manifold import EquilibriumEquations
    from ..studies import manifold_report as mr

    given = [f for f in MANIFOLD_FLAGS if getattr(args, f) not in (None, [])]
    foreign = [f for f in given if f not in MANIFOLD_ONLY[args.action]]
    if foreign:
        raise FundamentalError(f"{', '.join('--' + f for f in foreign)}: not an option of manifold {args.action}")
    out = out_dir(args.out, force=args.force)
    eqs = EquilibriumEquations(mr.grasp_for(args.example, args.synergies, args.vsa, args.load))
    if args.action in ("equilibrium", "path"):  # the inputs are checked before any equation is built
        inputs = eqs.check_inputs(_manifold_inputs(eqs, args.set, 0.05))
        if args.action == "path" and not args.set:
            inputs = {eqs.command: np.full(dict(eqs.inputs)[eqs.command], 0.3)}
    if args.out is not None and args.action == "equilibrium":
        raise FundamentalError("--out: manifold equilibrium writes no files (path, regulation and plan do)")
    if args.action == "plan":
        move = floats(args.move, "--move") if args.move else (0.0, -0.3) if eqs.planar else (0.0, 0.0, 0.0)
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
        with _constraint(eqs, args.constraint) as constraint:
            print(mr.plan_report(eqs, goal, args.friction, 1 if args.seed is None else args.seed, args.time or 10.0,
                                 out, constraint))
    return 0


@contextlib.contextmanager
def _constraint(eqs, kind):
    """The planner's constraint: None (CasADi's virtual machine, the planner's default) or, with
    ``c``, the constraint's function compiled to C in a temporary folder, removed after."""
    if kind != "c":
        yield None
        return
    import tempfile

    import codegen

    from ..manifold import chart_function

    with tempfile.TemporaryDirectory(prefix="fundamental-plan-") as work:
        yield codegen.compile_function(chart_function(eqs), work)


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
        if name.strip() in out:  # a dict would keep the last silently
            raise FundamentalError(f"--set {name.strip()}: given twice; give each input once")
        out[name.strip()] = floats(value, f"--set {name.strip()}")
    return out


def _regulation_target(args, eqs):
    """(target, kind, entries, directions) from --scale/--entries, --eigenvalues or --directions/--values."""
    import numpy as np

    C0 = eqs.compliance(eqs.reference())
    chosen = [f for f in ("scale", "eigenvalues", "directions") if getattr(args, f) is not None]
    if len(chosen) > 1:
        raise FundamentalError(f"{', '.join('--' + f for f in chosen)}: give one kind of target")
    if args.eigenvalues is not None:
        return np.array(floats(args.eigenvalues, "--eigenvalues")), "eigenvalues", None, None
    if args.directions is not None:
        if args.values is None:
            raise FundamentalError("--directions: give the target compliances with --values")
        d = groups(args.directions, "--directions", eqs.n_w)
        return np.array(floats(args.values, "--values")), "directions", None, np.array(d)
    if args.values is not None:
        raise FundamentalError("--values: the compliances along --directions")
    scale = 0.8 if args.scale is None else args.scale
    if not scale > 0:
        raise FundamentalError(f"--scale: a positive factor on C_g, got {scale}")
    entries = groups(args.entries, "--entries", 2, integers) if args.entries else [(0, 0)]
    return scale * C0, "matrix", entries, None


def add(sub):
    """Register the manifold subcommand."""
    from ..studies.examples import EXAMPLES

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
    m.add_argument("--friction", type=real_type(0.0, 10.0, low_open=True), help="path: slip events; regulation, plan: forces kept in the cones")
    m.add_argument("--scale", type=real_type(0.0, 1e6, low_open=True), help="regulation: target S times the reference C_g (default 0.8)")
    m.add_argument("--entries", help="regulation: the entries i,j;k,l of C_g to match (default 0,0)")
    m.add_argument("--eigenvalues", help="regulation: target eigenvalues of sym(C_g), smallest first")
    m.add_argument("--directions", help="regulation: directions a,b,c;... with --values their target compliances")
    m.add_argument("--values", help="regulation: the compliances along --directions")
    m.add_argument("--rotate", type=real_type(-2 * math.pi, 2 * math.pi), help="plan: turn the object by this angle about z (rad, default 0.2)")
    m.add_argument("--move", help="plan: and move it by x,y(,z) in the palm frame (default 0,-0.3 in the plane)")
    m.add_argument("--seed", type=count_type(1, 2**32 - 1),
                   help="plan: OMPL's seed (default 1)")
    m.add_argument("--time", type=real_type(0.0, 600.0, low_open=True),
                   help="plan: OMPL's time limit (default 10 s)")
    m.add_argument("--constraint", choices=["casadi", "c"],
                   help="plan: evaluate the equations by CasADi (default) or by their C, compiled first (some "
                        "seconds; every state is verified by CasADi either way)")
    m.add_argument("--out", metavar="DIR", help="write the figure there (a new or empty folder)")
    m.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    m.set_defaults(func=cmd_manifold)
