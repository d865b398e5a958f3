"""``fundamental humanoid``: the thesis humanoid studies on a URDF humanoid."""

from __future__ import annotations

from ..errors import FundamentalError
from .common import FACETS, floats, names, out_dir, stage


def cmd_humanoid(args) -> int:
    """``fundamental humanoid``: the thesis humanoid studies on a URDF humanoid."""
    from ..robots.humanoid import Humanoid
    from ..studies import humanoid_report as hr

    mus = floats(args.mu, "--mu") if args.mu else hr.DEFAULT_MUS
    bad = [m for m in mus if not 0 < m <= 10]
    if bad:
        raise FundamentalError(f"--mu: friction coefficients lie in (0, 10], got {bad}")
    if args.out is not None and args.example in ("stance", "forces"):
        raise FundamentalError(f"--out: {args.example} writes no files (push, slope and controllability do)")
    args.out = out_dir(args.out, force=args.force)
    robot = Humanoid(args.robot, posture=args.posture)
    cones = (args.cone,) if args.cone else ("exact", "inner")
    print(f"{args.robot}: {robot.n_q} joints, {robot.mass:.2f} kg, posture {args.posture or robot.info['posture']}")
    over = f"mu {', '.join(f'{m:g}' for m in mus)}; {', '.join(cones)} cones"
    if args.example in ("stance", "forces"):
        stance = robot.stance(robot.contact_set(names(args.contacts, "--contacts")))
        if args.example == "stance":
            stage(f"the stance on {args.contacts}: equilibrium, finite differences, ranks")
            print(hr.stance_report(stance))
        else:
            objectives = (args.objective,) if args.objective else ("margin", "min_norm", "barrier")
            stage(f"the force optima on {args.contacts} ({', '.join(objectives)}; {', '.join(cones)} cones)")
            print(hr.forces_report(stance, objectives, cones, args.facets))
    elif args.example == "push":
        stage(f"the largest push per foot friction ({over})")
        print(hr.push_report(robot, mus, cones, args.facets, args.out))
    elif args.example == "slope":
        stage(f"the steepest slope per foot friction ({over})")
        print(hr.slope_report(robot, mus, cones, args.facets, args.out, grid=not args.no_grid))
    else:
        stage("the rank of R_f per contact set")
        print(hr.controllability_report(robot, args.out))
    return 0


def add(sub):
    """Register the humanoid subcommand."""
    from ..robots.humanoid import HUMANOIDS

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
    h.add_argument("--facets", type=FACETS, default=4, help="facets of a pyramid cone (default 4)")
    h.add_argument("--no-grid", action="store_true", help="slope: skip the left/right friction grid")
    h.add_argument("--out", metavar="DIR", help="write the tables (Markdown) and figures (PNG) there (a new or empty folder)")
    h.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    h.set_defaults(func=cmd_humanoid)
