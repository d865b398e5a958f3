"""Closing the Allegro hand on a sphere, a cylinder and a box, side by side in one run: the
fingertip closing of before (``contacts="tips"``: fixed steps of s, then bisection, each finger to
its first touch on hand-written capsules) against the whole-hand closing on the URDF's collision
geometry (``contacts="links"``: coal's distances, conservative advancement). Medians over rounds,
printed as ratios, with the CPU's vector flags; goal 0.2 s per closing on the links.

    python benchmarks/closing.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from fundamental.robots.closing import close
from fundamental.robots.objects import Box, Cylinder, Sphere
from fundamental.robots.urdf import UrdfHand
from fundamental.studies.examples import ALLEGRO_TIPS, allegro_closing_direction

sys.path.insert(0, str(Path(__file__).resolve().parent))
from accuracy_cost import vector_flags  # noqa: E402
from timing import median_time as median  # noqa: E402

GOAL = 0.2
#: the objects of the planner's Allegro test (tests/studies/test_grasp_planner.py), and a box
OBJECTS = {"sphere": Sphere(pose=[0.08, 0.0, 0.09], radius=0.05),
           "cylinder": Cylinder(pose=[0.08, 0.0, 0.09], radius=0.04, height=0.2),
           "box": Box(pose=[0.08, 0.0, 0.09], size=(0.06, 0.06, 0.2))}


def allegro():
    """The Allegro right hand and its closing direction: the fingers' flexions, half the thumb."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hand = UrdfHand(robot="allegro_right_hand")
    return hand, allegro_closing_direction(hand)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    hand, d = allegro()
    print(f"CPU vector flags: {vector_flags()}; medians of {args.repeat} rounds")
    print(f"  {'object':10s} {'tips (before)':>14s} {'links (now)':>12s} {'ratio':>8s}   contacts tips / links")
    for name, obj in OBJECTS.items():
        kw = dict(s_max=1.6, tips=list(ALLEGRO_TIPS))
        tips = close(hand, obj, d, link_radius=0.012, contacts="tips", **kw)
        links = close(hand, obj, d, contacts="links", **kw)  # the collision model is read here, once per hand
        t_tips = median(lambda o=obj, k=kw: close(hand, o, d, link_radius=0.012, contacts="tips", **k), args.repeat)
        t_links = median(lambda o=obj, k=kw: close(hand, o, d, contacts="links", **k), args.repeat)
        kinds = ",".join(c.kind[0] for c in links.contacts)
        verdict = "met" if t_links <= GOAL else "not met"
        print(f"  {name:10s} {t_tips:12.3f} s {t_links:10.3f} s {t_tips / t_links:7.1f}x   {len(tips.contacts)} / "
              f"{len(links.contacts)} ({kinds})   goal {GOAL} s: {verdict}")


if __name__ == "__main__":
    main()
