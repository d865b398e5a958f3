"""Posture to contact forces for TALOS (feet and hands: 30 force components, 32 joints), side by
side in one run on the same postures (medians per posture; this machine is noisy):

1. the generated step (``codegen.generate(..., forces="min_norm", cone="pyramid")``) in a C loop
   over the postures (a driver this benchmark writes: ``NAME_step``, and in the same rounds
   ``NAME_eval`` alone, the force stage ``NAME_forces`` alone from the blocks, and the vendored
   DAQP alone on the quadratic program CVXPYgen is given; the force stage and DAQP also compiled
   at -O3, the Makefile's -O1 being the flattened core's);
2. ``make bench`` (the test program's single instance, its loops one after the other);
3. the generated step from Python (the prepared call);
4. today's Python path: the generated blocks, then ``forces.ForceTracker`` (DAQP from Python;
   and with exact cones, Clarabel);
5. with ``--cvxpygen``: CVXPYgen's generated C for the same parametrized problem
   (``benchmarks/cvxpygen_forces.py``): the pyramid QP (A = -G E, b = G a + h / s, q = E^T a)
   and the exact cones (one second-order cone per contact), per solver: ``cpg_solve`` in a C
   loop with every parameter updated at every posture (the parameters from each posture's
   blocks, read from a file: no Python in the loop), and CVXPYgen's Python wrapper; every solver
   at its defaults (quiet), OSQP also at eps_abs = eps_rel = 1e-7.

The forces of every row are compared with the tracker's (the worst relative difference over the
postures; the exact cones' with the exact-cone tracker). Each C loop times, after a round untimed,
rounds over all postures with both the wall clock and the thread's CPU time (the machine is
shared: waiting for the CPU shows in the wall clock only); the C drivers and the Python rows run
``--runs`` times in turn and the median of their medians is printed. The ratio is the CPU time over the generated
step's.

    python benchmarks/embedded.py [--postures 40] [--repeat 11] [--rounds 21] [--runs 3]
                                  [--cvxpygen [SOLVERS]] [--variants pyramid,exact] [--work DIR]

Generating and compiling take two to three minutes (the flattened TALOS core is 190,000 lines).
``--cvxpygen`` (off by default) needs ``pip install cvxpygen==1.0.2`` (not a dependency of the
toolkit: without it the table says so and the rest runs); alone it runs every solver CVXPYgen
generates C for (QOCOGEN, QOCO, OSQP, SCS, ECOS, CLARABEL; OSQP has no cones), or the listed
ones (``--cvxpygen QOCOGEN,OSQP``). Generating and compiling them takes ten minutes or more the
first time (each Python wrapper is compiled; Clarabel's Rust library is built with cargo, from
its cache only: nothing is downloaded, and Clarabel needs Eigen3, cargo, cbindgen 0.24.5 and its
crates fetched beforehand, else its rows say why not). ``--work DIR`` keeps everything in DIR
and reuses CVXPYgen's folders of the same problem sizes on the next run.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import codegen
import fundamental as F
from codegen.emit import pack
from fundamental import forces
from fundamental.robots.humanoid import Humanoid

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cvxpygen_forces as cvx  # noqa: E402
from posture import talos_trajectory  # noqa: E402

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}
MODES = ("step", "eval", "forces", "daqp")

# The generated step's loop over the postures: each round runs every mode over all postures, in an
# order that turns from one round to the next (the modes see the same drifts of this machine).
STEP_DRIVER = r"""/* %(name)s over the benchmark's postures: inputs.bin (int64 postures, int64 values per
   posture, then the packed inputs in the order of %(name)s_eval), qp.bin (int64 postures, int64
   values, then per posture A (rows x n_z, column-major), b, q: the quadratic program of the force
   stage, min 1/2 |z|^2 + q . z s.t. A z <= b). Modes: step (posture to forces), eval (the blocks),
   forces (the force stage from the blocks), daqp (DAQP alone on the program, warm-started). After a
   round untimed, per round and mode the time per posture (wall, thread CPU); medians printed; the
   last round's forces of the step written to f.bin, and DAQP's z to z.bin. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "%(name)s.h"
#include "%(name)s_forces.h"
#include "daqp_api.h"
#include "daqp_utils.h"

#define N_F %(NAME)s_FORCES_N_F
#define ROWS %(NAME)s_FORCES_ROWS
#define NZ %(n_z)d
#define MODES 4

static double clock_of(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int ascending(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double *read_file(const char *path, long long *n, long long m) {
  long long k;
  double *p;
  FILE *in = fopen(path, "rb");
  if (!in || fread(n, sizeof *n, 1, in) != 1 || fread(&k, sizeof k, 1, in) != 1 || k != m) return NULL;
  p = malloc(sizeof(double) * *n * m);
  if (!p || fread(p, sizeof(double), *n * m, in) != (size_t)(*n * m)) return NULL;
  fclose(in);
  return p;
}

static double R_f[%(NAME)s_R_F_SIZE], G_b[%(NAME)s_BLOCK_G_B_SIZE], work[%(NAME)s_WORK_SIZE];
static double H[NZ * NZ], qf[NZ], qA[ROWS * NZ], up[ROWS], lo[ROWS], x[NZ], lam[ROWS];
static int sense[ROWS];

int main(int argc, char **argv) {
  const long long m_in = %(m_in)d, m_qp = ROWS * NZ + ROWS + NZ;
  long long n, n_qp;
  long k, r, i, j, mode, rounds = argc > 5 ? atol(argv[5]) : 21, bad = 0;
  double *in = argc > 5 ? read_file(argv[1], &n, m_in) : NULL, *qp = in ? read_file(argv[2], &n_qp, m_qp) : NULL;
  double *blocks, *fs, *zs, *times[2 * MODES], f[N_F], z[N_F], margin;
  %(name)s_forces_state *s_step = malloc(sizeof *s_step), *s_forces = malloc(sizeof *s_forces);
  DAQPProblem prob;
  DAQPWorkspace dw;
  DAQPResult res;
  FILE *out;
  if (!in || !qp || n_qp != n || !s_step || !s_forces || %(name)s_forces_init(s_step) || %(name)s_forces_init(s_forces))
    return 2;
  blocks = malloc(sizeof(double) * n * (%(NAME)s_R_F_SIZE + %(NAME)s_BLOCK_G_B_SIZE));
  fs = malloc(sizeof(double) * n * N_F);
  zs = malloc(sizeof(double) * n * NZ);
  for (i = 0; i < 2 * MODES; ++i) times[i] = malloc(sizeof(double) * rounds);
  for (k = 0; k < n; ++k) { /* each posture's blocks, for the force stage alone */
    const double *p = in + k * m_in;
    bad |= %(name)s_eval(%(eval_args)s, R_f, G_b, work);
    memcpy(blocks + k * (%(NAME)s_R_F_SIZE + %(NAME)s_BLOCK_G_B_SIZE), R_f, sizeof R_f);
    memcpy(blocks + k * (%(NAME)s_R_F_SIZE + %(NAME)s_BLOCK_G_B_SIZE) + %(NAME)s_R_F_SIZE, G_b, sizeof G_b);
  }
  /* DAQP alone, as the force stage sets it up (H = I, the tolerances of forces.ForceTracker) */
  for (i = 0; i < NZ; ++i) H[i * NZ + i] = 1.0;
  for (i = 0; i < ROWS; ++i) {
    up[i] = 1.0;
    lo[i] = -DAQP_INF;
  }
  prob.n = NZ;
  prob.m = ROWS;
  prob.ms = 0;
  prob.H = H;
  prob.f = qf;
  prob.A = qA;
  prob.bupper = up;
  prob.blower = lo;
  prob.sense = sense;
  if (setup_daqp(&prob, &dw, 0) < 0) return 2;
  dw.settings->primal_tol = 1e-10;
  dw.settings->dual_tol = 1e-10;
  prob.sense = dw.sense; /* warm start: the last solve's working set */
  res.x = x;
  res.lam = lam;
  for (r = -1; r < rounds; ++r) {
    for (j = 0; j < MODES; ++j) {
      double w0, c0;
      mode = (j + (r < 0 ? 0 : r)) %% MODES;
      w0 = clock_of(CLOCK_MONOTONIC);
      c0 = clock_of(CLOCK_THREAD_CPUTIME_ID);
      for (k = 0; k < n; ++k) {
        const double *p = in + k * m_in, *b = blocks + k * (%(NAME)s_R_F_SIZE + %(NAME)s_BLOCK_G_B_SIZE);
        if (mode == 0) {
          int rc = %(name)s_step(%(eval_args)s, R_f, G_b, work, f, z, &margin, s_step);
          bad |= rc != %(NAME)s_FORCES_OPTIMAL && rc != %(NAME)s_FORCES_RANK_CHANGED;
          if (r == rounds - 1) memcpy(fs + k * N_F, f, sizeof f);
        } else if (mode == 1) {
          bad |= %(name)s_eval(%(eval_args)s, R_f, G_b, work) != %(NAME)s_OK;
        } else if (mode == 2) {
          int rc = %(name)s_forces(p + %(f_0)d, b, b + %(NAME)s_R_F_SIZE, f, z, &margin, s_forces);
          bad |= rc != %(NAME)s_FORCES_OPTIMAL && rc != %(NAME)s_FORCES_RANK_CHANGED;
        } else {
          const double *d = qp + k * m_qp;
          int c;
          for (i = 0; i < ROWS; ++i)
            for (c = 0; c < NZ; ++c) qA[i * NZ + c] = d[c * ROWS + i]; /* DAQP reads A by rows */
          memcpy(up, d + ROWS * NZ, sizeof up);
          memcpy(qf, d + ROWS * NZ + ROWS, sizeof qf);
          if (daqp_update_ldp(DAQP_UPDATE_M | DAQP_UPDATE_v | DAQP_UPDATE_d | DAQP_UPDATE_sense, &dw, &prob) < 0) bad = 1;
          daqp_solve(&res, &dw);
          bad |= res.exitflag != DAQP_EXIT_OPTIMAL;
          if (r == rounds - 1) memcpy(zs + k * NZ, x, sizeof x);
        }
      }
      if (r >= 0) {
        times[2 * mode][r] = (clock_of(CLOCK_MONOTONIC) - w0) / n;
        times[2 * mode + 1][r] = (clock_of(CLOCK_THREAD_CPUTIME_ID) - c0) / n;
      }
    }
  }
  for (i = 0; i < 2 * MODES; ++i) qsort(times[i], rounds, sizeof(double), ascending);
  for (mode = 0; mode < MODES; ++mode)
    printf("%%s wall %%.9g cpu %%.9g\n", (const char *[]){"step", "eval", "forces", "daqp"}[mode],
           times[2 * mode][rounds / 2], times[2 * mode + 1][rounds / 2]);
  printf("bad %%ld\n", bad);
  out = fopen(argv[3], "wb");
  if (!out || fwrite(fs, sizeof(double), n * N_F, out) != (size_t)(n * N_F)) return 3;
  fclose(out);
  out = fopen(argv[4], "wb");
  if (!out || fwrite(zs, sizeof(double), n * NZ, out) != (size_t)(n * NZ)) return 3;
  fclose(out);
  %(name)s_forces_free(s_step);
  %(name)s_forces_free(s_forces);
  free_daqp_workspace(&dw);
  return 0;
}
"""


def cpu_flags() -> str:
    """The flags ``grep -o 'avx[^ ]*' /proc/cpuinfo``, fma and sse4_2 would find, sorted, on one line."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return "unknown"
    return " ".join(sorted(set(re.findall(r"avx[^ \n]*|fma|sse4_2", text)))) or "none"


