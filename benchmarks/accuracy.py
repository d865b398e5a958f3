"""Accuracy, not speed: the three numeric paths against a 34-digit mpmath solve on badly scaled grasps.

For each stack and stiffness scaling (K_c and K_q multiplied by the factors shown), it prints the
worst relative error over a few random instances of the dense solve, the closed forms
(cf.evaluate) and the generated C, with each path's own error estimate and how often it flagged
(an AccuracyWarning, a refused singular block, or a non-zero C status).

    python benchmarks/accuracy.py [--instances 3] [--n-c 6 --n-q 5]

``--coverage N`` measures instead how well the generated C's own estimate covers its true error
(against a refined solve in doubled precision, tests/test_three_way.py): N random instances per
stack at stiffness ratios 10^U(0, 12), K_c (and K_q half the time) diagonal or rotated; it prints
how many returned 0 and 5, how often the true error (all outputs together) exceeds the estimate
where the status is 0 (the goal: never) and over every instance, the largest and median ratio of
error to estimate, and the same for the worst single block measured against its own norm.

    python benchmarks/accuracy.py --coverage 200 [--seed 7]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

import codegen
import fundamental as F
from fundamental.core import dense

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_three_way import coverage, mp_maps  # noqa: E402

SCALES = [(1.0, 1.0), (1e-6, 1e9), (1e9, 1e-3), (1e-3, 1e9), (1.0, 1e12), (1e12, 1.0)]


def run(stack: str, preload: bool, instances: int, sizes: dict):
    system = F.models.grasp(stack, preload=preload)
    cf = F.canonical_form(system)
    used = {str(s) for s in system.size_symbols()}
    sizes = {k: v for k, v in sizes.items() if k in used}
    with tempfile.TemporaryDirectory() as tmp:
        ev = codegen.load(codegen.generate(cf, sizes, outputs="all", name="acc", out_dir=Path(tmp) / "c", command="acc"))
        print(f"\n{system.title}, sizes {sizes}")
        print(f"{'K_c x':>8s} {'K_q x':>8s} | {'dense':>9s} {'est':>9s} | {'closed':>9s} {'est':>9s} | {'C':>9s} | flags")
        for k_c, k_q in SCALES:
            worst = {"dense": 0.0, "closed": 0.0, "C": 0.0}
            est = {"dense": 0.0, "closed": 0.0}
            flags = 0
            for seed in range(instances):
                p = F.random_params(system, sizes, np.random.default_rng(seed))
                p["K_c"], p["K_q"] = k_c * p["K_c"], k_q * p["K_q"]
                exact = mp_maps(system, p, cf.inputs)
                norm = np.linalg.norm(exact)
                for name, make in (("dense", lambda q=p: F.numeric_canonical_form(system, q)),
                                   ("closed", lambda q=p: cf.evaluate(q))):
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always", F.AccuracyWarning)
                        try:
                            form = make()
                        except F.SingularPivot:
                            flags += 1
                            continue
                    flags += bool(caught)
                    worst[name] = max(worst[name], np.linalg.norm(dense.stacked(form) - exact) / norm)
                    est[name] = max(est[name], form.accuracy.error_estimate)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", F.AccuracyWarning)  # status 5 is counted below
                    out = ev.batch({k: v[None] for k, v in p.items()})
                if out.status[0]:
                    flags += 1
                    continue
                got = np.vstack([np.hstack([out.map(o, i)[0] for i in cf.inputs]) for o in cf.outputs])
                worst["C"] = max(worst["C"], np.linalg.norm(got - exact) / norm)
            print(f"{k_c:8.0e} {k_q:8.0e} | {worst['dense']:9.1e} {est['dense']:9.1e} | {worst['closed']:9.1e} "
                  f"{est['closed']:9.1e} | {worst['C']:9.1e} | {flags}/{3 * instances}")


COVERAGE = [("soft_synergy_elastic", False), ("soft_synergy_elastic", True), ("elastic", True), ("rigid", True),
            ("hard_synergy", False)]


def measure_coverage(count: int, seed: int):
    """The C's estimate against its true error over ``count`` random instances per stack."""
    print(f"{'stack':28s} {'n':>5s} {'st 0':>5s} {'st 5':>5s} {'st 1':>5s} | {'err>est (st 0)':>14s} {'all':>4s} "
          f"{'max err/est':>11s} {'median':>8s} | per block: {'err>est (st 0)':>14s} {'max':>8s}")
    for stack, preload in COVERAGE:
        with tempfile.TemporaryDirectory() as tmp:
            status, est, err, blocks = coverage(stack, preload, count, Path(tmp) / "c", seed)
        ok, valid = status == 0, status != 1
        r, rb = err / est, blocks / est
        print(f"{stack + (' preload' if preload else ''):28s} {count:5d} {ok.sum():5d} {(status == 5).sum():5d} "
              f"{(status == 1).sum():5d} | {int((err[ok] > est[ok]).sum()):14d} {int((err[valid] > est[valid]).sum()):4d} "
              f"{r[valid].max():11.2e} {np.median(r[valid]):8.1e} | per block: {int((rb[ok] > 1).sum()):14d} "
              f"{rb[ok].max():8.2e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--coverage", type=int, default=0, help="instances per stack for the C estimate's coverage")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--instances", type=int, default=3)
    ap.add_argument("--n-c", type=int, default=6)
    ap.add_argument("--n-q", type=int, default=5)
    args = ap.parse_args()
    if args.coverage:
        measure_coverage(args.coverage, args.seed)
        return
    sizes = {"n_c": args.n_c, "n_q": args.n_q, "n_s": 2}
    for stack, preload in (("soft_synergy_elastic", True), ("soft_synergy_elastic", False), ("elastic", True)):
        run(stack, preload, args.instances, sizes)


if __name__ == "__main__":
    main()
