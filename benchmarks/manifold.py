"""The equilibrium manifold at Allegro size, side by side in one run (medians; this machine is noisy).

The Allegro hand with two synergies and variable stiffness joints (24 unknowns: the object's
twist, 16 joints, 2 synergies; 24 inputs: w_e, sigma_r, 16 stiffness inputs):

1. the blocks: the equations, the FGM and the input columns at one state, by CasADi's virtual
   machine (what ``manifold`` runs) and by the same function compiled to C by CasADi (``cc
   -O1``), each with and without turning CasADi's results into numpy arrays; beside them the
   canonical form's maps in the generated posture evaluator (``codegen``, C loop), where C
   exists for the grasp at its reference;
2. the solver: one Newton step (LU of the 24 x 24 FGM) and the predictor's maps -FGM^-1 B;
3. one Newton correction, one continuation step, and a full compliance regulation run (C_g's
   (0, 0) and (1, 1) entries to 0.8 of their values), with the time spent in the blocks
   (calls to ``evaluate``) against the rest (the solver and Python);
4. planning (``manifold.plan``) on the plain Allegro grasp (22 unknowns, 44 ambient
   coordinates): the sphere turned by 0.05 rad about z and by 0.3 rad about y (about z no
   equilibrium holds it past about 0.1 rad), the constraint by CasADi's virtual machine and by
   its C (``codegen.compile_function``), alternated round by round; medians of the whole call
   (goal equilibrium, checks, OMPL, the CasADi verification of every state) and of OMPL's
   solve alone. The compile is a one-time cost, reported apart; its folder is kept under
   ``--work DIR`` (a cache: a second run compiles nothing).

    python benchmarks/manifold.py [--repeat 21] [--plans 7] [--work DIR] [--only plan]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

import fundamental as F
from fundamental.manifold import EquilibriumEquations, regulate, solve
from fundamental.manifold.continuation import _advance
from fundamental.studies.examples import with_variable_stiffness

sys.path.insert(0, str(Path(__file__).resolve().parent))
from accuracy_cost import vector_flags  # noqa: E402
from timing import median_time as median  # noqa: E402


def row(label, seconds, base=None):
    ratio = f"{base / seconds:9.2f}x" if base else " " * 10
    return f"  {label:62s} {seconds * 1e6:11.1f} us {ratio}"


class Counted:
    """Wraps ``eqs._evaluate`` (what ``evaluate`` and the solvers' loops call) to count its calls
    and the time spent in them."""

    def __init__(self, eqs):
        self.eqs, self.inner, self.calls, self.seconds = eqs, eqs._evaluate, 0, 0.0
        eqs._evaluate = self

    def __call__(self, *args, **kwargs):
        """``evaluate``, timed."""
        t = time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.calls += 1
            self.seconds += time.perf_counter() - t

    def reset(self):
        """Start counting again."""
        self.calls, self.seconds = 0, 0.0


def compiled(fn, tmp: Path):
    """The CasADi function compiled to C by CasADi and loaded back (``ca.external``)."""
    fn.generate("manifold_eq.c", {"with_header": False})
    src = Path("manifold_eq.c")
    c_file, lib = tmp / "manifold_eq.c", tmp / "manifold_eq.so"
    src.replace(c_file)
    t = time.perf_counter()
    subprocess.run(["cc", "-O1", "-shared", "-fPIC", str(c_file), "-o", str(lib)], check=True)
    return ca.external(fn.name(), str(lib)), time.perf_counter() - t


def posture_maps(tmp: Path, rep: int):
    """The canonical form's maps from the posture in generated C (C loop), when codegen builds."""
    import codegen
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from evaluate import c_loop_time

    g = F.examples.load("allegro-sphere", synergies="two")
    pb, cf = F.posture_blocks(g), F.canonical_form(g.system())
    out = codegen.generate(cf, kinematics=pb, structure={"K_c": "diagonal", "K_q": "diagonal"}, name="allegro_syn",
                           out_dir=tmp / "posture", shape="sx")
    params = pb.evaluator_params([i.name for i in codegen.load(out).inputs])
    return c_loop_time(out, "allegro_syn", params, rep)


def planning(work: Path, rounds: int, rep: int):
    """Section 4: plans with the CasADi and the C constraint, side by side."""
    from scipy.spatial.transform import Rotation

    import codegen
    from fundamental.manifold import chart_function, plan
    from fundamental.manifold.constraint import default_constraint

    eqs = EquilibriumEquations(F.examples.load("allegro-sphere"))
    vm = default_constraint(eqs)
    t = time.perf_counter()
    c = codegen.compile_function(chart_function(eqs), work)
    print(f"\n4. planning, Allegro ({eqs.n_unknowns} unknowns); CPU vector flags: {vector_flags()}")
    print(f"  the C constraint: {vm.function.n_instructions()} instructions, compiled and loaded in "
          f"{time.perf_counter() - t:.2f} s (a one-time cost; under {work}, reused when there) with "
          f"{' '.join(codegen.function.FLAGS)}")
    point = np.zeros(vm.function.size1_in(0))
    point[6:22] = eqs.q_ref
    base = median(lambda: vm(point), rep, 5)
    print(row("one constraint call (r, Jacobian, f): CasADi VM", base, base))
    print(row("one constraint call: C", median(lambda: c(point), rep, 20), base))
    for axis, angle in (("z", 0.05), ("y", 0.3)):
        g = eqs.pose_ref.copy()
        g[:3, :3] = Rotation.from_rotvec(angle * np.eye(3)["xyz".index(axis)]).as_matrix() @ g[:3, :3]
        times = {"CasADi VM": [], "C": []}
        for _ in range(rounds):  # alternated: both see the same stretch of OMPL's random stream
            for label, constraint in (("CasADi VM", None), ("C", c)):
                t = time.perf_counter()
                out = plan(eqs, g, friction=1.0, time_limit=60, constraint=constraint)
                times[label].append((time.perf_counter() - t, out.seconds, out.solved, len(out.equilibria)))
        base = None
        for label, runs in times.items():
            whole, solve = np.median([r[0] for r in runs]), np.median([r[1] for r in runs])
            base = base or (whole, solve)
            print(f"  plan {angle} rad about {axis}, {label:9s}: whole call {whole:6.3f} s ({base[0] / whole:5.2f}x), "
                  f"OMPL's solve {solve:6.3f} s ({base[1] / solve:5.2f}x); {sum(r[2] for r in runs)}/{rounds} solved "
                  f"and verified, median {np.median([r[3] for r in runs]):.0f} states")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--plans", type=int, default=7, help="rounds of plans per case (section 4)")
    ap.add_argument("--work", help="the folder the C constraint is compiled in, kept (default: a temporary one)")
    ap.add_argument("--only", choices=["plan"], help="run section 4 only")
    args = ap.parse_args()
    rep = args.repeat
    warnings.simplefilter("ignore")
    if args.work:
        planning(Path(args.work), args.plans, rep)
    else:
        with tempfile.TemporaryDirectory(prefix="fundamental-bench-plan-") as tmp:
            planning(Path(tmp), args.plans, rep)
    if args.only:
        return
    eqs = EquilibriumEquations(with_variable_stiffness(F.examples.load("allegro-sphere", synergies="two")))
    t = time.perf_counter()
    start = solve(eqs, {"sigma_r": [0.05, -0.03], "p": 0.2 * np.ones(16)})
    print(f"Allegro, two synergies, VSA joints: {eqs.n_unknowns} unknowns, "
          f"{eqs.input_vector(start.inputs).size} inputs; equations built and solved in {time.perf_counter() - t:.2f} s")
    fn = eqs.function
    x = [start.inputs[n] for n, _ in eqs.inputs]
    call = [start.pose, start.q, start.sigma, *x]
    with tempfile.TemporaryDirectory(prefix="fundamental-bench-manifold-") as tmp:
        ext, t_cc = compiled(fn, Path(tmp))
        print(f"\n1. the blocks (r, FGM, B, f) at one state (CasADi's C compiled in {t_cc:.1f} s)")
        base = median(lambda: eqs.evaluate(start), rep, 5)
        print(row("manifold: CasADi VM, results as numpy arrays (evaluate)", base, base))
        print(row("CasADi VM, CasADi's own results", median(lambda: fn(*call), rep, 5), base))
        print(row("CasADi's C (cc -O1), CasADi's own results", median(lambda: ext(*call), rep, 5), base))
        print(row("CasADi's C, results as numpy arrays", median(lambda: [np.array(r) for r in ext(*call)], rep, 5),
                  base))
        try:
            t_post = posture_maps(Path(tmp), rep)
            print(row("generated posture evaluator, canonical maps at the reference (C loop)", t_post, base))
        except Exception as e:  # no compiler: the row is left out, and says why
            print(f"  generated posture evaluator: not built ({e})")
    v = eqs.evaluate(start)
    print("\n2. the solver")
    t_step = median(lambda: np.linalg.solve(v["A"], v["r"]), rep, 20)
    print(row("Newton step: solve FGM dz = -r (24 x 24)", t_step, base))
    print(row("predictor maps: M = -FGM^-1 B", median(lambda: np.linalg.solve(v["A"], v["B"]), rep, 20), base))
    counted = Counted(eqs)
    print("\n3. whole operations (blocks = time inside evaluate)")
    moved = eqs.step(start, 1e-4 * np.ones(eqs.n_unknowns))
    for label, op in (("one Newton correction (from a state 1e-4 off)", lambda: solve(eqs, start=moved)),
                      ("one continuation step (predict, correct)",
                       lambda: _advance(eqs, start, eqs.input_vector(start.inputs) + 0.01,
                                        0.01 * np.ones(eqs.input_vector(start.inputs).size), None))):
        counted.reset()
        total = median(op, rep)
        calls, inside = counted.calls / rep, counted.seconds / rep
        print(row(f"{label}: {calls:.0f} evaluations", total))
        print(row("   of which in the blocks", inside), f"({inside / total:.0%})")
    C0 = eqs.compliance(eqs.reference())
    counted.reset()
    t = time.perf_counter()
    run = regulate(eqs, 0.8 * C0, entries=[(0, 0), (1, 1)])
    total = time.perf_counter() - t
    print(row(f"regulation ({run.status}, {len(run.errors) - 1} steps, {counted.calls} evaluations)", total))
    print(row("   of which in the blocks", counted.seconds), f"({counted.seconds / total:.0%})")


if __name__ == "__main__":
    main()
