"""Grasp descriptions to FGE parameters: G, J against hand-derived values, Q and U against
finite differences of J(q, u)^T f, and the canonical form on the thesis precision grasp."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracles import assert_blocks_close, closed_forms_no_preload
from scipy.linalg import expm

import fundamental as F
from fundamental import examples
from fundamental.robots import kinematics
from fundamental.robots.contact_models import selection
from fundamental.robots.hands import Chain, Grasp, Joint
from fundamental.robots.hands import GraspContact as Contact

L, theta = 1.0, np.pi / 3


def test_precision_grasp_grasp_matrix_and_jacobian_by_hand():
    g = examples.load("precision-grasp")
    p = g.parameters()
    assert np.allclose(p["G"], [[1, 0, 1, 0], [0, 1, 0, 1], [0, -1, 0, 1]])  # u about the circle centre
    n = 2 * (1 + L * np.cos(theta))
    p1 = np.array([L * np.cos(theta), L + L * np.sin(theta)])
    p2 = np.array([n - L * np.cos(theta), L + L * np.sin(theta)])

    def column(point, joint):  # velocity of a point turning about a z axis through joint
        r = point - joint
        return np.array([-r[1], r[0]])
    J = np.zeros((4, 4))
    J[0:2, 0], J[0:2, 1] = column(p1, np.array([0, 0])), column(p1, np.array([0, L]))
    J[2:4, 2], J[2:4, 3] = column(p2, np.array([n, 0])), column(p2, np.array([n, L]))
    assert np.allclose(p["J"], J)
    assert np.allclose(p["K_c"], 10 * np.eye(4)) and np.allclose(p["K_q"], 10 * np.eye(4))


def test_precision_grasp_compliance_without_preload_is_the_closed_form():
    g = examples.load("precision-grasp", preload=None)
    p = g.parameters()
    cf = F.canonical_form(g.system())
    C_g = cf.evaluate(p).named("grasp_compliance")
    assert np.allclose(C_g, closed_forms_no_preload("elastic", p)[0])
    G, J = p["G"], p["J"]
    K = np.linalg.inv(np.linalg.inv(p["K_c"]) + J @ np.linalg.inv(p["K_q"]) @ J.T)
    assert np.allclose(C_g, np.linalg.inv(G @ K @ G.T))


@pytest.mark.parametrize("synergies", [None, np.eye(4), np.array([[1.0, 0], [0, 1], [1, 0], [0, 1]])])
def test_examples_canonical_form_against_dense(synergies):
    g = examples.load("precision-grasp", synergies=synergies)
    p = g.parameters()
    sys = g.system()
    num, ref = F.canonical_form(sys).evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], 1e-9)
    assert np.linalg.norm(p["G"] @ num.named("controllable_internal_forces")) < 1e-9


def random_rotation(rng):
    return expm(kinematics.hat3(rng.standard_normal(3)))


def random_grasp(rng, planar: bool) -> Grasp:
    chains, contacts = [], []
    models = ["frictionless", "hard_finger", "complete"] + ([] if planar else ["soft_finger"])
    for c in range(2):
        joints = []
        for _ in range(3):
            if rng.random() < 0.7:
                axis = (0, 0, 1) if planar else tuple(rng.standard_normal(3))
                point = tuple(rng.standard_normal(2 if planar else 3))
                joints.append(Joint("revolute", axis, point))
            else:
                axis = tuple(rng.standard_normal(2)) + (0,) if planar else tuple(rng.standard_normal(3))
                joints.append(Joint("prismatic", axis))
        chains.append(Chain(f"c{c}", joints, q_ref=rng.standard_normal(3) * 0.5))
    for i in range(3):
        model = models[rng.integers(len(models))]
        c = selection(model, planar).shape[1]
        frame = rng.uniform(-3, 3) if planar else random_rotation(rng)
        contacts.append(Contact(f"c{i % 2}", int(rng.integers(3)), tuple(rng.standard_normal(2 if planar else 3)),
                                frame, model, 1.0, tuple(rng.standard_normal(c))))
    obj_frame = rng.uniform(-3, 3) if planar else random_rotation(rng)
    return Grasp(chains, contacts, object_position=tuple(rng.standard_normal(2 if planar else 3)),
                 object_frame=obj_frame, planar=planar, joint_stiffness=1.0)


@pytest.mark.parametrize("planar", [True, False])
@given(seed=st.integers(0, 10_000))
def test_preload_terms_against_finite_differences(planar, seed):
    """Q = d(J^T f)/dq and U = d(J^T f)/du at fixed f: the screw formulas against central
    differences of the kinematics J(q, u) (object moved by exp of the body twist u)."""
    g = random_grasp(np.random.default_rng(seed), planar)
    f = g.preload_forces()
    Q, U = g.preload_terms()
    q0, n_w, h = g.q_ref, (3 if planar else 6), 1e-6
    Q_fd = np.column_stack([(g.jacobian(q0 + h * e, None).T @ f - g.jacobian(q0 - h * e, None).T @ f) / (2 * h)
                            for e in np.eye(g.n_q)])
    U_fd = np.column_stack([(g.jacobian(q0, h * e).T @ f - g.jacobian(q0, -h * e).T @ f) / (2 * h)
                            for e in np.eye(n_w)])
    scale = 1 + np.abs(Q_fd).max() + np.abs(U_fd).max()
    assert np.abs(Q - Q_fd).max() < 1e-6 * scale
    assert np.abs(U - U_fd).max() < 1e-6 * scale


@pytest.mark.parametrize("planar", [True, False])
@given(seed=st.integers(0, 10_000))
def test_grasp_matrix_is_the_dual_of_object_motion(planar, seed):
    """G^T u is the motion of the object contact frames in their constrained directions when
    the object moves by the body twist u: a finite difference of the contact frames' poses."""
    g = random_grasp(np.random.default_rng(seed), planar)
    G = g.grasp_matrix()
    n_w, h = (3 if planar else 6), 1e-6
    for e in np.eye(n_w):
        plus, minus = g._object_contact_frames(h * e), g._object_contact_frames(-h * e)
        motion = []
        for B, gp, gm, g0 in zip(g.B, plus, minus, g._object_contact_frames(), strict=True):
            # body twist of each contact frame: (g0^{-1} (g(+h) - g(-h)) / 2h)^vee
            d = kinematics.inverse(g0) @ (gp - gm) / (2 * h)
            twist = np.concatenate([d[:3, 3], [d[2, 1], d[0, 2], d[1, 0]]])
            motion.append(B.T @ twist)
        assert np.allclose(G.T @ e, np.concatenate(motion), atol=1e-6)


