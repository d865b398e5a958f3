"""TALOS from URDF (docs/theory/flme.md): every number against something computed another way.

Geometric and gravity terms against central finite differences on the configuration manifold
(pinocchio.integrate), the Jacobians against finite differences of positions, equilibrium at
the reference against pinocchio's RNEA with external forces, canonical blocks against the
dense solve and the rigid closed form, and the ranks docs/theory/flme.md reports for TALOS.
"""

from functools import lru_cache

import numpy as np
import pinocchio as pin
import pytest
from oracles import assert_blocks_close

import fundamental as F
from fundamental.robots.humanoid import Humanoid
from fundamental.robots.humanoid import HumanoidContact as Contact


@lru_cache(maxsize=None)
def talos(tilted=False):
    h = Humanoid("talos")
    if tilted:  # a base that is neither level nor at the origin exercises the free flyer
        q = h.q.copy()
        q[:3] += [0.3, -0.2, 0.05]
        q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.05, -0.08, 0.6)).coeffs()
        q[7:] += 0.05 * np.sin(np.arange(h.n_q))
        h = Humanoid("talos", posture=q)
    return h


@lru_cache(maxsize=None)
def stance(case="feet+hands", tilted=False):
    h = talos(tilted)
    contacts = {"feet+hands": h.feet() + h.hands(),
                "surface+knee": h.feet("surface") + h.hands(kind="soft_finger", torsion=0.01) + h.knees()[:1]}[case]
    f0 = None
    if tilted:  # any forces will do for the derivative tests; equilibrium is not needed there
        n = sum(c.dim for c in contacts)
        f0 = np.random.default_rng(0).normal(scale=50, size=n)
    return h.stance(contacts, f0=f0)


def fd(fun, q, model, eps=1e-6):
    cols = []
    for k in range(model.nv):
        v = np.zeros(model.nv)
        v[k] = eps
        cols.append((fun(pin.integrate(model, q, v)) - fun(pin.integrate(model, q, -v))) / (2 * eps))
    return np.array(cols).T


@pytest.mark.parametrize("case", ["feet+hands", "surface+knee"])
@pytest.mark.parametrize("tilted", [False, True])
def test_geometric_and_gravity_terms_against_finite_differences(case, tilted):
    st = stance(case, tilted)
    ref = fd(st.static_force, st.robot.q, st.model)
    assert np.abs(st.dF - ref).max() < 1e-6 * np.abs(ref).max()
    # the blocks are where docs/theory/flme.md puts them
    assert np.array_equal(st.Q, st.dF[6:, 6:]) and np.array_equal(st.U_b, st.dF[:6, :6])


@pytest.mark.parametrize("tilted", [False, True])
def test_jacobians_against_finite_differences(tilted):
    st = stance("surface+knee", tilted)
    model, data = st.model, st.data

    def points(q):
        pin.framesForwardKinematics(model, data, q)
        return np.concatenate([data.oMf[f].translation for f in st.frames])

    def com(q):
        return pin.centerOfMass(model, data, q)

    rows = np.concatenate([np.arange(s.start, s.start + 3) for s in st.slices()])
    J_lin = np.hstack([st.G_b.T, st.J])[rows]
    ref = fd(points, st.robot.q, model)
    assert np.abs(J_lin - ref).max() < 1e-6
    assert np.abs(np.hstack([st.J_gb, st.J_g]) - fd(com, st.robot.q, model)).max() < 1e-6


@pytest.mark.parametrize("case", ["feet+hands", "surface+knee"])
def test_equilibrium_at_the_reference(case):
    st = stance(case)
    res = st.residuals()
    scale = st.robot.mass * 9.81
    assert res["base"] < 1e-12 * scale
    assert res["base (rnea)"] < 1e-12 * scale and res["joints (rnea)"] < 1e-12 * scale
    # and the forces push the robot up: total vertical reaction = weight
    lam = -st.f0.reshape(-1, 3) if case == "feet+hands" else None
    if lam is not None:
        assert np.isclose(lam[:, 2].sum(), scale, rtol=1e-9)


@pytest.mark.parametrize("joints, geometric", [("elastic", True), ("rigid", True), ("elastic", False)])
def test_canonical_blocks_at_talos_against_dense(joints, geometric):
    st = stance()
    sys = st.system(joints, geometric, True)
    p = st.params(joints, geometric, True)
    cf = F.canonical_form(sys)
    num, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], 1e-7)


def test_rigid_closed_form_at_talos():
    st = stance()
    p = st.params("rigid", False, False)
    R_f = F.numeric_canonical_form(st.system("rigid", False, False), p).map("f", "q")
    G, K, J = p["G_b"], p["K_c"], p["J"]
    ref = (np.eye(st.n_c) - K @ G.T @ np.linalg.solve(G @ K @ G.T, G)) @ K @ J
    assert np.abs(R_f - ref).max() < 1e-9 * np.abs(ref).max()


def test_talos_ranks_reported_in_math_md():
    """8 foot points and 2 hands: 30 components, ker G_b of dimension 24, 12 controllable
    internal-force directions (14 with gravity and geometric terms), forces + CoM rank 15."""
    from fundamental.studies.locomanipulation import controllability
    h = talos()
    row = controllability(h, {"feet + hands": h.feet() + h.hands()})[0]
    assert (row.n_c, row.internal) == (30, 24)
    assert np.linalg.matrix_rank(stance().G_b) == 6
    assert (row.rank_rigid, row.rank_geometric, row.rank_with_com) == (12, 14, 15)


