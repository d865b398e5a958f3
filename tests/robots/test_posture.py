"""Posture kinematics in CasADi (robots.posture) against the numeric path (pinocchio, the
screws) on random postures, and their preload and geometric terms against central finite
differences of J^T f_0 (+ gravity) on the configuration manifold."""

import os

import numpy as np
import pinocchio as pin
import pytest

import fundamental as F
from fundamental.errors import FundamentalError, ModelError, ParameterError
from fundamental.robots import symbolic
from fundamental.robots.humanoid import Humanoid
from fundamental.robots.posture import grasp_blocks, humanoid_blocks


def rel(a, b):
    return np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300)


def random_grasp_inputs(pb, rng, spread):
    v = {"q": pb.reference["q"] + spread * rng.standard_normal(pb.reference["q"].size),
         "object": pb.reference["object"] + 0.02 * rng.standard_normal(pb.reference["object"].size),
         "f_0": pb.reference["f_0"] + rng.standard_normal(pb.reference["f_0"].size)}
    return v


@pytest.fixture(scope="module", params=["precision-grasp", "power-grasp", "allegro-sphere"])
def grasp(request):
    g = F.examples.load(request.param)
    return g, grasp_blocks(g)


@pytest.fixture(scope="module")
def talos():
    robot = Humanoid("talos")
    stance = robot.stance(robot.feet() + robot.hands())
    return stance, humanoid_blocks(stance)


def test_grasp_blocks_equal_the_numeric_path(grasp):
    g, pb = grasp
    rng = np.random.default_rng(0)
    for _ in range(4):
        v = random_grasp_inputs(pb, rng, 0.2)
        got, want = pb(**v), pb.numeric(**v)
        for b in pb.blocks:
            assert rel(got[b], want[b]) < 1e-10, (g.name, b, rel(got[b], want[b]))


def test_grasp_reference_posture_gives_the_grasps_own_parameters(grasp):
    g, pb = grasp
    got, want = pb(), g.parameters()
    for b in pb.blocks:
        assert rel(got[b], want[b]) < 1e-10, b


def test_grasp_preload_terms_equal_finite_differences(grasp):
    g, pb = grasp
    v = random_grasp_inputs(pb, np.random.default_rng(1), 0.2)
    got, gp, f, eps = pb(**v), pb.model_at(**v), v["f_0"], 1e-6
    tau = lambda q=None, u=None: gp.jacobian(q, u).T @ f
    Q = np.column_stack([(tau(q=v["q"] + eps * e) - tau(q=v["q"] - eps * e)) / (2 * eps) for e in np.eye(g.n_q)])
    n_u = 3 if g.planar else 6
    U = np.column_stack([(tau(u=eps * e) - tau(u=-eps * e)) / (2 * eps) for e in np.eye(n_u)])
    assert rel(got["Q"], Q) < 1e-6 and rel(got["U"], U) < 1e-6


def test_humanoid_blocks_equal_pinocchio(talos):
    stance, pb = talos
    rng = np.random.default_rng(2)
    for _ in range(3):
        base = pb.reference["base"] + np.concatenate([0.05 * rng.standard_normal(3), 0.05 * rng.standard_normal(4)])
        v = {"base": base, "q": pb.reference["q"] + 0.1 * rng.standard_normal(pb.reference["q"].size),
             "f_0": pb.reference["f_0"] + rng.standard_normal(stance.n_c)}
        got, want = pb(**v), pb.numeric(**v)
        for b in pb.blocks:
            assert rel(got[b], want[b]) < 1e-10, (b, rel(got[b], want[b]))


def test_a_vanishing_quaternion_is_refused(talos):
    _, pb = talos
    with pytest.raises(ParameterError, match=r"posture input base .*the quaternion \[0.0, 0.0, 0.0, 0.0\] is \(near\) zero"):
        pb(base=np.zeros(7))
    with pytest.raises(ParameterError, match="the quaternion"):
        pb.numeric(base=np.r_[0.0, 0.0, 1.0, 1e-9, 0.0, 0.0, 0.0])
    pb(base=np.r_[pb.reference["base"][:3], 2.0 * pb.reference["base"][3:]])  # not unit: normalized, as in C