def timed(f, repeat: int) -> tuple:
    """Medians over ``repeat`` calls of f: (wall, this thread's CPU) in s."""
    wall, cpu = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.thread_time()
        f()
        wall.append(time.perf_counter() - w)
        cpu.append(time.thread_time() - c)
    return statistics.median(wall), statistics.median(cpu)


def make_bench(out: Path) -> dict:
    """``make bench``'s medians (s): {'eval': ..., 'step': ...} (wall clock)."""
    done = subprocess.run(["make", "-C", str(out), "bench"], capture_output=True, text=True, check=True).stdout
    found = dict(re.findall(r"_(eval|step)\b.*?: ([0-9.]+) us per call", done))
    return {k: 1e-6 * float(v) for k, v in found.items()}


def step_drivers(out: Path, ev, sizes: list, where: Path, n_z: int) -> dict:
    """The step's driver linked to the Makefile's objects (make bench built them), and a second
    one with the force stage and DAQP compiled at -O3: {'as built': exe, '-O3': exe}. ``sizes``:
    the packed values of each input."""
    name = ev.meta["name"]
    starts = np.cumsum([0] + list(sizes))
    args = ", ".join(f"p + {s}" for s in starts[:-1])
    f_0 = int(starts[[i.name for i in ev.inputs].index("f_0")])
    src = where / "step_driver.c"
    src.write_text(STEP_DRIVER % {"name": name, "NAME": name.upper(), "n_z": n_z, "m_in": int(starts[-1]),
                                  "eval_args": args, "f_0": f_0})
    sources = ev.meta["forces"]["sources"]
    objects = [str(out / f"{name}.o"), str(out / f"{name}_forces.o")] + [str(out / s.replace(".c", ".o")) for s in sources]
    exes = {"as built": where / "step_driver", "-O3": where / "step_driver_O3"}
    base = ["cc", "-std=c99", "-O2", "-I", str(out), "-o"]
    subprocess.run(base + [str(exes["as built"]), str(src)] + objects + ["-lm"], check=True, capture_output=True,
                   text=True)
    subprocess.run(base[:-1] + ["-O3", "-o", str(exes["-O3"]), str(src), objects[0], str(out / f"{name}_forces.c")]
                   + [str(out / s) for s in sources] + ["-lm"], check=True, capture_output=True, text=True)
    return exes


