"""URDF hands through pinocchio: the same parameters as screws, finite differences of the
preload terms, and bad input."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import fundamental as F
from fundamental import examples
from fundamental.robots.hands import Grasp
from fundamental.robots.hands import GraspContact as Contact
from fundamental.robots.urdf import UrdfHand

pin = pytest.importorskip("pinocchio")


def planar_two_finger_urdf(L=1.0, R=1.0, theta=np.pi / 3) -> str:
    """The precision-grasp hand written as a URDF (joints about z, fingertip frames)."""
    n = 2 * (R + L * np.cos(theta))
    c, s = L * np.cos(theta), L * np.sin(theta)

    def link(name):
        return (f'<link name="{name}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" '
                f'iyz="0" izz="1"/></inertial></link>')

    def joint(name, kind, parent, child, xyz):
        axis = '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>' if kind == "revolute" else ""
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz[0]} {xyz[1]} 0"/>{axis}</joint>')
    parts = [link("palm")]
    for f, (base, tip) in enumerate((((0.0, 0.0), (c, s)), ((n, 0.0), (-c, s))), start=1):
        parts += [link(f"f{f}l1"), link(f"f{f}l2"), link(f"f{f}tip"),
                  joint(f"f{f}j1", "revolute", "palm", f"f{f}l1", base),
                  joint(f"f{f}j2", "revolute", f"f{f}l1", f"f{f}l2", (0.0, L)),
                  joint(f"f{f}t", "fixed", f"f{f}l2", f"f{f}tip", tip)]
    return '<robot name="two_finger">' + "".join(parts) + "</robot>"


def urdf_precision_grasp(preload=((1.0, 1.0), (-1.0, 1.0))):
    hand = UrdfHand(xml=planar_two_finger_urdf())
    screws = examples.load("precision-grasp")
    contacts = [Contact("f1tip", frame=0.0, model="hard_finger", stiffness=10.0, preload=preload[0]),
                Contact("f2tip", frame=0.0, model="hard_finger", stiffness=10.0, preload=preload[1])]
    return Grasp(None, contacts, object_position=screws.object_position, planar=True, joint_stiffness=10.0,
                 hand=hand), screws


def test_urdf_and_screw_descriptions_give_the_same_parameters():
    g, screws = urdf_precision_grasp()
    a, b = g.parameters(), screws.parameters()
    assert set(a) == set(b)
    for k in a:
        assert np.allclose(a[k], b[k], atol=1e-12), k


def test_urdf_preload_terms_against_finite_differences():
    """Allegro hand, random posture, contacts on fingertips and an inner phalanx."""
    rng = np.random.default_rng(0)
    hand = UrdfHand(robot="allegro_right_hand", q_ref=rng.uniform(0.1, 0.6, 16))
    names = ["link_3.0_tip", "link_7.0_tip", "link_1.0", "link_15.0_tip"]
    frames = Rotation.random(4, random_state=1).as_matrix()
    contacts = [Contact(n, model=m, stiffness=1.0, preload=tuple(rng.standard_normal(c)), frame=R)
                for n, m, c, R in zip(names, ["hard_finger", "soft_finger", "complete", "frictionless"], [3, 4, 6, 1],
                                      frames, strict=True)]
    g = Grasp(None, contacts, object_position=(0.0, 0.0, 0.15), joint_stiffness=1.0, hand=hand)
    f = g.preload_forces()
    Q, U = g.preload_terms()
    q0, h = g.q_ref, 1e-6
    Q_fd = np.column_stack([(g.jacobian(q0 + h * e).T @ f - g.jacobian(q0 - h * e).T @ f) / (2 * h)
                            for e in np.eye(16)])
    U_fd = np.column_stack([(g.jacobian(q0, h * e).T @ f - g.jacobian(q0, -h * e).T @ f) / (2 * h)
                            for e in np.eye(6)])
    scale = 1 + np.abs(Q_fd).max() + np.abs(U_fd).max()
    assert np.abs(Q - Q_fd).max() < 1e-6 * scale
    assert np.abs(U - U_fd).max() < 1e-6 * scale


def test_urdf_bad_input():
    with pytest.raises(F.ModelError, match=r"does not load"):
        UrdfHand(xml="<robot name='x'><link name='a'/><joint name='j' type='revolute'></joint></robot>")
    with pytest.raises(F.ModelError, match=r"unknown robot 'shadow_hand'"):
        UrdfHand(robot="shadow_hand")
    with pytest.raises(F.ParameterError, match=r"^q_ref: expected shape \(16,\), got \(15,\)"):
        UrdfHand(robot="allegro_right_hand", q_ref=np.zeros(15))
    with pytest.raises(F.ParameterError, match=r"^q_ref: non-finite"):
        UrdfHand(robot="allegro_right_hand", q_ref=np.full(16, np.nan))
    with pytest.raises(F.ModelError, match=r"joint 'f1j2' has a zero axis"):  # urdfdom takes "0 0 0"
        UrdfHand(xml=planar_two_finger_urdf().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 2)
                 .replace('<axis xyz="0 0 0"/>', '<axis xyz="0 0 1"/>', 1))
    hand = UrdfHand(robot="allegro_right_hand")
    with pytest.raises(F.ModelError, match=r"no frame 'link_3.0_tipp' in this robot; closest: \['link_3.0_tip'"):
        Grasp(None, [Contact("link_3.0_tipp")], hand=hand)


@pytest.mark.parametrize("kw, error, pattern", [
    (dict(robot="shadow_hand"), F.ModelError, r"^robot: unknown robot 'shadow_hand'; known: \['allegro_left_hand'"),
    (dict(robot=3), F.ModelError, r"^robot: unknown robot 3; known"),
    (dict(robot=["allegro_right_hand"]), F.ModelError, r"^robot: unknown"),
    (dict(), F.ModelError, r"^urdf, xml, robot: give exactly one source"),
    (dict(robot="allegro_right_hand", xml="<robot/>"), F.ModelError, r"^urdf, xml, robot: give exactly one"),
    (dict(xml=3), F.ParameterError, r"^xml: expected text"), (dict(xml=""), F.ParameterError, r"^xml: empty"),
    (dict(urdf="/nonexistent.urdf"), F.ModelError, r"^urdf /nonexistent.urdf: .*does not load"),
    (dict(urdf=3), F.ModelError, r"^urdf: expected a path"), (dict(urdf="/"), F.ModelError, r"^urdf /: is a folder"),
])
def test_urdf_hands_refuse_unknown_robots_and_sources_by_name(kw, error, pattern):
    with pytest.raises(error, match=pattern):
        UrdfHand(**kw)


HOSTILE_Q = [np.full(16, np.nan), np.full(16, np.inf), True, 1 + 2j, "3", [], np.zeros(15), np.zeros((16, 1)),
             [True] + [0.0] * 15, [1 + 2j] + [0.0] * 15, ["0"] * 16, [1e200] + [0.0] * 15, [0.0] * 15 + [-1e101]]


def test_urdf_postures_and_frames_are_refused_by_name():
    """Postures (q_ref, q) are 16 finite reals of at most MAX_MAGNITUDE; an unknown link or frame name, or one that is not
    text, is a ModelError listing the known frames, never pinocchio's own error."""
    hand = UrdfHand(robot="allegro_right_hand")
    for value in HOSTILE_Q:
        with pytest.raises(F.ParameterError, match=r"^q_ref\b"):
            UrdfHand(robot="allegro_right_hand", q_ref=value)
        with pytest.raises(F.ParameterError, match=r"^q_ref\b"):
            hand.at(value)
        with pytest.raises(F.ParameterError, match=r"^q\b"):
            hand.support(value, Contact("link_3.0_tip"))
        with pytest.raises(F.ParameterError, match=r"^q\b"):
            hand.link_pose(Contact("link_3.0_tip"), value)
    for name in ("link_99_tip", "", None, 3, ["link_3.0_tip"]):
        with pytest.raises(F.ModelError, match=r"^no frame .*; known: \[.*'link_3.0_tip'"):
            hand.frame_pose(name)
        error, pattern = (F.ModelError, "^no frame") if isinstance(name, str) and name else \
            (F.ParameterError, "^contact chain: (empty|expected text)")  # refused when the contact is made
        with pytest.raises(error, match=pattern):
            Grasp(None, [Contact(name)], hand=hand)


