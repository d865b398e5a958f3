"""From the posture to the blocks and the contact forces, side by side in one run (medians; this
machine is noisy).

1. Allegro hand (allegro-sphere, 4 fingertips, 16 joints): posture to the named blocks (C_g,
   T_f, R_f, R_u) in one generated C function, in a C loop and from Python, against the numeric
   path (pinocchio parameters, then the symbolic canonical form) and against the blocks-in
   evaluator (the blocks given); goal 20 us in a C loop.
2. TALOS feet and hands (10 contacts, 30 force components, 32 joints), along a posture
   trajectory: posture to R_f and G_b in generated C (prepared call), then the compliance-aware
   optimum with ``forces.ForceTracker`` (DAQP warm-started for pyramids, Clarabel updated for
   exact cones), each stage timed, against today's path (pinocchio stance, blocks-in C, a fresh
   ``forces.optimize``); goals 300 us with pyramids and 600 us with exact cones per posture.

    python benchmarks/posture.py [--repeat 21] [--postures 40]

Generating and compiling the evaluators takes two to three minutes (TALOS's flattened C is
190,000 lines).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import codegen
import fundamental as F
from fundamental import forces
from fundamental.robots.humanoid import Humanoid

sys.path.insert(0, str(Path(__file__).resolve().parent))
from evaluate import c_loop_time  # noqa: E402
from timing import median_time as median  # noqa: E402

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}


def row(label, seconds, base=None, goal=None):
    ratio = f"{base / seconds:9.2f}x" if base else " " * 10
    verdict = f"   goal {goal * 1e6:.0f} us: {'met' if seconds < goal else 'not met'}" if goal else ""
    return f"  {label:58s} {seconds * 1e6:10.1f} us {ratio}{verdict}"


def allegro(tmp: Path, rep: int):
    g = F.examples.load("allegro-sphere")
    pb, cf = F.posture_blocks(g), F.canonical_form(g.system())
    t0 = time.perf_counter()
    out = codegen.generate(cf, kinematics=pb, structure=DIAGONAL, name="allegro", out_dir=tmp / "allegro", shape="sx")
    ev = codegen.load(out)
    t_build = time.perf_counter() - t0
    plain = codegen.generate(cf, sizes={"n_c": 12, "n_q": 16}, structure=DIAGONAL, name="plain", out_dir=tmp / "plain",
                             shape="sx")
    values = pb.values(q=pb.reference["q"] + 0.1)
    params = pb.evaluator_params([i.name for i in ev.inputs], **values)
    numeric = pb.numeric(**values)
    t_numeric = median(lambda: cf.evaluate(pb.numeric(**values)), rep)
    t_params = median(lambda: pb.numeric(**values), rep)
    call = ev.prepare(params)
    t_python = median(call, rep * 20)
    t_loop = c_loop_time(out, "allegro", params, rep)
    t_plain = c_loop_time(plain, "plain", {k: v for k, v in numeric.items() if k in cf.system.parameters}, rep)
    err = max(np.abs(call().map(*pq) - cf.evaluate(numeric).map(*pq)).max() / np.abs(cf.evaluate(numeric).map(*pq)).max()
              for pq in call().pairs())
    print(f"1. Allegro hand, posture to the named blocks ({', '.join(o['name'] for o in ev.meta['outputs'])}); "
          f"medians of {rep}")
    print(row("numeric path: pinocchio parameters + symbolic canonical form", t_numeric, t_numeric))
    print(row("  of which the pinocchio parameters", t_params))
    print(row("generated C from Python (prepared call)", t_python, t_numeric))
    print(row("generated C in a C loop", t_loop, t_numeric, goal=20e-6))
    print(row("blocks-in C evaluator in a C loop (blocks given, not computed)", t_plain, t_numeric))
    print(f"  generate + compile + load: {t_build:.0f} s; C against the numeric path: {err:.1e}")


def talos_trajectory(robot, stance, n: int) -> list:
    """Postures along a straight path in joint space from half-sitting (base and forces fixed)."""
    direction = np.random.default_rng(0).standard_normal(robot.n_q)
    return [robot.q[7:] + s * direction for s in np.linspace(0.01, 0.03, n)]


def talos(tmp: Path, rep: int, n: int):
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    pb = F.posture_blocks(stance)
    system = F.models.humanoid("elastic", geometric=True, com=False)
    cf = F.canonical_form(system)
    t0 = time.perf_counter()
    out = codegen.generate(cf, kinematics=pb, outputs="f:q_r", blocks=("G_b",), structure=DIAGONAL, name="talos",
                           out_dir=tmp / "talos", shape="sx")
    ev = codegen.load(out)
    t_build = time.perf_counter() - t0
    postures = talos_trajectory(robot, stance, n)
    call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs], q=postures[0]))
    q_in = call.inputs["q"]

    def blocks(q):
        q_in[:, 0] = q
        o = call()
        return o.map("f", "q_r"), o.block("G_b")

    print(f"\n2. TALOS feet and hands along {n} postures: {stance.n_c} force components, {robot.n_q} joints; medians")
    t_c = median(lambda: [blocks(q) for q in postures], rep) / n
    print(row("posture to R_f and G_b in generated C (prepared call)", t_c))
    t_loop = c_loop_time(out, "talos", pb.evaluator_params([i.name for i in ev.inputs], q=postures[0]), rep)
    print(row("  the same in a C loop", t_loop))
    R_f, G_b = blocks(postures[0])
    t_basis = median(lambda: forces.ForceTracker._basis(R_f, G_b), rep * 5)
    print(row("basis E of range R_f in ker G_b (one SVD, numpy)", t_basis))
    for cone, objective, goal in (("inner", "min_norm", 300e-6), ("exact", "margin", 600e-6)):
        tracker = forces.ForceTracker(contacts, objective, cone)

        def pipeline(tracker=tracker):
            out = []
            for q in postures:
                R, G = blocks(q)
                out.append(tracker.solve(stance.f0, R, G))
            return out
        results = pipeline()
        solver_own = np.median([r.solve_time for r in results])
        t_end = median(pipeline, rep) / n
        t_solve = median(lambda tracker=tracker: tracker.solve(stance.f0, R_f, G_b), rep * 5)
        label = f"{cone} {objective} ({tracker.solver})"
        print(f"  {label}: {sum(r.ok for r in results)}/{n} optimal, rebuilt at {sum(r.rebuilt for r in results)}")
        print(row("    tracker.solve (basis, update, solve, check)", t_solve))
        print(row("      of which the solver's own time", solver_own))
        print(row("    end to end per posture", t_end, goal=goal))
        print(row("    today: pinocchio stance + blocks-in C + fresh optimize", today(robot, stance, contacts, cone,
                                                                                     objective, postures, rep),
                  ))
    print(f"  generate + compile + load: {t_build:.0f} s")


_TODAY = {}


def today(robot, stance, contacts, cone, objective, postures, rep) -> float:
    """The path without posture evaluators: pinocchio's stance, R_f from a blocks-in evaluator,
    ``forces.optimize`` on a fresh force set (a few postures: it is slow)."""
    from fundamental.robots.posture import stance_at

    if "ev" not in _TODAY:
        system = F.models.humanoid("elastic", geometric=True, com=False)
        with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
            out = codegen.generate(F.canonical_form(system), sizes={"n_c": stance.n_c, "n_q": robot.n_q},
                                   structure=DIAGONAL, outputs="f:q_r", name="today", out_dir=Path(tmp) / "c")
            _TODAY["ev"] = codegen.load(out)
    ev = _TODAY["ev"]

    def one(q):
        st = stance_at(stance, {"base": robot.q[:7], "q": q, "f_0": stance.f0})
        R_f = ev(st.params("elastic", True, False)).map("f", "q_r")
        return forces.optimize(forces.compliant_set(st, R_f=R_f), contacts, objective, cone)
    few = postures[:5]
    return median(lambda: [one(q) for q in few], max(3, rep // 4)) / len(few)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--postures", type=int, default=40)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        allegro(Path(tmp), args.repeat)
        talos(Path(tmp), args.repeat, args.postures)


if __name__ == "__main__":
    main()
