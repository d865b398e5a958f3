"""What the generated C's accuracy estimate costs, on the Allegro evaluator (n_c = 12, n_q = 16,
n_s = 2, n_w = 6; diagonal stiffness; the four named blocks), with and without preload.

The same evaluator source is compiled twice into the C loop of benchmarks/evaluate.py, once as
generated and once with -D<NAME>_ESTIMATE_ACCURACY=0 (the estimate left out), and both are timed
in alternating rounds of the same run (this machine's speed drifts): the medians and their ratio
are printed, with the goal (at most 1.15) and the CPU's vector flags.

    python benchmarks/accuracy_cost.py [--rounds 9] [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from evaluate import ALLEGRO, HARNESS, STRUCTURE  # noqa: E402

import codegen  # noqa: E402
import fundamental as F  # noqa: E402
from codegen import emit, graph  # noqa: E402
from codegen.toolchain import cflags, compiler  # noqa: E402

GOAL = 1.15
VECTOR_FLAGS = ("sse2", "sse4_2", "avx", "avx2", "fma", "avx512f")


def vector_flags() -> str:
    """The SIMD features of this CPU (from /proc/cpuinfo), or 'unknown'."""
    try:
        line = next(ln for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith(("flags", "Features")))
    except (OSError, StopIteration):
        return "unknown"
    have = set(line.split(":", 1)[1].split())
    return " ".join(f for f in VECTOR_FLAGS if f in have) or "none of " + " ".join(VECTOR_FLAGS)


def loops(out: Path, name: str, params: dict, repeat: int) -> dict:
    """Two C loops over the evaluator (with and without the estimate): name -> callable giving
    ``repeat`` times per call (s)."""
    meta = codegen.build.read_manifest(out)
    inputs = [graph.InputSpec(i["name"], i["rows"], i["cols"], i["structure"], "") for i in meta["inputs"]]
    decls = "\n".join(f"static const double in_{i.name}[] = {{ {emit.c_array(emit.pack(i, params[i.name]))} }};"
                      for i in inputs)
    outs = "\n".join(f"static double out_{o['name']}[{o['rows'] * o['cols']}];" for o in meta["outputs"])
    args = ", ".join([f"in_{i.name}" for i in inputs] + [f"out_{o['name']}" for o in meta["outputs"]])
    src = (HARNESS.replace("UNAME", name.upper()).replace("NAME", name).replace("INPUT_DECLS", decls)
           .replace("OUTPUT_DECLS", outs).replace("ARGS", args).replace("REPEAT", str(repeat))
           .replace("INNER", "2000"))
    (out / "bench_main.c").write_text(src)
    made = {}
    for label, extra in (("with the estimate", []), ("without", [f"-D{name.upper()}_ESTIMATE_ACCURACY=0"])):
        exe = out / f"bench_{len(made)}"
        subprocess.run([compiler(), *cflags(meta["shape"]), *extra, "-o", str(exe), str(out / "bench_main.c"),
                        str(out / f"{name}.c"), "-lm"], check=True)
        made[label] = lambda exe=exe: [float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True,
                                                                         check=True).stdout.split()]
    return made


def bench(preload: bool, rounds: int, repeat: int):
    system = F.models.grasp("soft_synergy_elastic", preload=preload)
    cf = F.canonical_form(system)
    p = F.random_params(system, ALLEGRO, np.random.default_rng(0))
    for k in STRUCTURE:
        p[k] = np.diag(np.abs(np.diag(p[k])) + 0.5)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ev"
        codegen.generate(cf, sizes=ALLEGRO, structure=STRUCTURE, outputs="named", name="ev", out_dir=out)
        acc = codegen.load(out)(p).accuracy
        runs = loops(out, "ev", p, repeat)
        times = {label: [] for label in runs}
        for _ in range(rounds):  # alternating: a drift of the machine's speed hits both alike
            for label, run in runs.items():
                times[label] += run()
    med = {label: statistics.median(t) for label, t in times.items()}
    ratio = med["with the estimate"] / med["without"]
    print(f"\nAllegro size, diagonal stiffness, {'with' if preload else 'without'} preload "
          f"({', '.join(f'{f}: kappa {k:.1e}' for f, k in acc.conditions.items())}; estimate {acc.error_estimate:.1e})")
    for label, m in med.items():
        print(f"  C loop {label:18s} {1e6 * m:8.2f} us  (median of {len(times[label])})")
    print(f"  ratio {ratio:.3f} (goal <= {GOAL}: {'met' if ratio <= GOAL else 'NOT met'})")
    return ratio


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print(f"CPU vector flags: {vector_flags()}; compiler {compiler()} {' '.join(cflags('sx'))}")
    for preload in (False, True):
        bench(preload, args.rounds, args.repeat)


if __name__ == "__main__":
    main()