def write_rows(path: Path, rows: list) -> None:
    with open(path, "wb") as f:
        np.array([len(rows), rows[0].size], dtype=np.int64).tofile(f)
        np.array(rows, dtype=float).tofile(f)


def run_step(exe: Path, where: Path, rounds: int) -> dict:
    done = subprocess.run([str(exe), str(where / "inputs.bin"), str(where / "qp.bin"), str(where / "f.bin"),
                           str(where / "z.bin"), str(rounds)], capture_output=True, text=True, check=True).stdout
    got = {m: (float(w), float(c)) for m, w, c in re.findall(r"(\w+) wall (\S+) cpu (\S+)", done)}
    got["bad"] = int(re.search(r"bad (\d+)", done).group(1))
    return got


def worst(fs, refs) -> float:
    """The worst relative difference of forces against the tracker's, over the postures."""
    return max(float(np.abs(np.asarray(f) - r.f).max() / np.abs(r.f).max()) for f, r in zip(fs, refs, strict=True))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--postures", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=11, help="rounds of each Python row per run")
    ap.add_argument("--rounds", type=int, default=21, help="rounds of each C loop")
    ap.add_argument("--runs", type=int, default=3, help="runs of each C driver and Python row, in turn")
    ap.add_argument("--cvxpygen", nargs="?", const="all", default=None,
                    help="CVXPYgen's solvers to time: all, or a list (QOCOGEN,OSQP)")
    ap.add_argument("--variants", default="pyramid,exact", help="CVXPYgen's problems: pyramid, exact")
    ap.add_argument("--work", type=Path, default=None, help="keep the generated folders here (and reuse CVXPYgen's)")
    args = ap.parse_args()
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    pb = F.posture_blocks(stance)
    cf = F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False))
    print(f"CPU vector flags (grep -o 'avx[^ ]*\\|fma\\|sse4_2' /proc/cpuinfo | sort -u): {cpu_flags()}")
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        work = args.work.resolve() if args.work else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        again = {"force": True} if args.work else {}
        out = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, shape="sx",
                               out_dir=work / "talos", forces="min_norm", cone="pyramid", **again)
        blocks_dir = codegen.generate(cf, kinematics=pb, outputs="f:q_r", blocks=("G_b",), structure=DIAGONAL,
                                      shape="sx", out_dir=work / "blocks", **again)  # today's: the blocks alone
        ev = codegen.load(out)
        names = [i.name for i in ev.inputs]
        call = ev.prepare(pb.evaluator_params(names))
        plain = codegen.load(blocks_dir).prepare(pb.evaluator_params(names))
        postures = talos_trajectory(robot, stance, args.postures)
        n = len(postures)
        tracker = forces.ForceTracker(contacts, "min_norm", "inner")
        exact = forces.ForceTracker(contacts, "min_norm", "exact")

        def generated():
            got = []
            for q in postures:
                call.inputs["q"][:, 0] = q
                got.append(call().forces)
            return got

        def blocks_of():
            got = []
            for q in postures:
                plain.inputs["q"][:, 0] = q
                o = plain()
                got.append((o.map("f", "q_r").copy(), o.block("G_b").copy()))
            return got

        def today(trk):
            def run():
                got = []
                for q in postures:
                    plain.inputs["q"][:, 0] = q
                    o = plain()
                    got.append(trk.solve(stance.f0, o.map("f", "q_r"), o.block("G_b")))
                return got
            return run

        a, ref, ref_exact = generated(), today(tracker)(), today(exact)()
        blocks = blocks_of()
        same = sum((x.status if x.code != 6 else "optimal") == y.status for x, y in zip(a, ref, strict=True))
        ranks = sorted({tracker._basis(R_f, G_b)[0].shape[1] for R_f, G_b in blocks})
        n_z = ranks[0]
        jobs = [("python", "generated step from Python (prepared call)", generated, n, worst([x.f for x in a], ref)),
                ("python", "today: generated blocks + forces.ForceTracker (Python, DAQP)", today(tracker), n, "ref"),
                ("python", "today, exact cones: generated blocks + ForceTracker (Clarabel)", today(exact), n, "ref")]

        # the C loops: the step's drivers, then CVXPYgen's, run in turn
        drivers = work / "drivers"
        drivers.mkdir(exist_ok=True)
        bench = make_bench(out)  # builds the objects the step's driver links to
        packed = [[pack(i, pb.evaluator_params(names, q=q)[i.name]) for i in ev.inputs] for q in postures]
        write_rows(drivers / "inputs.bin", [np.concatenate(p) for p in packed])
        exes = step_drivers(out, ev, [v.size for v in packed[0]], drivers, n_z)
        qp = cvx.parameters("pyramid", tracker, stance.f0, blocks) if len(ranks) == 1 else None
        if qp is None:
            print(f"the rank of E changes along the postures ({ranks}): no fixed-size program, no DAQP or CVXPYgen rows")
        m_qp = tracker.cons.G.shape[0] * (n_z + 1) + n_z
        write_rows(drivers / "qp.bin", [np.zeros(m_qp)] * n if qp is None else  # the driver reads zeros: z = 0
                   [np.concatenate([p["A"].ravel(order="F"), p["b"], p["q"]]) for p in qp])
        codes, notes, wrapper_jobs = cvxpygen_codes(args, work, tracker, exact, n_z, ranks, stance.f0, blocks, ref,
                                                    ref_exact)
        jobs += wrapper_jobs  # (section, label, function, postures, error)
        py_times = [[] for _ in jobs]
        c_runs = {"as built": [], "-O3": []}
        cpg_runs = {(code.variant, label): [] for label, code, _, _ in codes}
        for _ in range(args.runs):
            for k, exe in exes.items():
                c_runs[k].append(run_step(exe, drivers, args.rounds))
            for label, code, exe, values in codes:
                cpg_runs[code.variant, label].append(cvx.c_loop(exe, code, values, args.rounds))
            for times, job in zip(py_times, jobs, strict=True):  # in the same runs: the same drifts
                times.append(timed(job[2], args.repeat))
        py_rows = [(sec, label, statistics.median(t[0] for t in times) / count,
                    statistics.median(t[1] for t in times) / count, err)
                   for (sec, label, _, count, err), times in zip(jobs, py_times, strict=True)]
        f_c = np.fromfile(drivers / "f.bin").reshape(n, -1)
        z_daqp = np.fromfile(drivers / "z.bin").reshape(n, -1)
        tight = tight_error(exact, stance.f0, blocks, ref_exact, n_z)

    def med(runs, mode):
        return tuple(statistics.median(r[mode][i] for r in runs) for i in (0, 1))

    built, o3 = c_runs["as built"], c_runs["-O3"]
    step = med(built, "step")
    table = [("generated", "generated step, C loop over the postures (NAME_step)", *step, worst(f_c, ref)),
             ("generated", "  its blocks alone (NAME_eval)", *med(built, "eval"), None),
             ("generated", "  its force stage alone (NAME_forces: basis + DAQP; the Makefile's -O1)",
              *med(built, "forces"), None),
             ("generated", "  the same at -O3", *med(o3, "forces"), None)]
    if qp is not None:
        table += [("generated", "  DAQP alone on CVXPYgen's A, b, q (-O1)", *med(built, "daqp"),
                   worst(cvx.forces_of(tracker, stance.f0, blocks, z_daqp), ref)),
                  ("generated", "  the same at -O3", *med(o3, "daqp"), None)]
    table += [("generated", "make bench NAME_step (its test instance; loops one after the other)", bench["step"],
               None, None),
              ("generated", "make bench NAME_eval", bench["eval"], None, None)]
    table += [row for row in py_rows if row[0] == "python"]
    for variant in ("pyramid", "exact"):
        trk, refs = (tracker, ref) if variant == "pyramid" else (exact, ref_exact)
        for label, code, _, _ in codes:
            if code.variant != variant:
                continue
            r = cpg_runs[variant, label]
            err = worst(cvx.forces_of(trk, stance.f0, blocks, r[-1]["z"]), refs)
            table.append((variant, f"  {label:9s} cpg_solve, C loop ({r[-1]['iterations']:.1f} iterations)",
                          statistics.median(x["wall"] for x in r), statistics.median(x["cpu"] for x in r), err))
        table += [row for row in py_rows if row[0] == variant]
    heads = {"python": "from Python",
             "pyramid": "CVXPYgen 1.0.2, pyramid QP (50 rows, -O3), every parameter updated per posture; err vs the "
                        "tracker",
             "exact": "CVXPYgen 1.0.2, exact cones (10 SOC, -O3), every parameter updated per posture; err vs the "
                      "exact-cone tracker (Clarabel)"}
    print(f"TALOS feet and hands, min_norm, {n} postures (E of {', '.join(map(str, ranks))} columns on every "
          f"posture); medians per posture; x step: CPU time over the generated step's")
    print(f"  {'':78s} {'wall us':>8s} {'CPU us':>8s} {'x step':>7s}  {'rel. err':>8s}")
    section = "generated"
    for group, label, wall, cpu, err in table:
        if group != section:
            print(f"  {heads[group]}")
            section = group
        ratio = f"{cpu / step[1]:7.2f}" if cpu is not None else " " * 7
        cpu_text = f"{1e6 * cpu:8.1f}" if cpu is not None else " " * 8
        err_text = err if isinstance(err, str) else f"{err:8.1e}" if err is not None else ""
        print(f"  {label:78s} {1e6 * wall:8.1f} {cpu_text} {ratio}  {err_text}")
    for line in notes:
        print(f"  {line}")
    print(f"  forces: generated (Python) against the tracker, statuses equal on {same}/{n}; the C loops' codes "
          f"{'all optimal' if not any(r['bad'] for r in built + o3) else 'NOT all optimal'}; the exact-cone tracker "
          f"against a tight Clarabel solve: {tight}")


