"""``fundamental grasp-plan HAND OBJECT``: sample object poses, close the hand on each, rank the
grasps by a quality index; with --compare-human, the human hand's synergies mapped to the
Allegro hand and both hands' indices side by side."""

from __future__ import annotations

import sys

from ..errors import FundamentalError
from .common import CONTACT_FRICTION, SEED, count_type, floats, out_dir, stage

#: the most poses the command samples (the planner's own bound)
MAX_SAMPLES = 10_000


def _stage(text: str):
    """A stage of the work, on stderr (stdout keeps the results): the command line's one stage line
    (``common.stage``)."""
    stage(text)


def _request(args):
    """The flags checked and read, before any work: (setup, object, synergies)."""
    from ..studies import grasp_synthesis as GS

    if args.compare_human and args.hand != "paradigmatic":
        raise FundamentalError(f"--compare-human: maps the paradigmatic (human) hand to the Allegro hand; got "
                               f"hand {args.hand!r}, give paradigmatic")
    size = floats(args.size, "--size") if args.size is not None else None
    pose = floats(args.pose, "--pose") if args.pose is not None else None
    if pose is not None and len(pose) not in (3, 6):
        raise FundamentalError(f"--pose: expected x,y,z (m) or x,y,z,rx,ry,rz (m, a rotation vector in rad), "
                               f"got {len(pose)} numbers")
    if args.compare_human and pose is not None:
        raise FundamentalError("--pose: --compare-human places the object at each hand's nominal centre")
    setup = GS.hand_setup(args.hand)
    obj = GS.make_object(setup, args.object, size, pose, names=("OBJECT", "--size", "--pose"))
    default = GS.COMPARE_SYNERGIES if args.compare_human else 0
    S = GS.synergy_basis(setup, default if args.synergies is None else args.synergies, "--synergies")
    if args.compare_human and S is None:
        raise FundamentalError("--synergies: --compare-human maps at least one synergy, got 0")
    return setup, obj, S


def cmd_grasp_plan(args) -> int:
    """``fundamental grasp-plan``: the ranked table (rejected samples last, with their reasons);
    --out: grasps.csv, contacts.csv and figures of the best grasps with their contact forces."""
    from ..studies import grasp_synthesis as GS

    setup, obj, S = _request(args)
    out = out_dir(args.out, force=args.force)
    if out is not None:  # made now: a folder that cannot be made is refused before the closing starts
        from .. import files

        out = files.folder(out, "--out")
    if args.compare_human:
        _stage(f"mapping {S.shape[1]} synergies to the Allegro hand, closing both hands")
        c = GS.compare_human(args.object, obj.size, args.mu, S.shape[1], progress=True)
        text = GS.comparison_table(c)
        print(text)
        if out is not None:
            files.write(out / "comparison.csv", GS.comparison_csv(c), "comparison table")
            files.write(out / "comparison.txt", text + "\n", "comparison report")
            print(f"wrote comparison.csv, comparison.txt to {out}", file=sys.stderr)
        return 0
    _stage(f"closing the {setup.name} hand on {args.samples} {args.object} poses (seed {args.seed})")
    p = GS.ranked(setup, obj, S, args.samples, args.seed, args.index, args.mu, progress=True)
    print(GS.table(p))
    if out is not None:
        _stage(f"writing the tables and figures of the best {min(GS.FIGURES, len(p.accepted))} grasps")
        written = GS.write_report(p, out, say=_stage)
        print(f"wrote {', '.join(w.name for w in written)} to {out}", file=sys.stderr)
    return 0


def add(sub):
    """Register the grasp-plan subcommand."""
    from ..analysis.quality import INDICES
    from ..studies.grasp_synthesis import HANDS, OBJECTS

    g = sub.add_parser("grasp-plan", help="rank the grasps of a hand closing on an object (docs/theory/quality.md)")
    g.add_argument("hand", choices=sorted(HANDS), help="paradigmatic: SynGrasp's human hand; allegro: the Allegro "
                                                      "right hand; three-fingered: the sample gripper; modular: "
                                                      "the modular sample hand on a palm")
    g.add_argument("object", choices=OBJECTS)
    g.add_argument("--size", help="the object's dimensions in m: radius (sphere), radius,height (cylinder), three "
                                  "sides (box); default the hand's")
    g.add_argument("--pose", help="the object's placement in the palm frame: x,y,z (m) or x,y,z,rx,ry,rz (a rotation "
                                  "vector, rad); default the hand's nominal centre")
    g.add_argument("--samples", type=count_type(1, MAX_SAMPLES), default=8,
                   help="object poses sampled about --pose (default 8)")
    g.add_argument("--seed", type=SEED, default=0, help="the samples' seed (default 0)")
    g.add_argument("--index", choices=INDICES, default="epsilon", help="the quality index that ranks (default epsilon)")
    g.add_argument("--mu", type=CONTACT_FRICTION, default=0.5, help="friction coefficient (default 0.5)")
    g.add_argument("--synergies", type=count_type(0, 20),
                   help="close along the hand's first K synergies (default 0: by its joints; --compare-human: 2)")
    g.add_argument("--compare-human", action="store_true",
                   help="the paradigmatic hand's synergies mapped to the Allegro hand: both hands' indices on the "
                        "same object")
    g.add_argument("--out", metavar="DIR", help="write grasps.csv, contacts.csv and figures of the best grasps there "
                                                "(a new or empty folder)")
    g.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    g.set_defaults(func=cmd_grasp_plan)
