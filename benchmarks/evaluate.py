"""One evaluation of the four named blocks, seven ways, side by side in one run (medians).

At Allegro-hand sizes (n_c = 12, n_q = 16, n_s = 2, n_w = 6; diagonal K_c, K_q, K_sigma),
with and without preload, and at two and three times those sizes:

* generated C called in a C loop (a small C harness around the generated evaluator), in each
  code shape (sx, mx, kernel) with the loader's flags, and the kernel shape also with the host's
  own (-march=native -ffp-contract=fast: the vector units and FMA of this CPU, as numpy's BLAS
  picks them at run time);
* generated C called from Python (ctypes, one call per evaluation, packing included);
* CasADi's virtual machine (the same casadi.Function called from Python);
* numpy on the closed forms of docs/theory/canonical-forms.md;
* numpy dense solve of the whole FGM (what SoftGrasp does);
* the flop count of the generated algorithm and its lower bound at one double-precision FMA
  per cycle, from the CPU clock in /proc/cpuinfo;

plus the code size and compile time of each code shape (a compile past --cap is given up), and
the CPU's vector flags. This machine is noisy (shared cores): medians, of the CPU time of the
timing thread by default (--clock cpu: the C loop's CLOCK_THREAD_CPUTIME_ID, Python's
time.thread_time; OpenBLAS held to one thread so that its work is the thread's), or of wall time.

    python benchmarks/evaluate.py [--scales 1,2,3] [--repeat 7] [--cap 120] [--shapes sx,mx,kernel]
                                  [--clock cpu|wall]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: its work then runs in the timed thread
os.environ.setdefault("OMP_NUM_THREADS", "1")

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

import codegen  # noqa: E402
import fundamental as F  # noqa: E402
from codegen import emit, graph  # noqa: E402
from codegen.build import compiler  # noqa: E402
from codegen.toolchain import cflags  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from oracles import closed_forms_full_preload, closed_forms_no_preload  # noqa: E402
from timing import median_time  # noqa: E402

ALLEGRO = {"n_c": 12, "n_q": 16, "n_s": 2}
STRUCTURE = {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"}
ARITH = {getattr(ca, f"OP_{n}") for n in ("ADD", "SUB", "MUL", "DIV", "NEG", "SQRT", "FABS", "SQ", "TWICE", "INV",
                                          "FMIN", "FMAX", "IF_ELSE_ZERO", "LT", "LE")}

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "NAME.h"
INPUT_DECLS
OUTPUT_DECLS
static double work[UNAME_WORK_SIZE];
static double now(void) { struct timespec t; clock_gettime(CLOCK, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(void) {
  int r, k, inner = INNER;
  double best[REPEAT];
  for (r = 0; r < REPEAT; ++r) {
    double t0 = now();
    for (k = 0; k < inner; ++k) NAME_eval(ARGS, work);
    best[r] = (now() - t0) / inner;
  }
  for (r = 0; r < REPEAT; ++r) printf("%.9e\n", best[r]);
  return 0;
}
"""


def flops(fn_sx: ca.Function) -> int:
    return sum(1 for k in range(fn_sx.n_instructions()) if fn_sx.instruction_id(k) in ARITH)


# The host's own flags for the kernel shape: this CPU's vector units, and FMA (ISO C modes do not
# contract a * b + c by default)
NATIVE = ["-march=native", "-ffp-contract=fast"]
C_CLOCKS = {"cpu": "CLOCK_THREAD_CPUTIME_ID", "wall": "CLOCK_MONOTONIC"}


def c_harness(out: Path, name: str, params: dict, repeat: int, extra=(), clock: str = "cpu"):
    """A C loop over the evaluator, compiled once (with the loader's flags and ``extra``): a
    callable returning ``repeat`` times (s)."""
    meta = codegen.build.read_manifest(out)
    inputs = [graph.InputSpec(i["name"], i["rows"], i["cols"], i["structure"], "") for i in meta["inputs"]]
    decls = "\n".join(f"static const double in_{i.name}[] = {{ {emit.c_array(emit.pack(i, params[i.name]))} }};"
                      for i in inputs)
    outs = "\n".join(f"static double out_{o['name']}[{o['rows'] * o['cols']}];" for o in meta["outputs"])
    args = ", ".join([f"in_{i.name}" for i in inputs] + [f"out_{o['name']}" for o in meta["outputs"]])
    src = (HARNESS.replace("UNAME", name.upper()).replace("NAME", name).replace("INPUT_DECLS", decls)
           .replace("OUTPUT_DECLS", outs).replace("ARGS", args).replace("REPEAT", str(repeat))
           .replace("INNER", "2000").replace("CLOCK", C_CLOCKS[clock]))
    (out / "bench_main.c").write_text(src)
    exe = out / f"bench{'_native' if extra else ''}"
    subprocess.run([compiler(), *cflags(meta["shape"]), *extra, "-o", str(exe), str(out / "bench_main.c"),
                    str(out / f"{name}.c"), "-lm"], check=True)
    return lambda: [float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True,
                                                     check=True).stdout.split()]


