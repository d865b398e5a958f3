"""Posture to contact forces, side by side in one run on the same postures (medians per posture;
this machine is noisy): TALOS with feet and hands (30 force components, 32 joints; the default),
or the Allegro hand holding a sphere (``--robot allegro``, ``--tips 3`` or ``4``: the thumb and the
first two or three fingers, 9 or 12 force components, 16 joints; the grasp's equilibrium block is
its G, in the place of a stance's G_b, its contacts ``embedded.grasp_force_contacts``). Rows:

1. the generated step over pyramids (``codegen.generate(..., forces="min_norm", cone="pyramid")``:
   posture -> blocks -> basis -> DAQP over the inner 4-facet pyramids) in a C loop over the
   postures (a driver this benchmark writes: ``NAME_step``, and in the same rounds ``NAME_eval``
   alone, the force stage ``NAME_forces`` alone from the blocks, and the vendored DAQP alone on the
   quadratic program CVXPYgen is given), linked to the objects the folder's Makefile builds; where
   the Makefile compiles below -O3 (shape sx: -O1) the force stage and DAQP are compiled again at
   -O3 in a second driver;
2. ``make bench`` (the test program's single instance, its loops one after the other);
3. the generated step over the exact cones (``cone="exact"``: one second-order cone per contact,
   solved by the folder's own dense interior point, no DAQP in that folder) in its C loop:
   ``NAME_step``, ``NAME_eval``, ``NAME_forces`` alone (no DAQP-alone mode);
4. from Python: both generated steps (the prepared call), and today's path: the generated
   blocks (a folder of the blocks alone), then ``forces.ForceTracker`` (DAQP from Python; with the
   exact cones, Clarabel);
5. with ``--cvxpygen``: CVXPYgen's generated C for the same parametrized problem
   (``benchmarks/cvxpygen_forces.py``): the pyramid QP (A = -G E, b = G a + h / s, q = E^T a)
   and the exact cones (one second-order cone per contact), per solver: ``cpg_solve`` in a C
   loop with every parameter updated at every posture (the parameters from each posture's
   blocks, read from a file: no Python in the loop), and CVXPYgen's Python wrapper; every solver
   at its defaults (quiet), OSQP also at eps_abs = eps_rel = 1e-7.

The forces of every row are compared with the tracker's over the same cones (the worst relative
difference over the postures: the pyramids' with ``ForceTracker(contacts, "min_norm", "inner")``,
the exact cones' with ``ForceTracker(contacts, "min_norm", "exact")``), and the statuses of the
generated steps from Python with the tracker's. Each C loop times, after a round untimed, rounds
over all postures with both the wall clock and the thread's CPU time (the machine is shared:
waiting for the CPU shows in the wall clock only); the C drivers and the Python rows run
``--runs`` times in turn and the median of their medians is printed. ``x step`` is the CPU time
over the generated pyramid step's. The goal column holds issue 23's goals, judged on the CPU
time: TALOS posture to forces in a C loop <= 150 us over pyramids and <= 300 us over exact cones,
its force stage alone <= 47 us over pyramids and <= 71 us over exact cones; the Allegro hand with
3 or 4 fingertips, posture to forces (pyramids) in a C loop <= 25 us. The force stage's goals are
the peers' times (OSQP's, QOCOGEN's) on the day the issue was filed; with ``--cvxpygen`` the goal
column also gives the ratio to that peer's ``cpg_solve`` in the same run.

    python benchmarks/embedded.py [--robot talos|allegro] [--tips 3|4] [--postures 40]
                                  [--repeat 11] [--rounds 21] [--runs 3] [--shape kernel|sx|mx]
                                  [--cvxpygen [SOLVERS]] [--variants pyramid,exact] [--work DIR]

The evaluators' shape (``--shape``) is by default ``kernel`` for TALOS (loop kernels of fixed
sizes, the Makefile at -O3: its blocks took 48 us of CPU time per posture against 76 for the
flattened sx at -O1, the two drivers run in turn four times; generated in 2 s instead of 10) and
``sx`` for the Allegro hand (flattened: 9.2 us against 13.6 for kernel, three fingertips).
Generating and compiling the three folders (pyramids, exact cones, the blocks alone) compiles the
TALOS core four times (the two steps' and the blocks' Python libraries, the Makefile's objects
for the drivers and ``make bench``; the exact cones' driver links the pyramids' NAME.o when the
two NAME.c are the same, as they are), 40 to 75 s of CPU time each, two at a time: three to five
minutes on this shared machine, under a minute for the Allegro hand. ``--work DIR`` keeps the
folders in DIR/<robot>/<shape> (CVXPYgen's in DIR/<robot>/cvxpygen) and regenerates them at
every run, the files whose bytes did not change keeping their times, so that make and the Python
libraries (built once per digest of their sources) recompile only what changed: after a change
of the force stage's templates a rerun with the same DIR recompiles the force stages that changed
(and their folders' Python libraries, core included), seconds when nothing changed. Both exact-cone forces
are also compared with a tight Clarabel solve (CVXPY, tolerances 1e-11) of the same problem.
``--cvxpygen`` (off by default) needs ``pip install cvxpygen==1.0.2`` (not a dependency of the
toolkit: without it the table says so and the rest runs); alone it runs every solver CVXPYgen
generates C for (QOCOGEN, QOCO, OSQP, SCS, ECOS, CLARABEL; OSQP has no cones), or the listed
ones (``--cvxpygen QOCOGEN,OSQP``). Generating and compiling them takes ten minutes or more the
first time (each Python wrapper is compiled; Clarabel's Rust library is built with cargo, from
its cache only: nothing is downloaded, and Clarabel needs Eigen3, cargo, cbindgen 0.24.5 and its
crates fetched beforehand, else its rows say why not); ``--work DIR`` reuses CVXPYgen's folders of
the same problem sizes on the next run.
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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import codegen
import fundamental as F
from codegen.build import compile_library
from codegen.emit import pack
from fundamental import forces
from fundamental.robots.embedded import grasp_force_contacts
from fundamental.robots.humanoid import Humanoid
from fundamental.studies.examples import ALLEGRO_TIPS

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cvxpygen_forces as cvx  # noqa: E402
from cvxpygen_forces import C_CLOCKS  # noqa: E402
from posture import talos_trajectory  # noqa: E402

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}
SHAPE = {"talos": "kernel", "allegro": "sx"}  # measured: see the docstring
MODES = ("step", "eval", "forces", "daqp")
# issue 23's goals (us of CPU time per posture): (robot, cones, mode) -> goal
GOALS = {("talos", "pyramid", "step"): 150, ("talos", "exact", "step"): 300, ("talos", "pyramid", "forces"): 47,
         ("talos", "exact", "forces"): 71, ("allegro", "pyramid", "step"): 25}

# A generated step's loop over the postures: each round runs every mode over all postures, in an
# order that turns from one round to the next (the modes see the same drifts of this machine).
STEP_DRIVER = r"""/* %(name)s (%(cones)s) over the benchmark's postures: inputs.bin (int64 postures, int64
   values per posture, then the packed inputs in the order of %(name)s_eval); with DAQP, qp.bin
   (int64 postures, int64 values, then per posture A (rows x n_z, column-major), b, q: the
   quadratic program of the force stage, min 1/2 |z|^2 + q . z s.t. A z <= b). Modes: step
   (posture to forces), eval (the blocks), forces (the force stage from the blocks), and with DAQP
   daqp (DAQP alone on the program, warm-started). After a round untimed, per round and mode the
   time per posture (wall, thread CPU); medians printed; the last round's forces of the step
   written to the third file, and DAQP's z to the fourth. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "%(name)s.h"
#include "%(name)s_forces.h"

#define WITH_DAQP %(daqp)d
#if WITH_DAQP
#include "daqp_api.h"
#include "daqp_utils.h"
#endif

#define N_F %(NAME)s_FORCES_N_F
#define ROWS %(NAME)s_FORCES_ROWS
#define R_SIZE %(NAME)s_%(R_F)s_SIZE /* the map the stage reads */
#define B_SIZE %(NAME)s_%(G_B)s_SIZE /* the equilibrium block */
#define NZ %(n_z)d
#define MODES (3 + WITH_DAQP)

