"""CVXPYgen's generated C for the force problem of ``forces.ForceTracker``, for
``benchmarks/embedded.py --cvxpygen`` (cvxpygen is not a dependency of the toolkit: ``pip install
cvxpygen==1.0.2`` brings it and cvxpy; this module imports neither until asked).

At each posture f = f_0 + E z, E the orthonormal basis of range R_f within ker G_b
(``ForceTracker._basis``), in units of the force scale s as the tracker solves it (a = f_0 / s):

* ``pyramid``: minimize 1/2 |z|^2 + q . z  subject to  A z <= b, with the parameters
  A = -G E, b = G a + h / s, q = E^T a (``ForceTracker.cons``: 50 rows for TALOS's 10 contacts),
  DAQP's problem in the tracker and in the generated step;
* ``exact``: the same objective subject to the linear rows (normal >= f_min) and one second-order
  cone per contact, c0 . f / s + h0 / s >= |T f / s| (``ForceTracker._conic_data``), with the
  parameters A_l = -G E, b_l = G a + h / s, C = c0 E, c = c0 a + h0 / s, T_z = T E, t = T a.

Both are DPP (the parameters enter affinely, none multiplies another), so CVXPYgen generates C
whose ``cpg_solve`` takes every parameter afresh at each call. The number of columns of E is a
size of the generated problem: it is fixed along a trajectory whose rank does not change
(``parameters`` refuses one that does). ``Code`` builds a generated folder's library with CMake,
writes a C driver that reads every posture's parameters from a binary file (no Python in the
timed loop), and imports CVXPYgen's Python wrapper.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

VERSION = "1.0.2"
INSTALL = f"pip install cvxpygen=={VERSION}"
# which solvers CVXPYgen generates C for, per variant (CVXPYgen's names); OSQP is a QP solver only
SOLVERS = {"pyramid": ("QOCOGEN", "QOCO", "OSQP", "SCS", "ECOS", "CLARABEL"),
           "exact": ("QOCOGEN", "QOCO", "SCS", "ECOS", "CLARABEL")}


def available() -> str | None:
    """None when cvxpygen (and cvxpy) import, else why not."""
    try:
        import cvxpy  # noqa: F401
        import cvxpygen  # noqa: F401
    except ImportError as e:
        return f"not installed ({INSTALL}): {e}"
    return None


def missing(solver: str) -> str | None:
    """What CVXPYgen's build of ``solver`` needs that is not here (None: nothing). Clarabel's C is
    a Rust library that CMake builds with cargo, whose header cbindgen 0.24.5 writes (CMake runs
    ``cargo install cbindgen``), over Clarabel.cpp, which needs Eigen3; this benchmark builds it
    offline (CARGO_NET_OFFLINE), so the crates must be in cargo's cache beforehand."""
    if solver != "CLARABEL":
        return None
    need = []
    if not shutil.which("cargo"):
        need.append("cargo (rustup)")
    cbindgen = shutil.which("cbindgen") or shutil.which(str(Path.home() / ".cargo" / "bin" / "cbindgen"))
    if not cbindgen or "0.24.5" not in subprocess.run([cbindgen, "--version"], capture_output=True, text=True).stdout:
        need.append("cbindgen 0.24.5 (cargo install cbindgen --version 0.24.5)")
    if not any(Path(d).exists() for d in ("/usr/share/eigen3/cmake", "/usr/lib/cmake/eigen3", "/usr/local/share/eigen3")):
        need.append("Eigen3 (apt-get install libeigen3-dev)")
    if need:
        import cvxpygen

        manifest = Path(cvxpygen.__file__).parent / "solvers" / "Clarabel.cpp" / "rust_wrapper" / "Cargo.toml"
        return (f"needs {', '.join(need)}, and Clarabel's crates in cargo's cache (cargo fetch --manifest-path "
                f"{manifest})")
    return None