def test_humanoid_geometric_terms_equal_finite_differences(talos):
    stance, pb = talos
    rng = np.random.default_rng(3)
    v = {"q": pb.reference["q"] + 0.1 * rng.standard_normal(pb.reference["q"].size)}
    got, st = pb(**v), pb.model_at(**v)
    dF = np.block([[got["U_b"], got["Q_b"]], [got["U"], got["Q"]]])
    model, q, eps = st.model, st.robot.q, 1e-6
    fd = np.column_stack([(st.static_force(pin.integrate(model, q, eps * e)) -
                           st.static_force(pin.integrate(model, q, -eps * e))) / (2 * eps) for e in np.eye(model.nv)])
    assert rel(dF, fd) < 1e-6


def test_posture_inputs_are_checked():
    pb = grasp_blocks(F.examples.load("precision-grasp"))
    with pytest.raises(ParameterError, match=r"posture input q .*expected 4 finite values, got shape \(3,\)"):
        pb(q=np.zeros(3))
    with pytest.raises(ParameterError, match="posture input f_0 .*non-finite"):
        pb(f_0=np.full(4, np.nan))
    with pytest.raises(ParameterError, match=r"unknown posture input\(s\) \['base'\]"):
        pb(base=np.zeros(7))
    with pytest.raises(ParameterError, match=r"evaluator inputs \['K_sigma'\] are neither posture inputs"):
        pb.evaluator_params(["q", "K_sigma"])
    columns = pb.evaluator_params(["q", "K_c"], q=np.arange(4.0))
    assert columns["q"].shape == (4, 1) and np.array_equal(columns["K_c"], pb.parameters["K_c"])


def test_unknown_frame_and_unreadable_urdf_are_named(tmp_path):
    with pytest.raises(ModelError, match=r"no frame 'link_3.0_tp'.*closest: \['link_3.0_tip'"):
        F.examples.allegro_sphere(tips=("link_3.0_tp", "link_7.0_tip"))
    bad = tmp_path / "r.urdf"
    bad.write_text('<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
                   '<child link="b"/></joint></robot>')
    with pytest.raises(ModelError, match="joint 'j' has no child link.*got 'b'"):
        symbolic.UrdfKinematics(bad, ["j"])
    bad.write_text("<robot name='r'><link name='a'>")
    with pytest.raises(ModelError, match="is not readable XML"):
        symbolic.UrdfKinematics(bad, [])
    os.mkfifo(tmp_path / "fifo.urdf")  # the parser would block on it: refused as not a regular file
    for path, pattern in ((tmp_path / "fifo.urdf", r"^urdf .*fifo.urdf: is a FIFO, not a file"),
                          (tmp_path / "none.urdf", r"^urdf .*none.urdf: no such file"), (3, r"^urdf: expected a path")):
        with pytest.raises(ModelError, match=pattern):
            symbolic.readable_urdf(path)


def test_urdf_defaults_are_filled_for_adam(tmp_path):
    """A joint without origin and axis is the URDF's identity and x axis: the pose at q turns
    about x, as pinocchio reads the same file."""
    path = tmp_path / "r.urdf"
    path.write_text('<robot name="r"><link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" '
                    'iyy="1" iyz="0" izz="1"/></inertial></link><link name="b"/><joint name="j" type="revolute">'
                    '<parent link="a"/><child link="b"/><limit effort="1" lower="-1" upper="1" velocity="1"/>'
                    '</joint></robot>')
    kin = symbolic.UrdfKinematics(path, ["j"])
    assert "joint j: axis" in kin.filled and "link a: inertial origin" in kin.filled
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([0.3]))
    assert rel(np.array(kin.pose("b", np.eye(4), [0.3])), data.oMf[model.getFrameId("b")].homogeneous) < 1e-12


def test_posture_blocks_refuses_other_models():
    with pytest.raises(FundamentalError, match="from a Grasp or a Stance"):
        F.posture_blocks("talos")


def test_surface_and_soft_finger_contacts_carry_their_moments():
    """Soles as 6-D surface contacts and soft-finger hands: the moment rows of J_c (the angular
    Jacobian) and their geometric terms, against pinocchio and finite differences."""
    robot = Humanoid("talos")
    stance = robot.stance(robot.feet("surface") + robot.hands(kind="soft_finger", torsion=0.01))
    pb = humanoid_blocks(stance)
    v = {"q": pb.reference["q"] + 0.1 * np.random.default_rng(8).standard_normal(robot.n_q)}
    got, want, st = pb(**v), pb.numeric(**v), pb.model_at(**v)
    for b in pb.blocks:
        assert rel(got[b], want[b]) < 1e-10, (b, rel(got[b], want[b]))
    model, q, eps = st.model, st.robot.q, 1e-6
    fd = np.column_stack([(st.static_force(pin.integrate(model, q, eps * e)) -
                           st.static_force(pin.integrate(model, q, -eps * e))) / (2 * eps) for e in np.eye(model.nv)])
    assert rel(np.block([[got["U_b"], got["Q_b"]], [got["U"], got["Q"]]]), fd) < 1e-6