def c_loop_time(out: Path, name: str, params: dict, repeat: int, extra=(), clock: str = "cpu") -> float:
    return statistics.median(c_harness(out, name, params, repeat, extra, clock)())


def dense_solve(system, inputs, sizes):
    """The whole FGM assembled from its blocks and solved densely, as SoftGrasp does."""
    from fundamental.core import dense
    from fundamental.core.algebra import BlockEvaluator as Evaluator

    size_syms = {s: sizes[str(s)] for s in system.size_symbols()}
    rs, cs = dense.row_slices(system, size_syms), dense.column_slices(system, size_syms)
    blocks = [(rs[system.equations[i].name], cs[system.variables[j].name], poly)
              for (i, j), poly in system.poly_blocks().items()]
    n_r, n_c = max(s.stop for s in rs.values()), max(s.stop for s in cs.values())
    dep = np.concatenate([np.arange(cs[v.name].start, cs[v.name].stop) for v in system.variables
                          if v.name not in inputs])
    ind = np.concatenate([np.arange(cs[n].start, cs[n].stop) for n in inputs])

    def compiled(poly):
        """Each block as the numpy expression a hand-written assembly would use."""
        terms = []
        for word, c in poly.terms.items():
            terms.append((float(c), [(a.sym.name, a.T) for a in word], Evaluator({}, size_syms).dim(poly.rows)))

        def value(p):
            out = 0.0
            for c, word, n in terms:
                acc = np.eye(n) if not word else None
                for name, t in word:
                    x = p[name].T if t else p[name]
                    acc = x if acc is None else acc @ x
                out = out + c * acc
            return out
        return value

    fills = [(r, c, compiled(poly)) for r, c, poly in blocks]

    def run(p):
        phi = np.zeros((n_r, n_c))
        for r, c, value in fills:
            phi[r, c] = value(p)
        return -np.linalg.solve(phi[:, dep], phi[:, ind])
    return run


def compile_time(out: Path, name: str, cap: float, extra=()):
    """Seconds to compile the evaluator with the loader's flags (codegen.toolchain.cflags: -O1
    for flattened code, -O2 for kernel calls, -O3 for loop kernels) and ``extra``, or None past
    the cap."""
    flags = [*cflags(codegen.build.read_manifest(out)["shape"]), *extra]
    t = time.perf_counter()
    try:
        subprocess.run([compiler(), *flags, "-c", "-o", str(out / "x.o"), str(out / f"{name}.c")], check=True,
                       timeout=cap)
    except subprocess.TimeoutExpired:
        return None
    return time.perf_counter() - t


def row(label, value, base=None):
    ratio = f"{base / value:8.1f}x" if base else ""
    return f"  {label:44s} {value * 1e6:10.2f} us {ratio}"


def vector_flags() -> str:
    """The CPU's vector extensions (what -march=native may use)."""
    flags = set()
    for line in open("/proc/cpuinfo"):
        if line.startswith("flags"):
            flags |= set(re.findall(r"\b(avx\S*|fma|sse4_2)\b", line))
    return " ".join(sorted(flags)) or "none of avx*, fma, sse4_2"