# -- the parametrized problems ------------------------------------------------------------------
def problem(variant: str, n_z: int, tracker):
    """The CVXPY problem of ``variant`` with z of n_z components, for the tracker's constraints
    (pyramids for ``pyramid``, exact cones for ``exact``): (problem, z, parameters by name)."""
    import cvxpy as cp

    cons = tracker.cons
    z = cp.Variable(n_z, name="z")
    m = cons.G.shape[0]
    if variant == "pyramid":
        if cons.socs:
            raise ValueError("the pyramid variant needs a tracker with pyramids (cone='inner' or 'outer')")
        par = {"A": cp.Parameter((m, n_z), name="A"), "b": cp.Parameter(m, name="b"),
               "q": cp.Parameter(n_z, name="q")}
        constraints = [par["A"] @ z <= par["b"]]
    elif variant == "exact":
        k = len(cons.socs)
        if not k or len({T.shape[0] for _, _, T in cons.socs}) != 1:
            raise ValueError("the exact variant needs a tracker with exact cones of one size (cone='exact')")
        d = cons.socs[0][2].shape[0]
        par = {"A_l": cp.Parameter((m, n_z), name="A_l"), "b_l": cp.Parameter(m, name="b_l"),
               "C": cp.Parameter((k, n_z), name="C"), "c": cp.Parameter(k, name="c"),
               "T_z": cp.Parameter((k * d, n_z), name="T_z"), "t": cp.Parameter(k * d, name="t"),
               "q": cp.Parameter(n_z, name="q")}
        constraints = [par["A_l"] @ z <= par["b_l"]]
        constraints += [cp.SOC(par["C"][i] @ z + par["c"][i], par["T_z"][i * d:(i + 1) * d] @ z + par["t"][i * d:(i + 1) * d])
                        for i in range(k)]
    else:
        raise ValueError(f"variant: 'pyramid' or 'exact', got {variant!r}")
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(z) + par["q"] @ z), constraints)
    assert prob.is_dpp(), "the parametrization must be DPP for CVXPYgen"
    return prob, z, par


def parameters(variant: str, tracker, f_0, blocks) -> list[dict]:
    """Each posture's parameter values (by name) from its blocks [(R_f, G_b), ...], with the
    tracker's force scale (the tracker must have solved once, so that its scale is set); all of
    one rank (else ValueError: the generated problem's size is the rank)."""
    cons, s = tracker.cons, tracker.scale
    if s is None:
        raise ValueError("the tracker has no force scale yet: solve one posture first")
    a = np.asarray(f_0, dtype=float) / s
    out, ranks = [], set()
    for R_f, G_b in blocks:
        E, _ = tracker._basis(R_f, G_b)
        ranks.add(E.shape[1])
        p = {"q": E.T @ a}
        if variant == "pyramid":
            p.update(A=-cons.G @ E, b=cons.G @ a + cons.h / s)
        else:
            C0 = np.array([c0 for c0, _, _ in cons.socs])
            H0 = np.array([h0 for _, h0, _ in cons.socs])
            T = np.vstack([T for _, _, T in cons.socs])
            p.update(A_l=-cons.G @ E, b_l=cons.G @ a + cons.h / s, C=C0 @ E, c=C0 @ a + H0 / s, T_z=T @ E, t=T @ a)
        out.append(p)
    if len(ranks) != 1:
        raise ValueError(f"the rank of E changes along the postures ({sorted(ranks)}): CVXPYgen's problem has one size")
    return out


def forces_of(tracker, f_0, blocks, zs) -> list[np.ndarray]:
    """The forces f = f_0 + E z s of each posture's z (z in units of the scale s)."""
    return [np.asarray(f_0) + tracker._basis(R_f, G_b)[0] @ (np.asarray(z) * tracker.scale)
            for (R_f, G_b), z in zip(blocks, zs, strict=True)]


# -- generating, building, driving ------------------------------------------------------------
@contextlib.contextmanager
def _quiet(log: Path):
    """CVXPYgen, the solvers and their builds print a lot, some of it from C and subprocesses
    (file descriptors 1 and 2): all into ``log``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log, "a") as f:
        os.dup2(f.fileno(), 1)
        os.dup2(f.fileno(), 2)
        try:
            with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.redirect_stderr(io.StringIO()) as err:
                yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            f.write(out.getvalue() + err.getvalue())


@dataclass
class Code:
    """One generated folder: its problem's parameters (name, size, order of the driver's file)."""
    name: str
    solver: str
    variant: str
    folder: Path
    params: list  # [(name, size)]
    n_z: int
    seconds: float = 0.0

    @property
    def prefix(self) -> str:
        """The prefix of the generated C's names."""
        return self.name + "_"


