"""``fundamental quality``: the quality indices and ellipsoids of an example grasp."""

from __future__ import annotations

from .common import FACETS, FRICTION, known_name, names


def cmd_quality(args) -> int:
    """``fundamental quality``: the quality indices and ellipsoids of an example grasp."""
    from ..analysis import quality as Q
    from ..studies import examples

    which = [known_name(w, Q.INDICES, "--index") for w in names(args.index, "--index")] if args.index else None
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


def add(sub):
    """Register the quality subcommand."""
    from ..studies.examples import EXAMPLES

    qa = sub.add_parser("quality", help="grasp quality indices and ellipsoids of an example grasp "
                                        "(docs/theory/quality.md)")
    qa.add_argument("example", choices=sorted(EXAMPLES))
    qa.add_argument("--mu", type=FRICTION, default=0.5, help="friction coefficient of the wrench space (default 0.5)")
    qa.add_argument("--facets", type=FACETS, default=8, help="facets of the friction pyramids in space (default 8)")
    qa.add_argument("--index", help="comma-separated indices (default all, with the ellipsoids)")
    qa.set_defaults(func=cmd_quality)
