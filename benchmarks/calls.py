"""Calling generated C from Python, side by side in one run (medians), at Allegro size
(n_c = 12, n_q = 16, n_s = 2, n_w = 6, diagonal stiffness, the four named blocks), with and
without preload:

* the generated C in a C loop (the floor);
* ``call()`` of ``ev.prepare(params)`` (buffers bound once, inputs checked in C at every call);
* ``ev(params)``: float64 arrays checked and packed in C (the host entry point);
* ``ev(params)`` with lists (the Python path: converted and checked in numpy);
* ``ev.batch`` of 10,000 instances per instance, on 1 and 2 threads, scalar and on SIMD lanes;
* CasADi's virtual machine, numpy on the closed forms, numpy dense solve of the FGM;

with the goals of issue 13 beside them: prepared <= C + 3 us, validated <= 2 C + 10 us, batch
<= 1.2 C per instance, 2 threads >= 1.8x one, SIMD lanes < 3 us per instance. The machine's speed drifts by up to 2x over
minutes here, so the variants are timed in rounds, each round timing every variant once (the
C loop included), and each is the median over the rounds.

    python benchmarks/calls.py [--repeat 7] [--count 10000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from evaluate import ALLEGRO, STRUCTURE, c_harness, dense_solve  # noqa: E402

import codegen  # noqa: E402
import fundamental as F  # noqa: E402
from codegen import emit, graph  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracles import closed_forms_full_preload, closed_forms_no_preload  # noqa: E402


def timed(f, inner: int) -> float:
    t = time.perf_counter()
    for _ in range(inner):
        f()
    return (time.perf_counter() - t) / inner


def bench(preload: bool, repeat: int, count: int):
    system = F.models.grasp("soft_synergy_elastic", preload=preload)
    cf = F.canonical_form(system)
    p = F.random_params(system, ALLEGRO, np.random.default_rng(0))
    for k in STRUCTURE:
        p[k] = np.diag(np.abs(np.diag(p[k])) + 0.5)
    rng = np.random.default_rng(1)
    stacked = {k: np.repeat(v[None], count, axis=0) * (1 + 0.01 * rng.random((count, 1, 1))) for k, v in p.items()}
    print(f"\nAllegro size, diagonal stiffness, {'with' if preload else 'without'} preload")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ev"
        codegen.generate(cf, sizes=ALLEGRO, structure=STRUCTURE, outputs="named", name="ev", out_dir=out)
        ev = codegen.load(out)
        harness = c_harness(out, "ev", p, 1)
        loop = lambda: harness()[0]  # noqa: E731
        call = ev.prepare(p)
        t0 = time.perf_counter()
        assert ev.lanes() is not None
        print(f"  SIMD lanes built for this host in {time.perf_counter() - t0:.1f} s")
        lists = {k: v.tolist() for k, v in p.items()}
        fn_vm, spec = graph.build(cf, ALLEGRO, STRUCTURE, "named", "mx", "vm")
        vm_args = [ca.DM(i.sparsity, emit.pack(i, p[i.name])) for i in spec.inputs]
        closed = (lambda: closed_forms_full_preload(p)) if preload else (
            lambda: closed_forms_no_preload("soft_synergy_elastic", p))
        dense = dense_solve(system, cf.inputs, ALLEGRO)
        variants = {  # label -> a round's time of one instance
            "generated C in a C loop": loop,
            "prepared call()": lambda: timed(call, 2000),
            "ev(params), checked in C": lambda: timed(lambda: ev(p), 2000),
            "ev(params) with lists (Python path)": lambda: timed(lambda: ev(lists), 100),
            f"batch of {count}, 1 thread, per instance": lambda: timed(lambda: ev.batch(stacked, threads=1), 1) / count,
            f"batch of {count}, 2 threads, per instance": lambda: timed(lambda: ev.batch(stacked, threads=2), 1) / count,
            "batch on SIMD lanes, 1 thread": lambda: timed(lambda: ev.batch(stacked, threads=1, simd=True), 1) / count,
            "batch on SIMD lanes, 2 threads": lambda: timed(lambda: ev.batch(stacked, threads=2, simd=True), 1) / count,
            "CasADi virtual machine": lambda: timed(lambda: fn_vm(*vm_args), 200),
            "numpy on the closed forms": lambda: timed(closed, 50),
            "numpy dense solve of the FGM": lambda: timed(lambda: dense(p), 20),
        }
        rounds = {k: [] for k in variants}
        for _ in range(repeat):
            for k, f in variants.items():
                rounds[k].append(f())
        t = {k: float(np.median(v)) for k, v in rounds.items()}
    labels = list(variants)
    c, one = t[labels[0]], t[labels[4]]
    goals = {labels[1]: c + 3e-6, labels[2]: 2 * c + 10e-6, labels[4]: 1.2 * c, labels[5]: one / 1.8, labels[6]: 3e-6}
    rows = [(k, t[k], goals.get(k)) for k in labels]
    print(f"  {'':44s} {'time':>10s}  {'/ C loop':>8s}  goal")
    for label, secs, goal in rows:
        mark = "" if goal is None else f"<= {goal * 1e6:.2f} us {'met' if secs <= goal else 'NOT met'}"
        print(f"  {label:44s} {secs * 1e6:8.2f} us  {secs / c:7.2f}x  {mark}")
    # per round, 1 and 2 threads run back to back: the median of the rounds' ratios drifts least
    ratio = {k: float(np.median(np.array(rounds[labels[a]]) / np.array(rounds[labels[b]])))
             for k, a, b in (("scalar", 4, 5), ("lanes", 6, 7))}
    print(f"  2 threads / 1 thread (median of the rounds' ratios): {ratio['scalar']:.2f}x scalar, "
          f"{ratio['lanes']:.2f}x on SIMD lanes (goal 1.8x); SIMD lanes / scalar batch, 1 thread: "
          f"{one / t[labels[6]]:.2f}x")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--count", type=int, default=10000)
    args = ap.parse_args(argv)
    for preload in (False, True):
        bench(preload, args.repeat, args.count)


if __name__ == "__main__":
    main()