def bench(scale: int, preload: bool, repeat: int, mhz: float, cap: float, shapes=("sx", "mx", "kernel"),
          clock: str = "cpu"):
    sizes = {k: v * scale for k, v in ALLEGRO.items()}
    system = F.models.grasp("soft_synergy_elastic", preload=preload)
    cf = F.canonical_form(system)
    p = F.random_params(system, sizes, np.random.default_rng(0))
    for k in STRUCTURE:
        p[k] = np.diag(np.diag(p[k]))
    print(f"\nsizes {sizes}, n_w 6, diagonal stiffness, {'with' if preload else 'without'} preload")
    fn_sx, spec = graph.build(cf, sizes, STRUCTURE, "named", "sx", "bench")
    n_flops = flops(fn_sx)
    bound = n_flops / 2 / (mhz * 1e6)  # one FMA (2 flops) per cycle
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for shape in shapes:
            out = Path(tmp) / shape
            codegen.generate(cf, sizes=sizes, structure=STRUCTURE, outputs="named", name=f"b{shape}",
                             out_dir=out, shape=shape)
            lines = (out / f"b{shape}.c").read_text().count("\n")
            ct = compile_time(out, f"b{shape}", cap)
            loop = c_loop_time(out, f"b{shape}", p, repeat, clock=clock) if ct is not None else None
            results[shape] = dict(lines=lines, compile=ct, loop=loop, ev=codegen.load(out) if ct is not None else None)
            if shape == "kernel":  # the same source with the host's flags
                ct = compile_time(out, f"b{shape}", cap, NATIVE)
                loop = c_loop_time(out, f"b{shape}", p, repeat, NATIVE, clock) if ct is not None else None
                results["kernel native"] = dict(lines=lines, compile=ct, loop=loop, ev=None)
        ev = next(r["ev"] for r in results.values() if r["ev"] is not None)
        fn_vm = graph.build(cf, sizes, STRUCTURE, "named", "mx", "vm")[0]
        vm_args = [ca.DM(i.sparsity, emit.pack(i, p[i.name])) for i in spec.inputs]
        closed = (lambda: closed_forms_full_preload(p)) if preload else (
            lambda: closed_forms_no_preload("soft_synergy_elastic", p))
        dense = dense_solve(system, cf.inputs, sizes)
        t_dense = median_time(lambda: dense(p), repeat, 20, clock)
        t_closed = median_time(closed, repeat, 50, clock)
        print(row("numpy dense solve of the whole FGM (SoftGrasp)", t_dense))
        print(row("numpy on the closed forms (docs/theory/canonical-forms.md)", t_closed, t_dense))
        print(row("CasADi virtual machine (MX, from Python)", median_time(lambda: fn_vm(*vm_args), repeat, 200, clock),
                  t_dense))
        print(row("generated C from Python (ctypes)", median_time(lambda: ev(p), repeat, 200, clock), t_dense))
        for shape, r in results.items():
            loop = r["loop"]
            print(row(f"generated C in a C loop ({shape})", loop, t_dense) if loop else
                  f"  {'generated C in a C loop (' + shape + ')':44s}   not built (compile > {cap:.0f} s)")
        print(row(f"flop bound: {n_flops} flops at 1 FMA/cycle, {mhz:.0f} MHz", bound, t_dense))
        best_shape = min((s for s in results if results[s]["loop"]), key=lambda s: results[s]["loop"])
        best = results[best_shape]["loop"]
        print(f"  best generated C ({best_shape}) / flop bound: {best / bound:.1f}x; numpy dense solve / best C: "
              f"{t_dense / best:.0f}x; numpy closed forms / best C: {t_closed / best:.1f}x")
        for shape, r in results.items():
            ct = f"{r['compile']:6.2f} s" if r["compile"] is not None else f"> {cap:.0f} s"
            how = "the loader's flags" + (" + " + " ".join(NATIVE) if shape.endswith("native") else "")
            print(f"  shape {shape}: {r['lines']:8d} lines of C, compile {ct} (gcc, {how})")
        chosen = emit.choose_shape(cf, sizes, graph.resolve_structure(system, STRUCTURE), "named", "auto", "a")[1]
        print(f"  auto picks {chosen.shape}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scales", default="1,2,3")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--cap", type=float, default=120.0, help="seconds before a compile is given up")
    ap.add_argument("--shapes", default="sx,mx,kernel", help="the code shapes to build and time")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu", help="time the thread's CPU time, or wall time")
    ap.add_argument("--preload", choices=("both", "with", "without"), default="both")
    args = ap.parse_args()
    mhz = float(next(line.split(":")[1] for line in open("/proc/cpuinfo") if line.startswith("cpu MHz")))
    print(f"CPU vector flags: {vector_flags()}; {mhz:.0f} MHz; clock: {args.clock} time")
    preloads = {"both": (False, True), "with": (True,), "without": (False,)}[args.preload]
    for scale in (int(s) for s in args.scales.split(",")):
        for preload in preloads:
            bench(scale, preload, args.repeat, mhz, args.cap, tuple(args.shapes.split(",")), args.clock)


if __name__ == "__main__":
    main()
