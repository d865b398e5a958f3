"""The parametrized problem that ``benchmarks/embedded.py --cvxpygen`` hands to CVXPYgen
(``benchmarks/cvxpygen_forces.py``) has the tracker's optimum: solved by CVXPY (Clarabel, tight
tolerances) from the parameters of one TALOS posture, its forces are ``forces.ForceTracker``'s
(DAQP for the pyramids, Clarabel on its own conic form for the exact cones)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from fundamental import forces
from fundamental.robots.humanoid import Humanoid
from fundamental.robots.posture import stance_at

pytest.importorskip("cvxpygen", reason="cvxpygen is not installed (pip install cvxpygen==1.0.2): the benchmark's "
                                       "CVXPYgen rows are optional")
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import cvxpygen_forces as cvx  # noqa: E402


@pytest.fixture(scope="module")
def posture():
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    q = robot.q[7:] + 0.02 * np.random.default_rng(3).standard_normal(robot.n_q)  # off the symmetric posture
    st = stance_at(stance, {"base": robot.q[:7], "q": q, "f_0": stance.f0})
    return contacts, st, st.canonical("elastic", True, False).map("f", "q_r")


@pytest.mark.parametrize("variant, cone, rtol", [("pyramid", "inner", 1e-8), ("exact", "exact", 3e-5)])
def test_cvxpygen_problem_has_the_trackers_forces(posture, variant, cone, rtol):
    # the exact tracker stops at Clarabel's default tolerances: its forces are ~5e-6 off the optimum
    contacts, st, R_f = posture
    tracker = forces.ForceTracker(contacts, "min_norm", cone)
    want = tracker.solve(st.f0, R_f, st.G_b)
    assert want.ok
    (values,) = cvx.parameters(variant, tracker, st.f0, [(R_f, st.G_b)])
    prob, z, par = cvx.problem(variant, want.z.size, tracker)
    for name, p in par.items():
        p.value = values[name]
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=400)
    assert prob.status.startswith("optimal")
    (f,) = cvx.forces_of(tracker, st.f0, [(R_f, st.G_b)], [z.value])
    assert np.abs(f - want.f).max() <= rtol * np.abs(want.f).max()
    assert tracker.cons.margins(f).min() >= -1e-6 * tracker.scale  # and it satisfies the tracker's margins