def test_stances_share_the_robot_safely():
    """A later stance adds contact frames to the robot's model; an earlier one still works."""
    h = Humanoid("talos")
    a = h.stance(h.feet())
    b = h.stance(h.feet() + h.hands() + h.knees() + [h.torso()])
    assert a.residuals()["joints (rnea)"] < 1e-10 and b.residuals()["joints (rnea)"] < 1e-10
    assert np.array_equal(a.contact_jacobian(h.q)[:, :6].T, a.G_b)


def test_postures_given_three_ways():
    h = talos()
    assert np.array_equal(Humanoid("talos", posture=h.q[7:]).q, h.q)      # joints only: SRDF base pose
    assert np.array_equal(Humanoid("talos", posture="half_sitting").q, h.q)
    bent = h.q.copy()
    bent[7 + 3] += 0.2                                                        # left knee
    other = Humanoid("talos", posture=bent)
    assert not np.allclose(other.stance(other.feet()).points, stance().points[:8])


def test_bad_humanoid_input():
    h = talos()
    with pytest.raises(F.ModelError, match="no frame 'left_foot'.*closest"):
        h.stance([Contact("left_foot")])
    with pytest.raises(F.ParameterError, match="posture: expected 39 values .* or 32 joint values .* got 5"):
        Humanoid("talos", posture=np.zeros(5))
    with pytest.raises(F.ParameterError, match="not a reference configuration"):
        Humanoid("talos", posture="crouch")
    with pytest.raises(F.ParameterError, match="friction coefficient mu must be positive.*-0.1"):
        h.stance(h.feet(mu=-0.1))
    with pytest.raises(F.ParameterError, match="f_min = 5.0 > f_max = 1.0"):
        h.stance([Contact("left_sole_link", f_min=5.0, f_max=1.0)])
    with pytest.raises(F.ParameterError, match=r"f0: expected shape \(24,\), got \(3,\)"):
        h.stance(h.feet(), f0=np.zeros(3))
    with pytest.raises(F.ParameterError, match="joint_stiffness: expected a number, 32 values or a 32 x 32 matrix"):
        h.stance(h.feet(), joint_stiffness=np.ones(4))
    with pytest.raises(F.ModelError, match="unknown humanoid 'asimo'"):
        Humanoid("asimo")


@pytest.mark.parametrize("mu", [-1.0, 0.0, float("nan"), float("inf"), True, "0.5"])
def test_every_contact_entry_point_refuses_a_bad_mu(mu):
    """A contact is checked where it is made: feet() with mu = -1 returned contacts of mu = -1
    (only a stance refused them); every standard set, a hand-made contact and a replace() refuse."""
    import dataclasses

    h = talos()
    calls = [lambda: h.feet("corners", mu=mu), lambda: h.feet("surface", mu=mu), lambda: h.hands(mu=mu),
             lambda: h.knees(mu=mu), lambda: h.torso(mu=mu), lambda: Contact("left_sole_link", mu=mu),
             lambda: dataclasses.replace(h.feet()[0], mu=mu)]
    for call in calls:
        with pytest.raises(F.ParameterError, match=r"contact '.*': (friction coefficient )?mu must be"):
            call()
    assert all(c.mu == 0.7 for c in h.feet("corners", mu=0.7))  # a valid mu is taken as given


def test_a_failed_stance_leaves_the_robot_as_it_was():
    """A contact with a NaN offset is refused before the robot's model is touched, and a stance
    that fails later (no forces balance it) removes the frames it added: the next stance is the
    same as before."""
    h = Humanoid("talos")
    before = h.stance(h.feet() + h.hands())
    frames = len(h._contact_frames)
    with pytest.raises(F.ParameterError, match="offset"):
        h.stance(h.feet() + [Contact("gripper_left_base_link", offset=(np.nan, 0.0, 0.0))])
    with pytest.raises(F.ModelError, match="no contact forces balance"):
        h.stance([Contact("gripper_left_base_link", offset=(0.1, 0.0, 0.0))])
    assert len(h._contact_frames) == frames
    after = h.stance(h.feet() + h.hands())
    assert np.array_equal(after.dF, before.dF) and np.array_equal(after.f0, before.f0)


def test_humanoids_refuse_unknown_robots_files_contact_sets_and_keywords_by_name(tmp_path):
    """An unhashable robot name, a missing file, a contact set given as text, an unknown keyword
    of a standard contact set: each a FundamentalError naming it, not a TypeError or KeyError."""
    for robot in ("asimo", ["talos"], 3):
        with pytest.raises(F.ModelError, match=r"^robot: unknown humanoid .*; known: \['talos'"):
            Humanoid(robot)
    for kw, pattern in ((dict(urdf="/nonexistent.urdf"), r"^urdf /nonexistent.urdf: .*does not load"),
                        (dict(urdf=tmp_path), r"^urdf .*: is a folder"), (dict(urdf=3), r"^urdf: expected a path")):
        with pytest.raises(F.ModelError, match=pattern):
            Humanoid(**kw)
    h = talos()
    for names in ("feet", None, [["feet"]], [3], [], ["wings"]):
        with pytest.raises(F.ModelError, match=r"^contacts: "):
            h.contact_set(names)
    for call, name in ((lambda: h.feet(mu=0.5, grip=1), "feet"), (lambda: h.feet("corners", offset=(0, 0, 0)), "feet"),
                       (lambda: h.hands(kind_="point"), "hands"), (lambda: h.knees(normal_=(1, 0, 0)), "knees"),
                       (lambda: h.torso(size=1), "torso")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\(\): keyword: unknown"):
            call()
    with pytest.raises(F.ModelError, match=r"^feet model must be"):
        h.feet("toes")
    for value in ([True, 0.0, 1.0], [1 + 2j, 0, 1], ["0", 0, 1]):
        with pytest.raises(F.ParameterError, match=r"normal"):
            h.stance([Contact(h.info["feet"][0], normal=value)])
