"""Posture to contact forces for TALOS (feet and hands: 30 force components, 32 joints) or the
Allegro hand holding a sphere (``--robot allegro``: 3 or 4 fingertips, 9 or 12 force components,
16 joints; issue 23's goal 25 us per call in a C loop), side by side in one run on the same
postures (medians; this machine is noisy):

1. the generated step (``codegen.generate(..., forces="min_norm", cone="pyramid")``) in a C loop
   (``make bench``: ``NAME_eval`` alone and ``NAME_step``, posture to forces);
2. the same from Python (the prepared call, which runs the force stage after the blocks);
3. today's Python path: the generated blocks, then ``forces.ForceTracker`` (DAQP from Python).

The forces of 1-2 and 3 are compared on every posture (relative difference; statuses equal).
CVXPYgen's generated C for the same parametrized problem is not in this run: cvxpygen is not a
dependency of the toolkit (issue 23 keeps that comparison open).

    python benchmarks/embedded.py [--robot talos|allegro] [--tips 3|4] [--postures 40] [--repeat 11]

Generating and compiling take two to three minutes for TALOS (its flattened core is 190,000
lines), half a minute for the Allegro hand.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import codegen
import fundamental as F
from fundamental import forces
from fundamental.robots.embedded import grasp_force_contacts
from fundamental.robots.humanoid import Humanoid
from fundamental.studies.examples import ALLEGRO_TIPS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from accuracy_cost import vector_flags  # noqa: E402
from posture import talos_trajectory  # noqa: E402
from timing import median_time as median  # noqa: E402

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}


def c_loop(out: Path) -> dict:
    """``make bench``'s medians (s): {'eval': ..., 'step': ...}."""
    done = subprocess.run(["make", "-C", str(out), "bench"], capture_output=True, text=True, check=True).stdout
    found = dict(re.findall(r"_(eval|step)\b.*?: ([0-9.]+) us per call", done))
    return {k: 1e-6 * float(v) for k, v in found.items()}


def talos(n: int):
    """TALOS feet and hands: (title, kinematics, canonical form, contacts, f_0, equilibrium block, postures)."""
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    return ("TALOS feet and hands", F.posture_blocks(stance),
            F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False)), contacts, stance.f0, "G_b",
            talos_trajectory(robot, stance, n))


def allegro(n: int, tips: int):
    """The Allegro hand holding a sphere with ``tips`` fingertips (the thumb and the first
    ``tips - 1`` fingers), along a straight path in joint space from the reference."""
    g = F.examples.allegro_sphere(tips=(*ALLEGRO_TIPS[:tips - 1], ALLEGRO_TIPS[-1]))
    direction = np.random.default_rng(0).standard_normal(g.n_q)
    postures = [g.q_ref + s * direction for s in np.linspace(0.01, 0.05, n)]
    return (f"Allegro hand, {tips} fingertips", F.posture_blocks(g), F.canonical_form(g.system()),
            list(grasp_force_contacts(g)), g.preload_forces(), "G", postures)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", choices=["talos", "allegro"], default="talos")
    ap.add_argument("--tips", type=int, choices=[3, 4], default=4, help="allegro: fingertips in contact")
    ap.add_argument("--postures", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=11)
    args = ap.parse_args()
    title, pb, cf, contacts, f_0, block, postures = talos(args.postures) if args.robot == "talos" else \
        allegro(args.postures, args.tips)
    print(f"CPU vector flags: {vector_flags()}")
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        out = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, shape="sx",
                               out_dir=Path(tmp) / args.robot, forces="min_norm", cone="pyramid")
        blocks = codegen.generate(cf, kinematics=pb, outputs="f:q_r", blocks=(block,), structure=DIAGONAL, shape="sx",
                                  out_dir=Path(tmp) / "blocks")  # today's evaluator: the blocks alone
        ev = codegen.load(out)
        call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
        plain = codegen.load(blocks).prepare(pb.evaluator_params([i.name for i in ev.inputs]))
        tracker = forces.ForceTracker(contacts, "min_norm", "inner")

        def generated():
            got = []
            for q in postures:
                call.inputs["q"][:, 0] = q
                got.append(call().forces)
            return got

        def today():
            got = []
            for q in postures:
                plain.inputs["q"][:, 0] = q
                o = plain()
                got.append(tracker.solve(f_0, o.map("f", "q_r"), o.block(block)))
            return got

        a, b = generated(), today()
        worst = max(np.abs(x.f - y.f).max() / np.abs(y.f).max() for x, y in zip(a, b, strict=True) if x.ok and y.ok)
        same = sum((x.status if x.code != 6 else "optimal") == y.status for x, y in zip(a, b, strict=True))
        n = len(postures)
        t_py = median(generated, args.repeat) / n
        t_today = median(today, args.repeat) / n
        loop = c_loop(out)
    rows = [("generated step, C loop (make bench: NAME_step)", loop["step"]),
            ("  of which the blocks (NAME_eval)", loop["eval"]),
            ("generated step from Python (prepared call)", t_py),
            ("today: generated blocks + forces.ForceTracker (Python, DAQP)", t_today)]
    print(f"{title}, min_norm over inner 4-facet pyramids, {n} postures; medians")
    for label, t in rows:
        print(f"  {label:62s} {1e6 * t:8.1f} us  {rows[0][1] / t:6.2f}x of the C loop")
    print(f"  forces: generated against the tracker, worst relative difference {worst:.1e}; statuses equal on "
          f"{same}/{n}")


if __name__ == "__main__":
    main()