@pytest.mark.filterwarnings("ignore:allegro-frictionless. G has rank")  # four normals cannot hold a sphere
@pytest.mark.parametrize("model", ["soft_finger", "complete", "frictionless"])
def test_grasp_contact_models_from_the_posture(model):
    """The Allegro grasp with every fingertip of another contact model: the selected rows of
    J (moments included) and their preload terms against the numeric path and differences."""
    g = F.examples.load("allegro-sphere")
    preload = {"soft_finger": (0.0, 0.0, 1.0, 0.0), "complete": (0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
               "frictionless": (1.0,)}[model]
    g = F.Grasp(None, [type(ct)(ct.chain, frame=ct.frame, model=model, stiffness=100.0, preload=preload)
                       for ct in g.contacts], object_position=g.object_position, joint_stiffness=1.0, hand=g.hand,
                name=f"allegro-{model}")
    pb = grasp_blocks(g)
    v = random_grasp_inputs(pb, np.random.default_rng(9), 0.2)
    got, want = pb(**v), pb.numeric(**v)
    for b in pb.blocks:
        assert rel(got[b], want[b]) < 1e-10, (model, b)
    gp, f, eps = pb.model_at(**v), v["f_0"], 1e-6
    tau = lambda q=None, u=None: gp.jacobian(q, u).T @ f
    U = np.column_stack([(tau(u=eps * e) - tau(u=-eps * e)) / (2 * eps) for e in np.eye(6)])
    Q = np.column_stack([(tau(q=v["q"] + eps * e) - tau(q=v["q"] - eps * e)) / (2 * eps) for e in np.eye(g.n_q)])
    assert rel(got["U"], U) < 1e-6 and rel(got["Q"], Q) < 1e-6


def test_synergy_grasp_keeps_its_synergies_as_inputs():
    """With two synergies the evaluator still takes S and K_sigma (the posture does not change
    them) and produces Sigma = 0 (a constant S); the sizes come from the kinematics."""
    from codegen import posture as composition

    g = F.examples.allegro_sphere(synergies="two")
    pb = grasp_blocks(g)
    cf = F.canonical_form(g.system())
    assert {"S", "K_sigma"} <= set(pb.parameters) and "Sigma" in pb.blocks
    assert composition.sizes_of(cf, pb, None) == {"n_c": 12, "n_q": 16, "n_s": 2}
    v = random_grasp_inputs(pb, np.random.default_rng(10), 0.2)
    got, want = pb(**v), pb.numeric(**v)
    for b in pb.blocks:
        assert np.abs(got[b] - want[b]).max() <= 1e-10 * max(1.0, np.abs(want[b]).max()), b


@pytest.mark.parametrize("name, synergies", [("precision-grasp", None), ("allegro-sphere", "two")])
def test_world_load_and_stiffness_terms_follow_the_posture(name, synergies):
    """W (from w_0 = -G f_0) and P_q, P_sigma (from the torques J^T f_0) as CasADi expressions of
    the posture equal the numeric path's (Grasp.parameters at that posture)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = F.examples.with_variable_stiffness(F.examples.load(name, **({"synergies": synergies} if synergies else {})))
        if synergies:
            g.variable_stiffness.synergies = np.ones((2, g.variable_stiffness.n_p))
        g.load = "world"
        g.__post_init__()
        pb = grasp_blocks(g)
        assert {"W", "P_q"} <= set(pb.blocks) and ("P_sigma" in pb.blocks) == bool(synergies)
        rng = np.random.default_rng(2)
        for _ in range(3):
            v = random_grasp_inputs(pb, rng, 0.1)
            got, want = pb(**v), pb.numeric(**v)
            for b in ("W", "P_q", "P_sigma"):
                if b in pb.blocks:
                    assert rel(got[b], want[b]) < 1e-10, (name, b)