def one_joint_urdf(kind, a=0.3, b=-0.2, tip=0.5) -> str:
    """A gripper of one joint about z (revolute or prismatic) at (a, b, 0.1), its tip frame ``tip`` along x."""
    return (f'<robot name="r"><link name="palm"/><link name="l1"/><link name="tip"/>'
            f'<joint name="j0" type="{kind}"><parent link="palm"/><child link="l1"/><origin xyz="{a} {b} 0.1"/>'
            f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            f'<joint name="t" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="{tip} 0 0"/></joint>'
            f'</robot>')


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_a_one_joint_urdf_hand(kind):
    """A one-joint gripper is a hand (n_q = 1): pinocchio hands its 6 x 1 Jacobian back as a 1-D array,
    which raised IndexError. By hand, at q = 0.4: the revolute joint's WORLD twist at the palm origin is
    (-w x r, w) = (b, -a, 0, 0, 0, 1) with r its origin, the tip at r + Rz(q) (0.5, 0, 0); the
    prismatic one's (0, 0, 1, 0, 0, 0), the tip at r + (0.5, 0, q)."""
    hand, q, (a, b) = UrdfHand(xml=one_joint_urdf(kind)), np.array([0.4]), (0.3, -0.2)
    assert hand.n_q == 1 and hand.joint_names == ["j0"]
    idx, J = hand.support(q, Contact("tip"))
    twist, tip = ((b, -a, 0, 0, 0, 1), (a + 0.5 * np.cos(0.4), b + 0.5 * np.sin(0.4), 0.1)) if kind == "revolute" \
        else ((0, 0, 1, 0, 0, 0), (a + 0.5, b, 0.5))
    assert idx.tolist() == [0] and np.allclose(J[:, 0], twist, atol=1e-15)
    assert np.allclose(hand.link_pose(Contact("tip"), q)[:3, 3], tip, atol=1e-15)


def test_a_joint_origin_past_the_length_cap_is_refused_by_name():
    """A joint origin of 1e200 m loaded; every kinematic product then squares it past double precision."""
    from fundamental.errors import ModelError
    from fundamental.robots.urdf import UrdfHand

    xml = ('<robot name="r"><link name="base"/><link name="l1"/><joint name="j1" type="revolute"><parent link="base"/>'
           '<child link="l1"/><origin xyz="1e200 0 0"/><axis xyz="0 0 1"/>'
           '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    with pytest.raises(ModelError, match=r"'j1': its origin \[1e\+200, 0.0, 0.0\] .* beyond 1e\+100 m"):
        UrdfHand(xml=xml)
    assert UrdfHand(xml=xml.replace("1e200", "0.05")).n_q == 1
