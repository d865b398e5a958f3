"""Derivation time: GEROME-B on block symbols against SymPy on scalar symbols, side by side.

For each named stack with preload it prints the median time to derive every map of the
canonical form with block (matrix) symbols, at symbolic sizes; then the naive alternative on
the smallest planar case (n_c = 4, n_q = 4, n_s = 1, n_p = 1, n_w = 3): every block an explicit
matrix of scalar symbols, Phi_D^{-1} Phi_I solved by SymPy, stopped at a cap; and the ratio.

A row whose naive solve ran past the cap says "> N s"; one whose solve (or derivation) failed says
so, with the exception's type and message, in the table and on stderr, and the run then exits 1.

SymPy's LUsolve alone returns quickly, but what it returns is an unsimplified expression DAG
that is not a formula (on the full FGE a node count of it did not finish in 300 s here). A
formula needs the entries simplified, so the naive time is LUsolve plus ``sympy.cancel`` of
one entry of the grasp compliance block, the least a user must do to read one number of it.

    python benchmarks/derive.py [--repeat 5] [--cap 60] [--stacks vsa,soft_synergy_vsa]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import signal
import statistics
import sys
import time
from dataclasses import dataclass

import sympy as sp

import fundamental as F
from fundamental.models import NAMED_STACKS

# every size a stack can have: the variable-stiffness stacks' n_p too (without it, it stayed a
# symbol that reached int() in naive_solve: "TypeError: Cannot convert symbols to int")
SMALL = {"n_c": 4, "n_q": 4, "n_s": 1, "n_p": 1}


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
    if system.size_symbols():  # a stack with a size SMALL does not fix: said, not an int() of a symbol
        raise ValueError(f"{stack}: sizes {sorted(map(str, system.size_symbols()))} are not fixed by SMALL")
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


def _worker(stack, conn):
    """The naive solve in a process of its own (the cap kills it): its times, or its crash, sent
    to the parent as they come."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it kills this one
    try:
        t = time.perf_counter()
        m, r, c = naive_solve(stack)
        conn.send(("solve", time.perf_counter() - t))
        sp.cancel(m[r, c])
        conn.send(("formula", time.perf_counter() - t))
    except Exception as e:  # noqa: BLE001 - whatever stops the naive solve is its result: a crash, by type and message
        conn.send(("crash", crash_text(e)))
    finally:
        conn.close()


def crash_text(e: BaseException) -> str:
    """An exception as one line: its type and message."""
    message = " ".join(str(e).split())
    return f"{type(e).__name__}: {message}" if message else type(e).__name__


@dataclass
class Naive:
    """What the naive path came to: its times (None: not reached), its crash, or the cap."""

    solve: float | None = None
    formula: float | None = None
    crash: str | None = None
    timed_out: bool = False


def naive_time(stack: str, cap: float) -> Naive:
    ctx = mp.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_worker, args=(stack, send), daemon=True)
    proc.start()
    send.close()  # the worker holds the sending end: its exit ends the pipe
    try:
        proc.join(cap)
        timed_out = proc.is_alive()
    finally:  # the cap, or Ctrl-C here: the worker never outlives its row
        if proc.is_alive():
            proc.kill()
        proc.join()
    out = {}
    while receive.poll():
        try:
            key, value = receive.recv()
        except EOFError:
            break
        out[key] = value
    crash = out.get("crash")
    if crash is None and not timed_out and "formula" not in out:  # killed by a signal, or out of memory
        crash = f"the worker died (exit code {proc.exitcode})"
    return Naive(out.get("solve"), out.get("formula"), crash, timed_out)


def row(stack: str, t: float | None, naive: Naive, cap: float) -> str:
    """One line of the table; a crash in its own words at the end, a timeout as "> cap"."""
    def shown(value, capped):
        if value is not None:
            return f"{value:.2f} s"
        return "crash" if naive.crash else capped
    derive = f"{t * 1e3:9.1f} ms" if t is not None else f"{'crash':>12s}"
    solve = shown(naive.solve, f"> {cap:.0f} s")
    formula = shown(naive.formula, f"> {cap:.0f} s (cap)")
    if t is None or naive.crash:
        ratio = "-"
    else:
        ratio = f"{naive.formula / t:.0f}x" if naive.formula is not None else f"> {cap / t:.0f}x"
    line = f"{stack:22s} {derive} {solve:>15s} {formula:>20s} {ratio:>8s}"
    return line + (f"  {naive.crash}" if naive.crash else "")


def run(stack: str, repeat: int, cap: float) -> tuple[str, str | None]:
    """The row of ``stack`` and its crash (None: none)."""
    try:
        t, derive_crash = derive_time(stack, repeat), None
    except Exception as e:  # noqa: BLE001 - a failed derivation is a crash of the row, not of the run
        t, derive_crash = None, crash_text(e)
    naive = naive_time(stack, cap) if derive_crash is None else Naive(crash=derive_crash)
    return row(stack, t, naive, cap), naive.crash


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per derivation (median quoted)")
    ap.add_argument("--cap", type=float, default=60.0, help="seconds before the naive solve is stopped")
    ap.add_argument("--stacks", default=",".join(NAMED_STACKS), help="comma-separated named stacks (default all)")
    args = ap.parse_args()
    stacks = [s.strip() for s in args.stacks.split(",")]
    unknown = [s for s in stacks if s not in NAMED_STACKS]
    if unknown or not args.repeat >= 1 or not 0 < args.cap < 1e6:
        ap.error(f"--stacks: unknown {unknown}; known {list(NAMED_STACKS)}" if unknown
                 else "--repeat: at least 1; --cap: seconds above 0")
    print(f"{'stack (with preload)':22s} {'GEROME-B':>12s} {'SymPy LUsolve':>15s} {'+ cancel C_g[0,0]':>20s} {'ratio':>8s}")
    print(f"{'':22s} {'block syms':>12s} {'scalar symbols, n_c=4 n_q=4 n_s=1 n_p=1 n_w=3':>44s}")
    crashed = []
    try:
        for stack in stacks:
            line, crash = run(stack, args.repeat, args.cap)
            print(line, flush=True)
            if crash:
                crashed.append(stack)
                print(f"derive.py: {stack}: crashed: {crash}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        print("derive.py: interrupted", file=sys.stderr)
        return 130
    if crashed:
        print(f"derive.py: {len(crashed)} of {len(stacks)} rows crashed ({', '.join(crashed)})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