def test_bad_grasp_descriptions():
    with pytest.raises(F.ModelError, match=r"no chain named 'thumb'"):
        Grasp([Chain("a", [Joint("revolute")])], [Contact("thumb", 0, (0, 0, 0))])
    with pytest.raises(F.ModelError, match=r"chain a has links 0..0, got link 3"):
        Grasp([Chain("a", [Joint("revolute")])], [Contact("a", 3, (0, 0, 0))])
    with pytest.raises(F.ParameterError, match=r"synergies \(the synergy matrix S\): expected shape \(1, n_s\)"):
        Grasp([Chain("a", [Joint("revolute")])], [Contact("a", 0, (0, 0, 0))], synergies=np.ones((2, 1)))
    with pytest.raises(F.ParameterError, match=r"q_ref needs 1 finite values"):
        Chain("a", [Joint("revolute")], q_ref=[np.nan])
    g = Grasp([Chain("a", [Joint("revolute")])], [Contact("a", 0, (0, 0, 0), preload=(1, 2))])
    with pytest.raises(F.ParameterError, match=r"contact 0: preload needs 3 finite values \(hard_finger\)"):
        g.parameters()
    with pytest.raises(F.ModelError, match=r"contact model 'soft_finger' is not one of"):
        Grasp([Chain("a", [Joint("revolute")])], [Contact("a", 0, (0, 0), model="soft_finger")], planar=True)


def test_rank_loss_warns_naming_the_contacts():
    # a single contact cannot hold a planar object: G has rank 2 < 3
    g = Grasp([Chain("a", [Joint("revolute", (0, 0, 1), (0, 0))])], [Contact("a", 0, (1, 0), 0.0)],
              planar=True, joint_stiffness=1.0)
    with pytest.warns(UserWarning, match=r"G has rank 2 < 3: the contacts \['0 \(a link 0\)'\]"):
        g.parameters()
    # a stretched two-link finger is singular: J has rank 1 < 2
    g = Grasp([Chain("a", [Joint("revolute", (0, 0, 1), (0, 0)), Joint("revolute", (0, 0, 1), (1, 0))])],
              [Contact("a", 1, (2, 0), 0.0), Contact("a", 1, (2, 0), 0.0)], planar=True, joint_stiffness=1.0)
    with pytest.warns(UserWarning) as record:
        g.parameters()
    messages = " ".join(str(w.message) for w in record)
    assert "J has rank 1 < 2 (a singular hand configuration); contacts involved" in messages
    assert "G has rank 2 < 3" in messages  # two contacts at one point hold no moment either