def generate(variant: str, solver: str, n_z: int, tracker, work: Path) -> Code:
    """CVXPYgen's code for ``variant`` with ``solver`` in ``work`` (its Python wrapper compiled
    too), reused when the folder holds code of the same version, variant, solver and sizes."""
    from cvxpygen import cpg

    prob, _, par = problem(variant, n_z, tracker)
    work.mkdir(parents=True, exist_ok=True)
    name = f"{variant}_{solver.lower()}"
    folder = work / name
    params = [(k, int(p.size)) for k, p in par.items()]
    stamp = f"cvxpygen {VERSION} {variant} {solver} n_z={n_z} {params} G={tracker.cons.G.shape}"
    mark = folder / "fundamental-stamp.txt"
    t0 = time.perf_counter()
    if not (mark.exists() and mark.read_text() == stamp):
        shutil.rmtree(folder, ignore_errors=True)
        here = os.getcwd()
        os.environ["CARGO_NET_OFFLINE"] = "true"  # Clarabel's Rust crates from cargo's cache only: no download
        os.chdir(work)  # CVXPYgen writes and imports its folder relative to the working directory
        try:
            with _quiet(work / f"{name}.log"):
                cpg.generate_code(prob, code_dir=name, solver=solver, prefix=name, wrapper=True)
        finally:
            os.chdir(here)
        if not list(folder.glob("cpg_module*.so")):  # CVXPYgen says nothing when pip's build of it fails
            raise RuntimeError(f"CVXPYgen's Python wrapper did not build (see {work / (name + '.log')})")
        mark.write_text(stamp)
    return Code(name, solver, variant, folder, params, n_z, time.perf_counter() - t0)


# The C drivers' clock (wall or this thread's CPU time, in s) and the comparison their qsort of
# the rounds' times uses: shared by this benchmark's drivers and embedded.py's.
C_CLOCKS = r"""static double clock_of(clockid_t id) {
  struct timespec t;
  clock_gettime(id, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static int ascending(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}
"""

DRIVER = r"""/* The timed loop of %(name)s (CVXPYgen, %(solver)s): every posture's parameters from a
   binary file (int64 postures, int64 values per posture, then the values, each parameter
   column-major), all updated, then cpg_solve; after a round untimed, per round the time per
   posture (wall and this thread's CPU), the medians printed; the last round's z written. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "cpg_workspace.h"
#include "cpg_solve.h"

%(clocks)s
int main(int argc, char **argv) {
  long long n, m;
  long k, r, i, rounds = argc > 3 ? atol(argv[3]) : 7, iters = 0;
  double *p, *zs, *wall, *cpu;
  FILE *in = argc > 2 ? fopen(argv[1], "rb") : NULL, *out;
  if (!in || fread(&n, sizeof n, 1, in) != 1 || fread(&m, sizeof m, 1, in) != 1 || m != %(m)d) return 2;
  p = malloc(sizeof(double) * n * m);
  zs = malloc(sizeof(double) * n * %(n_z)d);
  wall = malloc(sizeof(double) * rounds);
  cpu = malloc(sizeof(double) * rounds);
  if (!p || !zs || !wall || !cpu || fread(p, sizeof(double), n * m, in) != (size_t)(n * m)) return 2;
  fclose(in);
%(settings)s
  for (r = -1; r < rounds; ++r) {
    double w0 = clock_of(CLOCK_MONOTONIC), c0 = clock_of(CLOCK_THREAD_CPUTIME_ID);
    for (k = 0; k < n; ++k) {
      const double *x = p + k * m;
%(updates)s
      %(prefix)scpg_solve();
      if (r == rounds - 1) {
        memcpy(zs + k * %(n_z)d, %(prefix)sCPG_Result.prim->z, sizeof(double) * %(n_z)d);
        iters += %(prefix)sCPG_Result.info->iter;
      }
    }
    if (r >= 0) {
      wall[r] = (clock_of(CLOCK_MONOTONIC) - w0) / n;
      cpu[r] = (clock_of(CLOCK_THREAD_CPUTIME_ID) - c0) / n;
    }
  }
  qsort(wall, rounds, sizeof *wall, ascending);
  qsort(cpu, rounds, sizeof *cpu, ascending);
  printf("wall %%.9g cpu %%.9g iterations %%.3f\n", wall[rounds / 2], cpu[rounds / 2], (double)iters / n);
  out = fopen(argv[2], "wb");
  if (!out || fwrite(zs, sizeof(double), n * %(n_z)d, out) != (size_t)(n * %(n_z)d)) return 3;
  fclose(out);
  return 0;
}
"""


