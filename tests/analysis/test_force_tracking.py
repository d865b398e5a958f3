"""The force tracker (one solver set up once, updated in place) against ``forces.optimize``
(the force set and a fresh solver at every posture), along a posture trajectory of TALOS."""

import numpy as np
import pytest

from fundamental import forces
from fundamental.analysis.forces.tracking import ForceTracker
from fundamental.errors import ParameterError
from fundamental.robots.humanoid import Humanoid, HumanoidContact
from fundamental.robots.posture import stance_at


@pytest.fixture(scope="module")
def trajectory():
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    rng = np.random.default_rng(7)
    direction = rng.standard_normal(robot.n_q)
    out = []
    for s in np.linspace(0.01, 0.03, 3):  # a short straight path in joint space, off the symmetric posture
        st = stance_at(stance, {"base": robot.q[:7], "q": robot.q[7:] + s * direction, "f_0": stance.f0})
        out.append((st, st.canonical("elastic", True, False).map("f", "q_r")))
    return contacts, out


@pytest.mark.parametrize("cone, objective", [("inner", "min_norm"), ("exact", "min_norm"), ("exact", "margin"),
                                             ("inner", "margin"), ("outer", "margin")])
def test_tracker_follows_fresh_optimizations(trajectory, cone, objective):
    contacts, path = trajectory
    tracker = ForceTracker(contacts, objective, cone)
    for k, (st, R_f) in enumerate(path):
        got = tracker.solve(st.f0, R_f, st.G_b)
        want = forces.optimize(forces.compliant_set(st, R_f=R_f), contacts, objective, cone)
        assert got.ok and want.ok and got.rebuilt == (k == 0)
        assert abs(got.value - want.value) <= 1e-6 * max(1.0, abs(want.value))
        # the forces are controllable and balance the load: f - f_0 = R_f q_r, G_b (f - f_0) = 0
        assert np.allclose(R_f @ got.q_r, got.f - st.f0, atol=1e-8 * np.abs(st.f0).max())
        assert np.abs(st.G_b @ (got.f - st.f0)).max() < 1e-8 * np.abs(st.f0).max()
        if objective == "min_norm":  # a strictly convex optimum: the same forces
            assert np.abs(got.f - want.f).max() < 1e-5 * np.abs(want.f).max()


def test_tracker_sets_up_again_when_the_rank_changes(trajectory):
    contacts, path = trajectory
    st, R_f = path[0]
    tracker = ForceTracker(contacts, "min_norm", "inner")
    assert tracker.solve(st.f0, R_f, st.G_b).rebuilt
    U, s, Vt = np.linalg.svd(R_f, full_matrices=False)
    fewer = (U[:, :8] * s[:8]) @ Vt[:8]
    res = tracker.solve(st.f0, fewer, st.G_b)
    assert res.rebuilt and res.ok
    want = forces.optimize(forces.compliant_set(st, R_f=fewer), contacts, "min_norm", "inner")
    assert abs(res.value - want.value) <= 1e-6 * want.value


def test_tracker_refuses_bad_input(trajectory):
    contacts, path = trajectory
    st, R_f = path[0]
    with pytest.raises(ParameterError, match="cone 'inner' with objective 'barrier' is not offered"):
        ForceTracker(contacts, "barrier", "inner")
    tracker = ForceTracker(contacts, "min_norm", "inner")
    with pytest.raises(ParameterError, match=r"G_b has shape \(6, 29\), expected \(6, 30\)"):
        tracker.solve(st.f0, R_f, st.G_b[:, :29])
    with pytest.raises(ParameterError, match="f_0 has non-finite values"):
        tracker.solve(np.full(30, np.nan), R_f, st.G_b)
    for kw, pattern in ((dict(cone=["inner"]), "^cone"), (dict(objective=None), "^objective"),
                        (dict(scale=0.0), "^scale"), (dict(scale=True), "^scale"), (dict(scale="1"), "^scale"),
                        (dict(contacts="feet"), "^contacts"), (dict(cone="inner", facets=2.0), "^facets")):
        with pytest.raises(ParameterError, match=pattern):
            ForceTracker(**({"contacts": contacts} | kw))


def test_the_barrier_bounds_its_iterations(trajectory):
    contacts, path = trajectory
    st, _ = path[0]
    fs, cons = forces.rigid_set(st), forces.constraints(contacts, st.n_c)
    for value in (0, -1, 1.5, True, "100", 10**12):
        with pytest.raises(ParameterError, match=r"^iters\b"):
            forces.barrier(fs, cons, "exact", iters=value)


@pytest.mark.parametrize("cone, objective", [("inner", "min_norm"), ("exact", "margin"), ("inner", "margin")])
def test_tracker_says_infeasible_as_optimize_does(trajectory, cone, objective):
    """Friction 0.01 and 400 N minimum normal force at every contact: no force balances TALOS."""
    contacts, path = trajectory
    st, R_f = path[0]
    hard = [HumanoidContact(c.frame, c.kind, c.offset, c.normal, mu=0.01, f_min=400.0, name=c.name) for c in contacts]
    got = ForceTracker(hard, objective, cone).solve(st.f0, R_f, st.G_b)
    want = forces.optimize(forces.compliant_set(st, R_f=R_f), hard, objective, cone)
    assert got.status == want.status == "infeasible"
    if objective == "margin":  # the best smallest margin is kept, and is the same
        assert got.value < 0 and abs(got.value - want.value) <= 1e-6 * abs(want.value)


def test_a_range_already_in_ker_g_b_is_kept_and_no_columns_keep_f_0():
    """Two point contacts squeezing along x: G_b's kernel holds the squeeze. An R_f whose range
    is the squeeze (G_b R_f of round-off) gives E one column (judged against G_b U_r itself, the
    round-off read as full rank and E was empty); an R_f of zeros leaves f_0, kept if it pushes and
    infeasible if it pulls, posture after posture (DAQP's update failed on the second)."""
    contacts = [HumanoidContact("a", normal=(1.0, 0.0, 0.0), f_min=0.1), HumanoidContact("b", normal=(-1.0, 0.0, 0.0),
                                                                                       f_min=0.1)]
    G_b = np.zeros((6, 6))
    G_b[:3, :3] = G_b[:3, 3:] = np.eye(3)
    G_b[3:, :3], G_b[3:, 3:] = [[0, 0, 0], [0, 0, 1], [0, -1, 0]], [[0, 0, 0], [0, 0, -1], [0, 1, 0]]  # at x = -1, +1
    squeeze = np.array([-2.0, 0, 0, 2.0, 0, 0])  # the robot pushing on both: lambda = -f along the normals
    R_f = np.outer(squeeze, [1.0, 0.5]) * (1 + 1e-17)
    assert np.abs(G_b @ R_f).max() < 1e-15
    tracker = ForceTracker(contacts, "min_norm", "inner")
    res = tracker.solve(squeeze, R_f, G_b)
    assert res.ok and res.z.shape == (1,) and np.allclose(res.f, 0.1 / 2 * squeeze)  # squeezed down to f_min
    zero = np.zeros((6, 2))
    for f_0, status in ((squeeze, "optimal"), (squeeze, "optimal"), (-squeeze, "infeasible"), (squeeze, "optimal")):
        res = tracker.solve(f_0, zero, G_b)
        assert res.status == status and (res.f is None if status == "infeasible" else np.array_equal(res.f, f_0))
    assert tracker.solve(squeeze, R_f, G_b).rebuilt