%(clocks)s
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

static double R_f[R_SIZE], G_b[B_SIZE], work[%(NAME)s_WORK_SIZE];
#if WITH_DAQP
static double H[NZ * NZ], qf[NZ], qA[ROWS * NZ], up[ROWS], lo[ROWS], x[NZ], lam[ROWS];
static int sense[ROWS];
#endif

int main(int argc, char **argv) {
  const long long m_in = %(m_in)d;
  long long n = 0;
  long k, r, i, j, mode, rounds = argc > 5 ? atol(argv[5]) : 21, bad = 0;
  double *in = argc > 5 ? read_file(argv[1], &n, m_in) : NULL;
  double *blocks, *fs, *times[2 * MODES], f[N_F], z[N_F], margin;
  %(name)s_forces_state *s_step = malloc(sizeof *s_step), *s_forces = malloc(sizeof *s_forces);
  FILE *out;
#if WITH_DAQP
  const long long m_qp = ROWS * NZ + ROWS + NZ;
  long long n_qp = 0;
  double *qp = in ? read_file(argv[2], &n_qp, m_qp) : NULL, *zs;
  DAQPProblem prob;
  DAQPWorkspace dw;
  DAQPResult res;
  if (!qp || n_qp != n) return 2;
  zs = malloc(sizeof(double) * n * NZ);
  memset(&prob, 0, sizeof prob); /* setup_daqp reads every field (hierarchy, problem type): none left unset */
  memset(&dw, 0, sizeof dw);
#endif
  if (!in || !s_step || !s_forces || %(name)s_forces_init(s_step) || %(name)s_forces_init(s_forces)) return 2;
  blocks = malloc(sizeof(double) * n * (R_SIZE + B_SIZE));
  fs = malloc(sizeof(double) * n * N_F);
  for (i = 0; i < 2 * MODES; ++i) times[i] = malloc(sizeof(double) * rounds);
  for (k = 0; k < n; ++k) { /* each posture's blocks, for the force stage alone */
    const double *p = in + k * m_in;
    bad |= %(name)s_eval(%(eval_args)s, work);
    memcpy(blocks + k * (R_SIZE + B_SIZE), R_f, sizeof R_f);
    memcpy(blocks + k * (R_SIZE + B_SIZE) + R_SIZE, G_b, sizeof G_b);
  }
#if WITH_DAQP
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
#endif
  for (r = -1; r < rounds; ++r) {
    for (j = 0; j < MODES; ++j) {
      double w0, c0;
      mode = (j + (r < 0 ? 0 : r)) %% MODES;
      w0 = clock_of(CLOCK_MONOTONIC);
      c0 = clock_of(CLOCK_THREAD_CPUTIME_ID);
      for (k = 0; k < n; ++k) {
        const double *p = in + k * m_in, *b = blocks + k * (R_SIZE + B_SIZE);
        if (mode == 0) {
          int rc = %(name)s_step(%(eval_args)s, work, f, z, &margin, s_step);
          bad |= rc != %(NAME)s_FORCES_OPTIMAL && rc != %(NAME)s_FORCES_RANK_CHANGED;
          if (r == rounds - 1) memcpy(fs + k * N_F, f, sizeof f);
        } else if (mode == 1) {
          bad |= %(name)s_eval(%(eval_args)s, work) != %(NAME)s_OK;
        } else if (mode == 2) {
          int rc = %(name)s_forces(p + %(f_0)d, b, b + R_SIZE, f, z, &margin, s_forces);
          bad |= rc != %(NAME)s_FORCES_OPTIMAL && rc != %(NAME)s_FORCES_RANK_CHANGED;
        }
#if WITH_DAQP
        else {
          const double *d = qp + k * m_qp;
          int c;
          for (i = 0; i < ROWS; ++i)
            for (c = 0; c < NZ; ++c) qA[i * NZ + c] = d[c * ROWS + i]; /* DAQP reads A by rows */
          memcpy(up, d + ROWS * NZ, sizeof up);
          memcpy(qf, d + ROWS * NZ + ROWS, sizeof qf);
          if (daqp_update_ldp(DAQP_UPDATE_M | DAQP_UPDATE_v | DAQP_UPDATE_d | DAQP_UPDATE_sense, &dw, &prob) < 0)
            bad = 1;
          daqp_solve(&res, &dw);
          bad |= res.exitflag != DAQP_EXIT_OPTIMAL;
          if (r == rounds - 1) memcpy(zs + k * NZ, x, sizeof x);
        }
#endif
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
#if WITH_DAQP
  out = fopen(argv[4], "wb");
  if (!out || fwrite(zs, sizeof(double), n * NZ, out) != (size_t)(n * NZ)) return 3;
  fclose(out);
  free_daqp_workspace(&dw);
#endif
  %(name)s_forces_free(s_step);
  %(name)s_forces_free(s_forces);
  return 0;
}
"""


@dataclass
class Case:
    """What the benchmark runs on: a robot's kinematics, canonical form, contacts (the tracker's),
    reference forces f_0, the name of its equilibrium block and the postures."""
    robot: str  # talos, allegro
    tag: str  # its folder in --work (with the shape)
    title: str
    pb: object
    cf: object
    contacts: list
    f_0: np.ndarray
    block: str
    postures: list


def talos(n: int) -> Case:
    """TALOS with feet and hands, along a straight path in joint space from half-sitting."""
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    return Case("talos", "talos", "TALOS feet and hands (30 forces, 32 joints)", F.posture_blocks(stance),
                F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False)), contacts, stance.f0, "G_b",
                talos_trajectory(robot, stance, n))


def allegro(n: int, tips: int) -> Case:
    """The Allegro hand holding a sphere with ``tips`` fingertips (the thumb and the first
    ``tips - 1`` fingers), along a straight path in joint space from the reference (the object
    where it is)."""
    g = F.examples.allegro_sphere(tips=(*ALLEGRO_TIPS[:tips - 1], ALLEGRO_TIPS[-1]))
    direction = np.random.default_rng(0).standard_normal(g.n_q)
    postures = [g.q_ref + s * direction for s in np.linspace(0.01, 0.05, n)]
    return Case("allegro", f"allegro{tips}", f"Allegro hand holding a sphere, {tips} fingertips ({3 * tips} forces, "
                f"{g.n_q} joints)", F.posture_blocks(g), F.canonical_form(g.system()), list(grasp_force_contacts(g)),
                g.preload_forces(), "G", postures)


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


def regenerate(folder: Path, make) -> Path:
    """``make()`` (a codegen.generate into ``folder``), the files whose bytes did not change
    keeping their modification times, so that make recompiles only what changed."""
    old = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.glob("*") if p.is_file()} \
        if folder.is_dir() else {}
    out = make()
    for name, (data, t) in old.items():
        p = out / name
        if p.is_file() and p.stat().st_mtime_ns != t and p.read_bytes() == data:
            os.utime(p, ns=(t, t))
    return out


def optimization(folder: Path) -> str:
    """The -O level of a folder's Makefile."""
    return re.search(r"^CFLAGS \?=.*?(-O\d)", (folder / "Makefile").read_text(), re.M).group(1)


def make(folder: Path, *targets: str) -> str:
    return subprocess.run(["make", "-C", str(folder), *targets], capture_output=True, text=True, check=True).stdout


def make_bench(out: Path) -> dict:
    """``make bench``'s medians (s): {'eval': ..., 'step': ...} (wall clock)."""
    found = dict(re.findall(r"_(eval|step)\b.*?: ([0-9.]+) us per call", make(out, "bench")))
    return {k: 1e-6 * float(v) for k, v in found.items()}


def build(folders: dict, name: str) -> bool:
    """Every library and object the rows need, two builds at a time: the three folders' Python
    libraries, the pyramids' Makefile objects and bench program, and the exact cones' force stage
    (its core NAME.o too unless its NAME.c is the pyramids' byte for byte). Returns whether the
    exact cones' driver links the pyramids' NAME.o."""
    shared = (folders["exact"] / f"{name}.c").read_bytes() == (folders["pyramid"] / f"{name}.c").read_bytes()
    jobs = [lambda: compile_library(folders["pyramid"]), lambda: make(folders["pyramid"], f"bench_{name}"),
            lambda: compile_library(folders["exact"]), lambda: compile_library(folders["blocks"]),
            lambda: make(folders["exact"], f"{name}_forces.o", *([] if shared else [f"{name}.o"]))]
    with ThreadPoolExecutor(2) as pool:
        for job in [pool.submit(j) for j in jobs]:
            job.result()
    return shared


def step_drivers(folder: Path, core: Path, ev, sizes: list, where: Path, n_z: int, cones: str) -> dict:
    """The driver of a generated step (``cones``: pyramid, exact) linked to the objects its
    folder's Makefile built (the core NAME.o from ``core``), and where the Makefile compiles below
    -O3 a second one with the force stage (and DAQP) compiled at -O3: {'as built': exe, '-O3':
    exe}. ``sizes``: the packed values of each input."""
    name, stage = ev.meta["name"], ev.meta["forces"]
    starts = np.cumsum([0] + list(sizes))
    outs = {stage["R_f"]: "R_f", stage["G_b"]: "G_b"}
    if sorted(o["name"] for o in ev.meta["outputs"]) != sorted(outs):
        raise RuntimeError(f"the driver passes {name}_eval the outputs {sorted(outs)} only, not "
                           f"{[o['name'] for o in ev.meta['outputs']]}")
    args = ", ".join([f"p + {s}" for s in starts[:-1]] + [outs[o["name"]] for o in ev.meta["outputs"]])
    f_0 = int(starts[[i.name for i in ev.inputs].index("f_0")])
    src = where / f"step_driver_{cones}.c"
    src.write_text(STEP_DRIVER % {"clocks": C_CLOCKS, "name": name, "NAME": name.upper(), "cones": cones, "n_z": n_z,
                                  "m_in": int(starts[-1]), "eval_args": args, "f_0": f_0,
                                  "daqp": int(stage["solver"] == "daqp"), "R_F": stage["R_f"].upper(),
                                  "G_B": stage["G_b"].upper()})
    sources = stage["sources"]
    objects = [str(core / f"{name}.o"), str(folder / f"{name}_forces.o")] + \
        [str(folder / s.replace(".c", ".o")) for s in sources]
    exes = {"as built": where / f"step_driver_{cones}"}
    base = ["cc", "-std=c99", "-O2", "-I", str(folder), "-o"]
    subprocess.run(base + [str(exes["as built"]), str(src)] + objects + ["-lm"], check=True, capture_output=True,
                   text=True)
    if optimization(folder) != "-O3":
        exes["-O3"] = where / f"step_driver_{cones}_O3"
        subprocess.run(base[:-1] + ["-O3", "-o", str(exes["-O3"]), str(src), objects[0],
                                    str(folder / f"{name}_forces.c")] + [str(folder / s) for s in sources] + ["-lm"],
                       check=True, capture_output=True, text=True)
    return exes


def write_rows(path: Path, rows: list) -> None:
    with open(path, "wb") as f:
        np.array([len(rows), rows[0].size], dtype=np.int64).tofile(f)
        np.array(rows, dtype=float).tofile(f)


def run_step(exe: Path, where: Path, rounds: int, cones: str) -> dict:
    done = subprocess.run([str(exe), str(where / "inputs.bin"), str(where / "qp.bin"), str(where / f"f_{cones}.bin"),
                           str(where / "z.bin"), str(rounds)], capture_output=True, text=True, check=True).stdout
    got = {m: (float(w), float(c)) for m, w, c in re.findall(r"(\w+) wall (\S+) cpu (\S+)", done)}
    got["bad"] = int(re.search(r"bad (\d+)", done).group(1))
    return got


def worst(fs, refs) -> float:
    """The worst relative difference of forces against the tracker's, over the postures."""
    return apart(fs, [r.f for r in refs])


def apart(fs, gs) -> float:
    """The worst relative difference of forces fs against gs, over the postures where both are solved."""
    return max((float(np.abs(np.asarray(f) - g).max() / np.abs(g).max()) for f, g in zip(fs, gs, strict=True)
                if f is not None and g is not None), default=float("nan"))


def same_status(got, refs) -> int:
    """On how many postures the generated step's status is the tracker's (a rank change is optimal)."""
    return sum((x.status if x.code != 6 else "optimal") == y.status for x, y in zip(got, refs, strict=True))


def goal_text(case: Case, cones: str, mode: str, cpu: float, peer: tuple[str, float] | None = None) -> str:
    """The goal met or not on this run's CPU time; where the goal is a peer's time (the force stage
    alone: OSQP's over pyramids, QOCOGEN's over exact cones) and the peer ran beside it, also the
    ratio to the peer in this very run (the machine's load moves both alike)."""
    goal = GOALS.get((case.robot, cones, mode))
    if goal is None:
        return ""
    text = f"<= {goal} us: {'met' if 1e6 * cpu <= goal else 'NOT met'}"
    if peer is not None:
        text += f"; {cpu / peer[1]:.2f}x {peer[0]}'s cpg_solve in this run"
    return text


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", choices=["talos", "allegro"], default="talos")
    ap.add_argument("--tips", type=int, choices=[3, 4], default=4, help="allegro: fingertips in contact")
    ap.add_argument("--postures", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=11, help="rounds of each Python row per run")
    ap.add_argument("--rounds", type=int, default=21, help="rounds of each C loop")
    ap.add_argument("--runs", type=int, default=3, help="runs of each C driver and Python row, in turn")
    ap.add_argument("--shape", choices=["kernel", "sx", "mx"], default=None,
                    help="the evaluators' code shape (default: kernel for TALOS, sx for the Allegro hand)")
    ap.add_argument("--cvxpygen", nargs="?", const="all", default=None,
                    help="CVXPYgen's solvers to time: all, or a list (QOCOGEN,OSQP)")
    ap.add_argument("--variants", default="pyramid,exact", help="CVXPYgen's problems: pyramid, exact")
    ap.add_argument("--work", type=Path, default=None, help="keep the generated folders here (and reuse CVXPYgen's)")
    args = ap.parse_args()
    case = talos(args.postures) if args.robot == "talos" else allegro(args.postures, args.tips)
    shape = args.shape or SHAPE[case.robot]
    pb, f_0, postures = case.pb, case.f_0, case.postures
    print(f"CPU vector flags (grep -o 'avx[^ ]*\\|fma\\|sse4_2' /proc/cpuinfo | sort -u): {cpu_flags()}")
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-") as tmp:
        root = (args.work.resolve() if args.work else Path(tmp)) / case.tag
        work = root / shape
        work.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        kw = {"kinematics": pb, "outputs": "f:q_r", "structure": DIAGONAL, "shape": shape, "force": True}
        folders = {cones: regenerate(work / cones, lambda cones=cones: codegen.generate(
                       case.cf, out_dir=work / cones, forces="min_norm", cone=cones, **kw))
                   for cones in ("pyramid", "exact")}
        # today's: the blocks alone
        folders["blocks"] = regenerate(work / "blocks", lambda: codegen.generate(
            case.cf, out_dir=work / "blocks", blocks=(case.block,), **kw))
        t_gen = time.perf_counter() - t0
        name = codegen.read_manifest(folders["pyramid"])["name"]
        shared = build(folders, name)
        t_build = time.perf_counter() - t0 - t_gen
        evs = {k: codegen.load(v) for k, v in folders.items()}
        names = [i.name for i in evs["pyramid"].inputs]
        calls = {k: ev.prepare(pb.evaluator_params(names)) for k, ev in evs.items()}
        n = len(postures)
        tracker = forces.ForceTracker(case.contacts, "min_norm", "inner")
        exact = forces.ForceTracker(case.contacts, "min_norm", "exact")

        def generated(call):
            def run():
                got = []
                for q in postures:
                    call.inputs["q"][:, 0] = q
                    got.append(call().forces)
                return got
            return run

        plain = calls["blocks"]

        def blocks_of():
            got = []
            for q in postures:
                plain.inputs["q"][:, 0] = q
                o = plain()
                got.append((o.map("f", "q_r").copy(), o.block(case.block).copy()))
            return got

        def today(trk):
            def run():
                got = []
                for q in postures:
                    plain.inputs["q"][:, 0] = q
                    o = plain()
                    got.append(trk.solve(f_0, o.map("f", "q_r"), o.block(case.block)))
                return got
            return run

        a, a_exact = generated(calls["pyramid"])(), generated(calls["exact"])()
        ref, ref_exact = today(tracker)(), today(exact)()
        blocks = blocks_of()
        same, same_exact = same_status(a, ref), same_status(a_exact, ref_exact)
        ranks = sorted({tracker._basis(R_f, G_b)[0].shape[1] for R_f, G_b in blocks})
        n_z = ranks[0]
        jobs = [("python", "generated step from Python (prepared call)", generated(calls["pyramid"]), n,
                 worst([x.f for x in a], ref)),
                ("python", "generated step, exact cones, from Python (prepared call)", generated(calls["exact"]), n,
                 worst([x.f for x in a_exact], ref_exact)),
                ("python", "today: generated blocks + forces.ForceTracker (Python, DAQP)", today(tracker), n, "ref"),
                ("python", "today, exact cones: generated blocks + ForceTracker (Clarabel)", today(exact), n,
                 "ref (exact)")]

        # the C loops: the steps' drivers, then CVXPYgen's, run in turn
        drivers = work / "drivers"
        drivers.mkdir(exist_ok=True)
        packed = [[pack(i, pb.evaluator_params(names, q=q)[i.name]) for i in evs["pyramid"].inputs] for q in postures]
        write_rows(drivers / "inputs.bin", [np.concatenate(p) for p in packed])
        sizes = [v.size for v in packed[0]]
        exes = {"pyramid": step_drivers(folders["pyramid"], folders["pyramid"], evs["pyramid"], sizes, drivers, n_z,
                                        "pyramid"),
                "exact": step_drivers(folders["exact"], folders["pyramid" if shared else "exact"], evs["exact"], sizes,
                                      drivers, n_z, "exact")}
        qp = cvx.parameters("pyramid", tracker, f_0, blocks) if len(ranks) == 1 else None
        if qp is None:
            print(f"the rank of E changes along the postures ({ranks}): no fixed-size program, no DAQP or CVXPYgen "
                  f"rows")
        m_qp = tracker.cons.G.shape[0] * (n_z + 1) + n_z
        write_rows(drivers / "qp.bin", [np.zeros(m_qp)] * n if qp is None else  # the driver reads zeros: z = 0
                   [np.concatenate([p["A"].ravel(order="F"), p["b"], p["q"]]) for p in qp])
        codes, notes, wrapper_jobs = cvxpygen_codes(args, root, tracker, exact, n_z, ranks, f_0, blocks, ref,
                                                    ref_exact)
        jobs += wrapper_jobs  # (section, label, function, postures, error)
        py_times = [[] for _ in jobs]
        c_runs = {(cones, k): [] for cones, e in exes.items() for k in e}
        cpg_runs = {(code.variant, label): [] for label, code, _, _ in codes}
        for _ in range(args.runs):
            for (cones, k) in c_runs:
                c_runs[cones, k].append(run_step(exes[cones][k], drivers, args.rounds, cones))
            for label, code, exe, values in codes:
                cpg_runs[code.variant, label].append(cvx.c_loop(exe, code, values, args.rounds))
            for times, job in zip(py_times, jobs, strict=True):  # in the same runs: the same drifts
                times.append(timed(job[2], args.repeat))
        bench = make_bench(folders["pyramid"])  # after the runs: its program was built with the rest
        py_rows = [(sec, label, statistics.median(t[0] for t in times) / count,
                    statistics.median(t[1] for t in times) / count, err, "")
                   for (sec, label, _, count, err), times in zip(jobs, py_times, strict=True)]
        f_c = {cones: np.fromfile(drivers / f"f_{cones}.bin").reshape(n, -1) for cones in exes}
        z_daqp = np.fromfile(drivers / "z.bin").reshape(n, -1)
        tight = tight_error(exact, f_0, blocks, ref_exact, n_z, f_c["exact"])
        t_total = time.perf_counter() - t0
        opt = {cones: optimization(folders[cones]) for cones in exes}

    def med(cones, k, mode):
        runs = c_runs[cones, k]
        return tuple(statistics.median(r[mode][i] for r in runs) for i in (0, 1))

    step = med("pyramid", "as built", "step")
    # the peers whose times the force stage's goals are (issue 23: OSQP's, QOCOGEN's), where they ran
    peers = {cones: (label, statistics.median(x["cpu"] for x in cpg_runs[cones, label]))
             for cones, label in (("pyramid", "OSQP"), ("exact", "QOCOGEN")) if (cones, label) in cpg_runs}
    pyr_o3 = ("pyramid", "-O3") in c_runs
    table = [("pyramid", "generated step, C loop over the postures (NAME_step)", *step, worst(f_c["pyramid"], ref),
              goal_text(case, "pyramid", "step", step[1])),
             ("pyramid", "  its blocks alone (NAME_eval)", *med("pyramid", "as built", "eval"), None, ""),
             ("pyramid", f"  its force stage alone (NAME_forces: basis + DAQP; the Makefile's {opt['pyramid']})",
              *med("pyramid", "as built", "forces"), None,
              goal_text(case, "pyramid", "forces", med("pyramid", "as built", "forces")[1], peers.get("pyramid")))]
    if pyr_o3:
        table += [("pyramid", "  the same at -O3", *med("pyramid", "-O3", "forces"), None, ""),
                  ("pyramid", "  the step with its force stage at -O3", *med("pyramid", "-O3", "step"), None, "")]
    if qp is not None:
        table += [("pyramid", f"  DAQP alone on CVXPYgen's A, b, q ({opt['pyramid']})",
                   *med("pyramid", "as built", "daqp"), worst(cvx.forces_of(tracker, f_0, blocks, z_daqp), ref), "")]
        if pyr_o3:
            table += [("pyramid", "  the same at -O3", *med("pyramid", "-O3", "daqp"), None, "")]
    table += [("pyramid", "make bench NAME_step (its test instance; loops one after the other)", bench["step"],
               None, None, ""),
              ("pyramid", "make bench NAME_eval", bench["eval"], None, None, "")]
    x_step = med("exact", "as built", "step")
    x_forces = med("exact", "as built", "forces")
    table += [("exact", "generated step, exact cones, C loop (NAME_step)", *x_step, worst(f_c["exact"], ref_exact),
               goal_text(case, "exact", "step", x_step[1])),
              ("exact", "  its blocks alone (NAME_eval)", *med("exact", "as built", "eval"), None, ""),
              ("exact", f"  its force stage alone (NAME_forces: basis + interior point; the Makefile's "
                        f"{opt['exact']})", *x_forces, None, goal_text(case, "exact", "forces", x_forces[1], peers.get("exact")))]
    if ("exact", "-O3") in c_runs:
        table += [("exact", "  the same at -O3", *med("exact", "-O3", "forces"), None, ""),
                  ("exact", "  the step with its force stage at -O3", *med("exact", "-O3", "step"), None, "")]
    table += [row for row in py_rows if row[0] == "python"]
    for variant in ("pyramid", "exact"):
        trk, refs = (tracker, ref) if variant == "pyramid" else (exact, ref_exact)
        for label, code, _, _ in codes:
            if code.variant != variant:
                continue
            r = cpg_runs[variant, label]
            err = worst(cvx.forces_of(trk, f_0, blocks, r[-1]["z"]), refs)
            table.append((f"cvx-{variant}", f"  {label:9s} cpg_solve, C loop ({r[-1]['iterations']:.1f} iterations)",
                          statistics.median(x["wall"] for x in r), statistics.median(x["cpu"] for x in r), err, ""))
        table += [(f"cvx-{variant}", *row[1:]) for row in py_rows if row[0] == variant]
    m, k = tracker.cons.G.shape[0], len(exact.cons.socs)
    heads = {"pyramid": f"generated step over inner pyramids ({m} rows, DAQP; the folder's Makefile at "
                        f"{opt['pyramid']}); err vs the tracker",
             "exact": f"generated step over exact cones ({k} SOC, the folder's interior point, no DAQP; its Makefile "
                      f"at {opt['exact']}); err vs the exact-cone tracker",
             "python": "from Python; err vs the tracker over the same cones",
             "cvx-pyramid": f"CVXPYgen 1.0.2, pyramid QP ({m} rows, -O3), every parameter updated per posture; err vs "
                            f"the tracker",
             "cvx-exact": f"CVXPYgen 1.0.2, exact cones ({k} SOC, -O3), every parameter updated per posture; err vs "
                          f"the exact-cone tracker (Clarabel)"}
    print(f"{case.title}, min_norm, {n} postures (E of {', '.join(map(str, ranks))} columns on every posture); "
          f"shape {shape}; medians per posture; x step: CPU time over the generated pyramid step's; goal: issue 23's, "
          f"on the CPU time")
    width = max(len(row[1]) for row in table)
    print(f"  {'':{width}s} {'wall us':>8s} {'CPU us':>8s} {'x step':>7s}  {'rel. err':>11s}  goal")
    section = None
    for group, label, wall, cpu, err, goal in table:
        if group != section:
            print(f"  {heads[group]}")
            section = group
        ratio = f"{cpu / step[1]:7.2f}" if cpu is not None else " " * 7
        cpu_text = f"{1e6 * cpu:8.1f}" if cpu is not None else " " * 8
        err_text = err if isinstance(err, str) else f"{err:8.1e}" if err is not None else ""
        print(f"  {label:{width}s} {1e6 * wall:8.1f} {cpu_text} {ratio}  {err_text:>11s}  {goal}".rstrip())
    for line in notes:
        print(f"  {line}")

    def codes_text(cones):
        runs = [r for (c, _), rs in c_runs.items() if c == cones for r in rs]
        return "all optimal" if not any(r["bad"] for r in runs) else "NOT all optimal"

    print(f"  statuses of the generated steps (Python) equal the tracker's: pyramids {same}/{n}, exact cones "
          f"{same_exact}/{n}; the C loops' codes: pyramids {codes_text('pyramid')}, exact cones "
          f"{codes_text('exact')}; against a tight Clarabel solve (1e-11): {tight}")
    print(f"  generated in {t_gen:.0f} s, compiled in {t_build:.0f} s (two at a time; the exact cones' driver links "
          f"{'the pyramids' if shared else 'its own'} NAME.o), the whole run from generation on {t_total:.0f} s (wall)")


def tight_error(exact, f_0, blocks, refs, n_z, generated) -> str:
    """How far the exact-cone tracker's forces (``refs``) and the generated exact-cone step's
    (``generated``: its C loop's) are from a tight Clarabel solve (CVXPY, tolerances 1e-11)."""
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
    tight = cvx.forces_of(exact, f_0, blocks, got)
    return (f"the exact-cone tracker {apart([r.f for r in refs], tight):.1e}, the generated exact-cone step (C loop) "
            f"{apart(generated, tight):.1e}")


def cvxpygen_codes(args, work, tracker, exact, n_z, ranks, f_0, blocks, ref, ref_exact):
    """CVXPYgen's generated codes and drivers [(label, code, exe, parameter values)], the notes for
    the table and the Python wrapper's jobs [(section, label, function, postures, error)]. Every
    solver at its defaults (quiet), as CVXPYgen's wrapper sets them; OSQP also at eps_abs = eps_rel
    = 1e-7 (its default 1e-3 stops ~1e-3 off). ``work``: CVXPYgen's folders go in work/cvxpygen."""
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