def build_driver(code: Code, settings: dict | None = None, tag: str = "") -> Path:
    """CVXPYgen's C library (CMake, its flags: -O3) and the driver linked to it. Clarabel's
    Rust library is the one its Python wrapper's build made (cargo, release); its CMake expects
    the wrapper's source tree, so the CVXPYgen sources are compiled with the driver instead."""
    c = code.folder / "c"
    build = c / "build"
    rust = c / "solver_code" / "rust_wrapper" / "target" / "release" / "libclarabel_c.a"
    if (c / "solver_code" / "rust_wrapper").exists():
        if not rust.exists():
            raise RuntimeError(f"{rust} is missing: the Python wrapper's build (cargo) did not finish")
        sources, libs = [str(c / "src" / "cpg_workspace.c"), str(c / "src" / "cpg_solve.c")], [str(rust)]
    else:
        lib = build / "out" / "libcpg.a"
        if not lib.exists():
            subprocess.run(["cmake", "-S", str(c), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"], check=True,
                           capture_output=True, text=True)
            subprocess.run(["cmake", "--build", str(build), "--target", "cpg", "-j", "2"], check=True,
                           capture_output=True, text=True)
        sources, libs = [], [str(lib)] + [str(p) for p in build.rglob("*.a") if p != lib]
    updates, off = [], 0
    for pname, size in code.params:
        updates.append(f"      for (i = 0; i < {size}; ++i) {code.prefix}cpg_update_{pname}(i, x[{off} + i]);")
        off += size
    header = (c / "include" / "cpg_solve.h").read_text()
    # as CVXPYgen's Python wrapper does before each solve: the solver's defaults (QOCOGEN's
    # workspace holds zeros until then: no iteration), then quiet (QOCO and SCS print each solve)
    settings = {"default_settings": None, **({"verbose": 0} if "cpg_set_solver_verbose" in header else {}),
                **(settings or {})}
    lines = [f"  {code.prefix}cpg_set_solver_{k}({'' if v is None else repr(v)});" for k, v in settings.items()]
    src = code.folder / f"driver{tag}.c"
    src.write_text(DRIVER % {"clocks": C_CLOCKS, "name": code.name, "solver": code.solver, "m": off, "n_z": code.n_z,
                             "prefix": code.prefix, "updates": "\n".join(updates), "settings": "\n".join(lines)})
    exe = code.folder / f"driver{tag}"
    includes = sorted({str(p.parent) for p in c.rglob("*.h") if "target" not in p.parts}
                      | {str(p) for p in c.rglob("include") if p.is_dir() and "target" not in p.parts})
    cmd = (["cc", "-O3", "-o", str(exe), str(src)] + sources + [f"-I{d}" for d in includes] + libs + libs
           + ["-lm", "-ldl", "-lpthread"])
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return exe


def write_parameters(code: Code, values: list[dict], path: Path) -> None:
    """Every posture's parameters in the driver's order, each column-major (CVXPY's order)."""
    rows = [np.concatenate([np.asarray(v[n], dtype=float).ravel(order="F") for n, _ in code.params]) for v in values]
    m = rows[0].size
    with open(path, "wb") as f:
        np.array([len(rows), m], dtype=np.int64).tofile(f)
        np.array(rows, dtype=float).tofile(f)


def c_loop(exe: Path, code: Code, values: list[dict], rounds: int, runs: int = 1) -> dict:
    """The driver's medians (s per posture): {'wall', 'cpu', 'iterations', 'z'} (the medians over
    ``runs`` runs of the driver, each the median of its rounds)."""
    data, got = exe.parent / "postures.bin", exe.parent / "z.bin"
    write_parameters(code, values, data)
    walls, cpus = [], []
    for _ in range(runs):
        done = subprocess.run([str(exe), str(data), str(got), str(rounds)], check=True, capture_output=True,
                              text=True).stdout
        found = dict(re.findall(r"(\w+) ([0-9.eE+-]+)", done))
        walls.append(float(found["wall"]))
        cpus.append(float(found["cpu"]))
    z = np.fromfile(got, dtype=float).reshape(len(values), code.n_z)
    return {"wall": statistics.median(walls), "cpu": statistics.median(cpus),
            "iterations": float(found["iterations"]), "z": list(z)}


def python_wrapper(code: Code, tracker):
    """CVXPYgen's Python wrapper: solve(values) -> z, with the problem's parameters set from
    ``values`` and ``problem.solve(method=...)``, the method named after the folder (CVXPY
    registers a solve method for every Problem: one name for all would solve every problem with the
    last registered wrapper)."""
    work = str(code.folder.parent)
    if work not in sys.path:
        sys.path.insert(0, work)
    module = importlib.import_module(f"{code.name}.cpg_solver")
    prob, z, par = problem(code.variant, code.n_z, tracker)
    prob.register_solve(code.name, module.cpg_solve)
    # quiet, as the C driver (the wrapper sets the solver's defaults before each solve: SCS's and
    # QOCO's print every solve)
    quiet = {"verbose": False} if hasattr(module.cpg_module, "set_solver_verbose") else {}

    def solve(values):
        for k, p in par.items():
            p.value = values[k]
        prob.solve(method=code.name, **quiet)
        return z.value

    return solve