def test_examples_do_not_warn(recwarn):
    for name in examples.EXAMPLES:
        examples.load(name).parameters()
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]


def test_sigma_against_finite_differences_of_a_configuration_dependent_synergy():
    """Sigma = d(S(sigma)^T tau)/dsigma at the reference torques tau = J^T f."""
    g0 = examples.load("precision-grasp")

    def S_of(sigma):  # a synergy matrix that bends with sigma
        return examples.TWO_SYNERGIES + np.array([[np.sin(sigma[0]), 0.2 * sigma[1]], [0.3 * sigma[0] ** 2, 0],
                                                   [0, np.cos(sigma[1]) - 1], [sigma[0] * sigma[1], 0]])
    h = 1e-6
    dS = np.array([(S_of(h * e) - S_of(-h * e)) / (2 * h) for e in np.eye(2)])  # the user's derivative
    g = examples.precision_grasp(synergies=S_of(np.zeros(2)))
    g.synergy_derivative = dS
    p = g.parameters()
    tau = p["J"].T @ g.preload_forces()
    fd = np.column_stack([(S_of(h * e).T @ tau - S_of(-h * e).T @ tau) / (2 * h) for e in np.eye(2)])
    assert np.allclose(p["Sigma"], fd, atol=1e-8) and np.abs(p["Sigma"]).max() > 0.1
    assert np.allclose(g0.parameters()["G"], p["G"])
    g.synergy_derivative = np.zeros((2, 4, 3))
    with pytest.raises(F.ParameterError, match=r"synergy_derivative: expected 2 finite matrices"):
        g.parameters()


def test_palm_contact_and_an_inadmissible_grasp():
    """A contact on the palm has a zero Jacobian block; a grasp that cannot hold the object
    warns, and its canonical form names the singular pivot."""
    from fundamental.robots.hands import PALM

    g = Grasp([Chain("a", [Joint("revolute", (0, 0, 1), (0, 0)), Joint("revolute", (0, 0, 1), (0, 1))])],
              [Contact("a", 1, (1, 1), 0.0), Contact(PALM, None, (0.5, 0.5), 0.0)],
              planar=True, joint_stiffness=1.0)
    p = g.parameters()
    assert np.allclose(p["J"][2:], 0) and np.abs(p["J"][:2]).max() > 0
    one = Grasp([Chain("a", [Joint("revolute", (0, 0, 1), (0, 0))])], [Contact("a", 0, (1, 0), 0.0)],
                planar=True, joint_stiffness=1.0)
    with pytest.warns(UserWarning, match="G has rank 2 < 3"):
        p = one.parameters()
    with pytest.raises(F.SingularPivot, match=r"C_u := .* is singular on these numbers: numeric rank 2 of 3"):
        F.canonical_form(one.system()).evaluate(p)


HOSTILE = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], -1, 10**12]
ONE = [Chain("a", [Joint("revolute")])]
AT = dict(chains=ONE, contacts=[Contact("a", 0, (0.0, 0.0, 0.0))])


