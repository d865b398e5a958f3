"""Posture to contact forces for TALOS (feet and hands: 30 force components, 32 joints), side by
side in one run on the same postures (medians; this machine is noisy):

1. the generated step (``codegen.generate(..., forces="min_norm", cone="pyramid")``) in a C loop
   (``make bench``: ``NAME_eval`` alone and ``NAME_step``, posture to forces);
2. the same from Python (the prepared call, which runs the force stage after the blocks);
3. today's Python path: the generated blocks, then ``forces.ForceTracker`` (DAQP from Python).

The forces of 1-2 and 3 are compared on every posture (relative difference; statuses equal).
CVXPYgen's generated C for the same parametrized problem is not in this run: cvxpygen is not a
dependency of the toolkit (issue 23 keeps that comparison open).

    python benchmarks/embedded.py [--postures 40] [--repeat 11]

Generating and compiling take two to three minutes (the flattened TALOS core is 190,000 lines).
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
from fundamental.robots.humanoid import Humanoid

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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--postures", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=11)
    args = ap.parse_args()
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    pb = F.posture_blocks(stance)
    cf = F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False))
    print(f"CPU vector flags: {vector_flags()}")
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        out = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, shape="sx",
                               out_dir=Path(tmp) / "talos", forces="min_norm", cone="pyramid")
        blocks = codegen.generate(cf, kinematics=pb, outputs="f:q_r", blocks=("G_b",), structure=DIAGONAL, shape="sx",
                                  out_dir=Path(tmp) / "blocks")  # today's evaluator: the blocks alone
        ev = codegen.load(out)
        call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
        plain = codegen.load(blocks).prepare(pb.evaluator_params([i.name for i in ev.inputs]))
        postures = talos_trajectory(robot, stance, args.postures)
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
                got.append(tracker.solve(stance.f0, o.map("f", "q_r"), o.block("G_b")))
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
    print(f"TALOS feet and hands, min_norm over inner 4-facet pyramids, {n} postures; medians")
    for label, t in rows:
        print(f"  {label:62s} {1e6 * t:8.1f} us  {rows[0][1] / t:6.2f}x of the C loop")
    print(f"  forces: generated against the tracker, worst relative difference {worst:.1e}; statuses equal on "
          f"{same}/{n}")


if __name__ == "__main__":
    main()
