"""The humanoid pipeline on TALOS, side by side in one run (medians; this machine is noisy).

TALOS half-sitting, 10 contacts (8 sole corners, 2 grippers: 30 force components, 32 joints):

1. the numeric FLME parameters from pinocchio (kinematics, G_b, J, J_g, J_gb, the geometric and
   gravity terms), with the reference forces given (as a controller has them) and computed
   (minimum-norm forces in exact cones, Clarabel);
2. the controllable contact forces R_f = M[f, q_r]: dense solve of the whole FLME in numpy,
   the closed form in numpy, generated C from Python (ctypes) and in a C loop;
3. one contact-force optimization over the compliance-aware set per cone model and solver:
   the whole ``forces.optimize`` call and the solver's own time (CasADi's t_wall_solver,
   Clarabel's solve_time);
4. one posture end to end: parameters, R_f in generated C, the compliance-aware optimum with
   exact cones, against the goal of 1 ms.

    python benchmarks/humanoid.py [--repeat 21]
"""

from __future__ import annotations

import argparse
import statistics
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

STRUCTURE = {"K_c": "diagonal", "K_q": "diagonal"}
SOLVERS = [("exact", "min_norm", "clarabel"), ("exact", "margin", "clarabel"),
           ("inner", "min_norm", "daqp"), ("inner", "min_norm", "qpoases"),
           ("inner", "margin", "highs"), ("inner", "margin", "qpoases"), ("exact", "barrier", None)]


def row(label, seconds, base=None):
    ratio = f"{base / seconds:9.1f}x" if base else ""
    return f"  {label:60s} {seconds * 1e6:11.1f} us {ratio}"


def solver_time(fs, contacts, cone, objective, solver, repeat):
    """The solver's own wall time, from its statistics (median); None for the Newton barrier."""
    times = [forces.optimize(fs, contacts, objective, cone, solver=solver).solve_time for _ in range(repeat)]
    return statistics.median(times) if times[0] is not None else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=21)
    args = ap.parse_args()
    rep = args.repeat
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    print(f"TALOS {robot.info['posture']}: {stance.n_c} force components, {robot.n_q} joints, "
          f"{len(contacts)} contacts; medians of {rep}")

    print("\n1. numeric FLME parameters (pinocchio)")
    t_given = median(lambda: robot.stance(contacts, f0=stance.f0), rep)
    t_full = median(lambda: robot.stance(contacts), rep)
    print(row("reference forces given", t_given))
    print(row("reference forces computed (min-norm, exact cones)", t_full))

    print("\n2. R_f = M[f, q_r] (elastic joints, geometric and gravity terms)")
    system = F.models.humanoid("elastic", geometric=True, com=False)
    p = stance.params("elastic", True, False)
    cf = F.canonical_form(system)
    t_dense = median(lambda: F.numeric_canonical_form(system, p).map("f", "q_r"), rep)
    t_closed = median(lambda: cf.evaluate(p).map("f", "q_r"), rep)
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        t0 = time.perf_counter()
        out = codegen.generate(cf, sizes={"n_c": stance.n_c, "n_q": robot.n_q}, structure=STRUCTURE,
                               outputs="f:q_r", name="talos_rf", out_dir=Path(tmp) / "c")
        ev = codegen.load(out)
        t_compile = time.perf_counter() - t0
        R_c = ev(p).map("f", "q_r")
        err = np.abs(R_c - F.numeric_canonical_form(system, p).map("f", "q_r")).max() / np.abs(R_c).max()
        t_ctypes = median(lambda: ev(p), rep * 10)
        t_loop = c_loop_time(out, "talos_rf", p, rep)
        print(row("numpy dense solve of the whole FLME", t_dense, t_dense))
        print(row("numpy closed form (symbolic canonical form evaluated)", t_closed, t_dense))
        print(row("generated C from Python (ctypes, packing included)", t_ctypes, t_dense))
        print(row("generated C in a C loop", t_loop, t_dense))
        print(f"  generate + compile + load: {t_compile:.1f} s; C against the dense solve: {err:.1e}")

        print("\n3. one optimization over the compliance-aware set")
        fs = forces.compliant_set(stance, R_f=R_c)
        for cone, objective, solver in SOLVERS:
            res = forces.optimize(fs, contacts, objective, cone, solver=solver)
            whole = median(lambda o=objective, c=cone, s=solver: forces.optimize(fs, contacts, o, c, solver=s), rep)
            own = solver_time(fs, contacts, cone, objective, solver, rep)
            label = f"{cone:5s} {objective:8s} {res.solver:8s} ({res.status}, value {res.value:.4g})"
            print(row(label, whole) + (f"   solver itself {own * 1e6:8.1f} us" if own else ""))

        print("\n4. one posture end to end: parameters, R_f in C, compliance-aware optimum (exact cones)")

        def pipeline():
            st = robot.stance(contacts, f0=stance.f0)
            R = ev(st.params("elastic", True, False)).map("f", "q_r")
            return forces.optimize(forces.compliant_set(st, R_f=R), contacts, "margin", "exact")
        t_pipe = median(pipeline, rep)
        print(row("total", t_pipe) + f"   goal 1000 us: {'met' if t_pipe < 1e-3 else 'not met'}")
        print(row("  of which parameters", t_given))
        print(row("  of which R_f in C", t_ctypes))
        print(row("  of which the optimization (with building the set)", t_pipe - t_given - t_ctypes))


if __name__ == "__main__":
    main()