@pytest.mark.parametrize("make, name, values", [
    (lambda v: Joint("revolute", axis=v), "joint axis", [v for v in HOSTILE if v is not None] + [(0.0, 0.0, 0.0),
                                                                                                (True, 0.0, 1.0)]),
    (lambda v: Joint("revolute", point=v), "joint point", [v for v in HOSTILE if v is not None] + [(1e308, 0, 0)]),
    (lambda v: Joint(v), "joint kind", [None, True, "hinge", 3]),
    (lambda v: Chain(v, [Joint("revolute")]), "chain name", [None, "", 3, True]),
    (lambda v: Chain("a", v), "joints of chain a", [None, "R", [1], 3]),
    (lambda v: Chain("a", [Joint("revolute")], q_ref=v), "q_ref of chain a",
     [float("nan"), True, 1 + 2j, "3", [], [True], ["0"], [0.0, 0.0]]),
    (lambda v: Chain("a", [Joint("revolute")], parent=v), "parent of chain a", [True, "b", ("b",), ("b", -1),
                                                                                 ("b", 1.5), (3, 0)]),
    (lambda v: Chain("a", [Joint("revolute")], points=v), "points of chain a", [True, "3", [(0, 0, 0)],
                                                                                [(0, 0, 0), (0, True, 0)]]),
    (lambda v: Contact("a", link=v), "link of contact", [True, -1, 1.0, "0"]),
    (lambda v: Contact("a", position=v), "position of contact", [True, "3", [True, 0.0, 0.0], [1 + 2j, 0, 0]]),
    (lambda v: Contact("a", preload=v), "preload of contact", [True, "3", [True, 0.0, 0.0], [1 + 2j, 0, 0]]),
])
def test_hand_parts_refuse_hostile_fields_by_name(make, name, values):
    """Joints, chains and contacts check their fields when they are made: booleans, complex
    numbers and text are refused, not converted."""
    for value in values:
        with pytest.raises(F.FundamentalError, match=rf"^{name}\b"):
            make(value)


@pytest.mark.parametrize("field, name, values", [
    ("object_position", "object_position", [float("nan"), True, "3", [True, 0, 0], [0.0, np.inf, 0.0], [0.0, 0.0]]),
    ("object_frame", "object_frame", [True, "3", 1 + 2j, float("nan"), np.ones((3, 3)), np.diag([1.0, 1.0, -1.0])]),
    ("synergies", "synergies", [True, "3", [[True]], [[1 + 2j]], np.zeros((1, 0)), [[np.nan]]]),
    ("tendon_routing", "tendon_routing", [True, "3", [[True]], np.ones((1, 2))]),
    ("planar", "planar", [None, 1, "yes"]), ("name", "name", [None, "", 3]),
    ("contacts", "contacts", [None, "a", [("a", 0)]]), ("hand", "hand", ["allegro", 3]),
    ("joint_stiffness", "grasp: joint_stiffness", [True, "3", -1.0, [[1.0, 1.0]]]),
    ("variable_stiffness", "variable_stiffness", [{"joints": 1.0}, "vsa", 3]),
])
def test_grasp_refuses_hostile_fields_by_name(field, name, values):
    for value in values:
        with pytest.raises(F.FundamentalError, match=rf"^{name}\b"):
            Grasp(**(AT | {field: value}))


def test_grasp_queries_refuse_hostile_postures_and_twists():
    g = Grasp(**AT, joint_stiffness=1.0)
    for value in [float("nan"), True, "3", [], [True], [np.nan], [0.0, 0.0]]:
        with pytest.raises(F.ParameterError, match=r"^q\b"):
            g.jacobian(value)
        with pytest.raises(F.ParameterError, match=r"^u\b"):
            g.jacobian(None, value)
        with pytest.raises(F.ParameterError, match=r"^q\b"):
            g.hand.at(value)
    for value in [float("nan"), True, "3", None, 1e308]:
        with pytest.raises(F.ParameterError, match=r"^squeeze\b"):
            g.squeeze(value)
    with pytest.raises(F.ModelError, match=r"^contact model \[1\] is not one of"):
        Grasp(**(AT | {"contacts": [Contact("a", 0, (0.0, 0.0, 0.0), model=[1])]}))


def test_screws_and_frames_refuse_degenerate_directions():
    """A zero axis or normal gave a NaN screw or frame (a division by its zero norm); now refused."""
    assert np.allclose(kinematics.revolute([0, 0, 2.0], [1.0, 0, 0]), [0, -1, 0, 0, 0, 1])  # -w x p, w
    for value in ([0.0, 0.0, 0.0], [True, 0.0, 1.0], "z", [0.0, 0.0, np.nan], [0.0, 1.0], None):
        for call in (lambda v: kinematics.revolute(v, [0.0, 0.0, 0.0]), kinematics.prismatic):
            with pytest.raises(F.ParameterError, match=r"^axis\b"):
                call(value)
        with pytest.raises(F.ParameterError, match=r"^n\b"):
            kinematics.frame_with_z(value)
    with pytest.raises(F.ParameterError, match=r"^point\b"):
        kinematics.revolute([0, 0, 1.0], [0.0, True, 0.0])