def tight_error(exact, f_0, blocks, refs, n_z) -> str:
    """How far the exact-cone tracker's own forces are from a tight Clarabel solve (CVXPY)."""
    if cvx.available():
        return "not checked (no cvxpy and cvxpygen)"
    import warnings

    prob, z, par = cvx.problem("exact", n_z, exact)
    got = []
    for v in cvx.parameters("exact", exact, f_0, blocks):
        for k, p in par.items():
            p.value = v[k]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # 'inaccurate' at these tolerances is still far inside 1e-8
            prob.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=400)
        got.append(z.value)
    return f"{worst(cvx.forces_of(exact, f_0, blocks, got), refs):.1e} (its default tolerances)"


def cvxpygen_codes(args, work, tracker, exact, n_z, ranks, f_0, blocks, ref, ref_exact):
    """CVXPYgen's generated codes and drivers [(label, code, exe, parameter values)], the notes for
    the table and the Python wrapper's jobs [(section, label, function, postures, error)]. Every solver at its defaults (quiet), as CVXPYgen's
    wrapper sets them; OSQP also at eps_abs = eps_rel = 1e-7 (its default 1e-3 stops ~1e-3 off)."""
    if cvx.available():
        return [], [f"CVXPYgen: not installed ({cvx.INSTALL})"], []
    if args.cvxpygen is None:
        return [], ["CVXPYgen: not run (--cvxpygen runs it)"], []
    if len(ranks) != 1:
        return [], [f"CVXPYgen: not run: the rank of E changes along the postures ({ranks})"], []
    wanted = None if args.cvxpygen == "all" else {s.strip().upper() for s in args.cvxpygen.split(",")}
    codes, notes, rows, made = [], [], [], []
    for variant in [v.strip() for v in args.variants.split(",")]:
        trk, refs = (tracker, ref) if variant == "pyramid" else (exact, ref_exact)
        values = cvx.parameters(variant, trk, f_0, blocks)
        for solver in cvx.SOLVERS[variant]:
            if wanted is not None and solver not in wanted:
                continue
            missing = cvx.missing(solver)
            if missing:
                notes.append(f"CVXPYgen {variant} {solver}: not run: {missing}")
                continue
            try:
                code = cvx.generate(variant, solver, n_z, trk, work / "cvxpygen")
                exe = cvx.build_driver(code)
                solve = cvx.python_wrapper(code, trk)
            except Exception as e:  # a solver's build that fails is a row, not the end of the run
                notes.append(f"CVXPYgen {variant} {solver}: failed ({type(e).__name__}: {str(e)[:120]}; the log in "
                             f"{work / 'cvxpygen'})")
                continue
            zs = [solve(v) for v in values]
            rows.append((variant, f"  {solver:9s} Python wrapper (parameters set, problem.solve(method=...))",
                         lambda solve=solve, values=values: [solve(v) for v in values], len(values),
                         worst(cvx.forces_of(trk, f_0, blocks, zs), refs)))
            codes.append((solver, code, exe, values))
            if solver == "OSQP":
                codes.append(("OSQP 1e-7", code, cvx.build_driver(code, {"eps_abs": 1e-7, "eps_rel": 1e-7}, "_tight"),
                              values))
            if code.seconds > 1:
                made.append(f"{variant} {solver} {code.seconds:.0f} s")
    if made:
        notes.append(f"CVXPYgen generated and compiled (its Python wrapper too) in this run: {', '.join(made)}")
    notes.append("CVXPYgen cannot express: OSQP with the exact cones (a QP solver: 'cannot solve this problem'); "
                 "the explicit solver (PDAQP) at all ('Matrices must be constant': A = -G E changes per posture); "
                 "a rank change of E (its sizes are fixed: pad E to n_f columns to allow one)")
    return codes, notes, rows


if __name__ == "__main__":
    main()
