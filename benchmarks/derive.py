"""Derivation time: GEROME-B on block symbols against SymPy on scalar symbols, side by side.

For each named stack with preload it prints the median time to derive every map of the
canonical form with block (matrix) symbols, at symbolic sizes; then the naive alternative on
the smallest planar case (n_c = 4, n_q = 4, n_s = 1, n_w = 3): every block an explicit matrix
of scalar symbols, Phi_D^{-1} Phi_I solved by SymPy, stopped at a cap; and the ratio.

SymPy's LUsolve alone returns quickly, but what it returns is an unsimplified expression DAG
that is not a formula (on the full FGE a node count of it did not finish in 300 s here). A
formula needs the entries simplified, so the naive time is LUsolve plus ``sympy.cancel`` of
one entry of the grasp compliance block, the least a user must do to read one number of it.

    python benchmarks/derive.py [--repeat 5] [--cap 60]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import time

import sympy as sp

import fundamental as F
from fundamental.models import NAMED_STACKS

SMALL = {"n_c": 4, "n_q": 4, "n_s": 1}


def derive_time(stack: str, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        system = F.models.grasp(stack, preload=True)
        t = time.perf_counter()
        cf = F.canonical_form(system)
        for o in cf.outputs:
            for i in cf.inputs:
                cf.poly(o, i)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def scalar_matrix(name: str, rows: int, cols: int, symmetric: bool) -> sp.Matrix:
    def entry(i, j):
        if symmetric and j < i:
            i, j = j, i
        return sp.Symbol(f"{name}_{i}{j}")
    return sp.Matrix(rows, cols, entry)


def naive_solve(stack: str):
    """Phi_D^{-1} Phi_I with scalar symbols everywhere (what a hand-rolled SymPy user does)."""
    system = F.models.grasp(stack, preload=True, n_w=3, sizes=SMALL)
    values = {}
    for name, p in system.parameters.items():
        r, c = (int(d) for d in p.sympy().shape)
        values[p.sympy()] = scalar_matrix(name, r, c, p.structure == "spd")
    blocks = [[sp.Matrix(system.block(e.name, v.name).subs(values).doit()) for v in system.variables]
              for e in system.equations]
    phi = sp.Matrix(sp.BlockMatrix([[sp.ImmutableMatrix(b) for b in row] for row in blocks]).as_explicit())
    sizes = [int(v.size) for v in system.variables]
    starts = [sum(sizes[:k]) for k in range(len(sizes))]
    dep = [j for k, v in enumerate(system.variables) if v.name not in system.default_inputs
           for j in range(starts[k], starts[k] + sizes[k])]
    ind = [j for k, v in enumerate(system.variables) if v.name in system.default_inputs
           for j in range(starts[k], starts[k] + sizes[k])]
    m = -phi[:, dep].LUsolve(phi[:, ind])
    # row of u's first entry, column of w_e's first entry: C_g[0, 0]
    dep_names = [v.name for v in system.variables if v.name not in system.default_inputs for _ in range(int(v.size))]
    ind_names = [v.name for v in system.variables if v.name in system.default_inputs for _ in range(int(v.size))]
    return m, dep_names.index("u"), ind_names.index("w_e")


def _worker(stack, queue):
    t = time.perf_counter()
    m, r, c = naive_solve(stack)
    queue.put(("solve", time.perf_counter() - t))
    sp.cancel(m[r, c])
    queue.put(("formula", time.perf_counter() - t))


def naive_time(stack: str, cap: float):
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_worker, args=(stack, queue))
    proc.start()
    proc.join(cap)
    if proc.is_alive():
        proc.kill()
        proc.join()
    out = {}
    while not queue.empty():
        key, value = queue.get()
        out[key] = value
    return out.get("solve"), out.get("formula")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per derivation (median quoted)")
    ap.add_argument("--cap", type=float, default=60.0, help="seconds before the naive solve is stopped")
    args = ap.parse_args()
    print(f"{'stack (with preload)':22s} {'GEROME-B':>12s} {'SymPy LUsolve':>15s} {'+ cancel C_g[0,0]':>20s} {'ratio':>8s}")
    print(f"{'':22s} {'block syms':>12s} {'scalar symbols, n_c=4 n_q=4 n_s=1 n_w=3':>44s}")
    for stack in NAMED_STACKS:
        t = derive_time(stack, args.repeat)
        solve, formula = naive_time(stack, args.cap)
        solve_s = f"{solve:.2f} s" if solve is not None else f"> {args.cap:.0f} s"
        formula_s = f"{formula:.2f} s" if formula is not None else f"> {args.cap:.0f} s (cap)"
        ratio = f"{formula / t:.0f}x" if formula is not None else f"> {args.cap / t:.0f}x"
        print(f"{stack:22s} {t * 1e3:9.1f} ms {solve_s:>15s} {formula_s:>20s} {ratio:>8s}", flush=True)


if __name__ == "__main__":
    main()
