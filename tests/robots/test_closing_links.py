"""Closing the whole hand on its links (robots.closing, contacts="links"; robots.link_geometry): a
planar two-link finger wrapping a circle against the angles derived by hand; link distances
against coal's own and against the sphere-capsule closed form; the speed bound against finite
differences; the Allegro hand's power grasp of a cylinder and the ranks its contacts imply; the
palm; hostile inputs."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.core.tolerance import numeric_rank
from fundamental.errors import ModelError, ParameterError
from fundamental.robots import link_geometry
from fundamental.robots.closing import close
from fundamental.robots.hands import Chain, ChainSet, revolute
from fundamental.robots.objects import Box, Cylinder, Sphere
from fundamental.robots.urdf import UrdfHand
from fundamental.studies.examples import ALLEGRO_TIPS, allegro_closing_direction

L1, L2, CX, CY, RC, RL = 2.0, 2.0, 1.5, 1.2, 0.8, 0.1


def two_link_finger():
    """One planar finger, joints at (0, 0) and (0, L1), pointing up at q = 0."""
    return ChainSet([Chain("f", [revolute((0.0, 0.0)), revolute((0.0, L1))],
                           points=((0.0, 0.0, 0.0), (0.0, L1, 0.0), (0.0, L1 + L2, 0.0)))], planar=True)


def u(theta):
    """The finger's direction turned clockwise by theta from +y (towards the circle)."""
    return np.array([np.sin(theta), np.cos(theta), 0.0])


def test_a_two_link_finger_wraps_a_circle_with_both_phalanges():
    """By hand. Capsules of radius r about the links touch the circle of radius R about C = (cx, cy)
    when their axes are tangent to the circle of radius R_e = R + r. Both joints turn clockwise at
    the same rate (direction (-1, -1)), so link 1 is at angle s and link 2 at 2 s from +y.

    Link 1 (through the origin, along u(theta) = (sin theta, cos theta)) is tangent when
    |C x u| = cx cos(theta) - cy sin(theta) = R_e, that is rho cos(theta + phi) = R_e with
    rho = |C|, phi = atan2(cy, cx): theta_1 = acos(R_e / rho) - phi (0.408 rad here), at the
    foot F_1 = (C . u) u. Link 2 is then still clear (its distance, 0.947 > R_e at theta_1), so
    joint 1 stops there and joint 2 goes on from the joint J = L1 u(theta_1).

    From J there are two tangents to the circle of radius R_e, symmetric about the line J -> C at
    beta = asin(R_e / |C - J|) either side of it; link 1's (backwards, towards the origin) is one,
    so link 2 touches along the other: its direction's polar angle is psi + beta with
    psi = atan2(C_y - J_y, C_x - J_x), and its angle from +y, theta_1 + theta_2 = pi/2 - psi - beta.
    It touches at F_2 = J + l u, l = sqrt(|C - J|^2 - R_e^2) from J (the same tangent length as
    on link 1, L1 - C . u(theta_1)). Joint 2 turns at the rate of s: it stops at s = theta_2.
    The contacts are on the circle, C + R (F - C) / R_e, with outward normals (F - C) / R_e; both
    are phalanges (neither at the finger's tip)."""
    C = np.array([CX, CY, 0.0])
    Re = RC + RL
    theta1 = np.arccos(Re / np.hypot(CX, CY)) - np.arctan2(CY, CX)
    F1 = (C @ u(theta1)) * u(theta1)
    J = L1 * u(theta1)
    psi = np.arctan2(C[1] - J[1], C[0] - J[0])
    beta = np.arcsin(Re / np.linalg.norm(C - J))
    alpha = np.pi / 2 - psi - beta
    theta2 = alpha - theta1
    F2 = J + np.sqrt(np.linalg.norm(C - J) ** 2 - Re ** 2) * u(alpha)

    closure = close(two_link_finger(), Sphere(pose=[CX, CY, 0.0], radius=RC), [-1.0, -1.0], link_radius=RL)
    assert [(c.link, c.kind) for c in closure.contacts] == [(0, "phalanx"), (1, "phalanx")]
    assert closure.converged and not closure.missed
    assert np.allclose([c.s for c in closure.contacts], [theta1, theta2], atol=1e-7)
    assert np.allclose(closure.q, [-theta1, -theta2], atol=1e-7)
    for c, F_ in zip(closure.contacts, (F1, F2), strict=True):
        assert np.allclose(c.point, C + RC * (F_ - C) / Re, atol=1e-6)
        assert np.allclose(c.normal, (F_ - C) / Re, atol=1e-6)
        assert np.allclose(c.frame[:, 2], -c.normal)  # the contact frame's z: the inward normal
    g = closure.grasp()
    assert g.contact_kinds == ["phalanx", "phalanx"] and g.n_c == 4  # two planar hard fingers: 2 components each


def test_the_tips_closing_stops_the_finger_at_its_first_touch():
    """contacts="tips", the closing of before: the same finger stops at link 1's touch (theta_1 of
    the test above), one contact."""
    Re = RC + RL
    theta1 = np.arccos(Re / np.hypot(CX, CY)) - np.arctan2(CY, CX)
    closure = close(two_link_finger(), Sphere(pose=[CX, CY, 0.0], radius=RC), [-1.0, -1.0], link_radius=RL,
                    contacts="tips")
    assert len(closure.contacts) == 1 and abs(closure.contacts[0].s - theta1) < 1e-8


def test_the_closed_form_screw_exponential_is_the_matrix_exponential():
    """Rodrigues' formula for the capsules' placements against scipy's expm of the twist."""
    from fundamental.robots import kinematics as K

    rng = np.random.default_rng(2)
    for _ in range(10):
        xi = K.revolute(rng.standard_normal(3), rng.standard_normal(3))
        theta = rng.uniform(-4, 4)
        assert np.allclose(link_geometry._unit_screw_exp(xi, theta), K.exp_twist(xi, theta), atol=1e-12)
    xi = K.prismatic(rng.standard_normal(3))
    assert np.allclose(link_geometry._unit_screw_exp(xi, 0.7), K.exp_twist(xi, 0.7), atol=1e-12)


def _capsule_vs_coal(geo, k, obj):
    """coal.distance on the same capsule, built here from its ends."""
    import coal

    from fundamental.robots import kinematics as K

    a, b = geo._ends[k]
    placement = coal.Transform3s(K.frame_with_z((b - a) / np.linalg.norm(b - a)), (a + b) / 2)
    result = coal.DistanceResult()
    d = coal.distance(coal.Capsule(geo.radius, float(np.linalg.norm(b - a))), placement, obj.collision_shape(),
                      obj.collision_placement(), coal.DistanceRequest(), result)
    return d, np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2()), a, b


@pytest.mark.parametrize("q", [[-0.1, -0.3], [-0.3, 0.2], [0.5, -1.0]])
def test_capsule_distances_match_coal_and_the_sphere_closed_form(q):
    """By hand, a sphere (centre C, radius R) and a capsule (segment a b, radius r): the foot
    f = a + t (b - a), t = clip((C - a) . (b - a) / |b - a|^2, 0, 1), distance |C - f| - R - r,
    nearest points f + r n and C - R n with n = (C - f) / |C - f|."""
    hand = two_link_finger()
    ball = Sphere(pose=[CX, CY, 0.0], radius=RC)
    q = np.array(q)
    geo = link_geometry.for_hand(hand, [__import__("fundamental.robots.closing", fromlist=["x"]).Finger(
        "f", np.arange(2))], RL, q, np.array([-1.0, -1.0]), 2.0)
    geo.place(q)
    target = (ball.collision_shape(), ball.collision_placement())
    for k in range(2):
        near = geo.distance(k, target)
        d, p1, p2, a, b = _capsule_vs_coal(geo, k, ball)
        assert abs(near.distance - d) < 1e-12 and np.allclose(near.on_link, p1) and np.allclose(near.on_object, p2)
        C = np.array([CX, CY, 0.0])
        t = np.clip((C - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        f = a + t * (b - a)
        n = (C - f) / np.linalg.norm(C - f)
        assert abs(near.distance - (np.linalg.norm(C - f) - RC - RL)) < 1e-12
        assert np.allclose(near.on_link, f + RL * n, atol=1e-12) and np.allclose(near.on_object, C - RC * n, atol=1e-12)
        assert np.allclose(near.normal, n, atol=1e-9)  # coal's normal: from the link towards the object


def allegro():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hand = UrdfHand(robot="allegro_right_hand")
    return hand, allegro_closing_direction(hand)


def test_urdf_piece_distances_match_coal_and_the_fingertip_sphere_closed_form():
    """The Allegro hand's pieces at a posture: each distance is coal's on the GeometryModel that
    pinocchio builds from the URDF and places itself; a fingertip's (a sphere of 0.012 m in the
    URDF) to a ball is |c - C| - 0.012 - R, c its centre."""
    import coal
    import pinocchio as pin

    from fundamental.robots.closing import _fingers
    from fundamental.robots.urdf import HANDS, example_robot_path

    hand, d = allegro()
    q = 0.3 * d
    ball = Sphere(pose=[0.08, 0.01, 0.12], radius=0.03)
    geo = link_geometry.for_hand(hand, _fingers(hand, list(ALLEGRO_TIPS)), 0.0, q, d, 1.6)
    geo.place(q)
    path = example_robot_path(HANDS["allegro_right_hand"])
    model = pin.buildModelFromUrdf(str(path))
    gm = pin.buildGeomFromUrdf(model, str(path), pin.COLLISION, package_dirs=[str(path.parents[2])])
    data, gdata = model.createData(), gm.createData()
    pin.updateGeometryPlacements(model, data, gm, gdata, q)
    target = (ball.collision_shape(), ball.collision_placement())
    tips = 0
    for k, g in enumerate(gm.geometryObjects):
        near = geo.distance(k, target)
        result = coal.DistanceResult()
        expected = coal.distance(g.geometry, gdata.oMg[k], target[0], target[1], coal.DistanceRequest(), result)
        assert abs(near.distance - expected) < 1e-12, g.name
        assert np.allclose(near.on_object, result.getNearestPoint2(), atol=1e-12)
        if isinstance(g.geometry, coal.Sphere):
            centre = gdata.oMg[k].translation
            assert abs(near.distance - (np.linalg.norm(centre - ball.centre) - g.geometry.radius - 0.03)) < 1e-12
            assert geo.pieces[k].tip and geo.kind(k, near) == "fingertip"
            tips += 1
    assert tips == 4 and geo.kind(0, geo.distance(0, target)) == "palm"


def test_the_speed_bound_bounds_every_pieces_motion():
    """The invariant: between two postures q(s) and q(s + h), no distance changes by more than the
    speed bound times h (its Lipschitz constant), at random postures of the Allegro hand."""
    from fundamental.robots.closing import _fingers

    hand, d = allegro()
    rng = np.random.default_rng(1)
    moving = d != 0
    geo = link_geometry.for_hand(hand, _fingers(hand, list(ALLEGRO_TIPS)), 0.0, np.zeros(16), d, 1.6)
    ball = Sphere(pose=[0.08, 0.01, 0.12], radius=0.03)
    target = (ball.collision_shape(), ball.collision_placement())
    v = geo.speeds(d, moving)
    closing = np.array([np.any(d[p.joints] != 0) for p in geo.pieces])
    assert v[0] == 0 and np.all((v > 0) == closing)  # the palm and the abduction links do not move
    for _ in range(20):
        s, h = rng.uniform(0, 1.5), 1e-3
        geo.place(s * d)
        before = [geo.distance(k, target).distance for k in range(len(v))]
        geo.place((s + h) * d)
        after = [geo.distance(k, target).distance for k in range(len(v))]
        assert np.all(np.abs(np.subtract(after, before)) <= v * h * (1 + 1e-9) + 1e-12)


def test_the_allegro_power_grasp_of_a_cylinder_touches_a_phalanx_and_has_the_ranks_its_contacts_imply():
    """A cylinder near the palm: at least one contact is a phalanx or the palm. The ranks from the
    contact count: n_c hard fingers give G 6 x 3 n_c of rank 6 (three contacts or more, not on a
    line); with one contact per finger, each carried by its finger's four joints (>= 3), J has
    full row rank 3 n_c; so every internal force is controllable, 3 n_c - 6 of them."""
    hand, d = allegro()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        closure = close(hand, Cylinder(pose=[0.08, 0.0, 0.09], radius=0.04, height=0.2), d, s_max=1.6,
                        tips=list(ALLEGRO_TIPS))
        g = closure.grasp()
    kinds = [c.kind for c in closure.contacts]
    assert {"phalanx", "palm"} & set(kinds) and g.contact_kinds == kinds
    for c in closure.contacts:
        assert abs(closure.obj.distance(c.point)) < 1e-9 and np.allclose(c.frame[:, 2], -c.normal)
    n_c = len(closure.contacts)
    assert len({c.finger for c in closure.contacts}) == n_c >= 3  # one per finger
    G, J = g.grasp_matrix(), g.jacobian()
    assert G.shape == (6, 3 * n_c) and numeric_rank(G) == 6
    assert J.shape == (3 * n_c, 16) and numeric_rank(J) == 3 * n_c
    nf = F.canonical_form(g.system()).evaluate(g.parameters())
    assert numeric_rank(nf.named("controllable_internal_forces")) == 3 * n_c - 6
    assert np.all(np.isfinite(nf.named("grasp_compliance")))


def test_a_ball_resting_on_the_palm_is_a_palm_contact_and_one_in_it_is_refused():
    """The palm's box (URDF: half sides (0.0204, 0.0565, 0.0475) about (-0.0093, 0, -0.0475)) has
    its front face at x = 0.0111: a ball of radius R about (0.0111 + R, 0, -0.0475) touches it."""
    hand, d = allegro()
    R = 0.03
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        closure = close(hand, Sphere(pose=[0.0111 + R, 0.0, -0.0475], radius=R), d, s_max=1.6,
                        tips=list(ALLEGRO_TIPS))
    palm = [c for c in closure.contacts if c.kind == "palm"]
    assert len(palm) == 1 and palm[0].finger == "palm" and palm[0].s == 0.0
    assert np.allclose(palm[0].normal, [-1.0, 0.0, 0.0], atol=1e-6)  # the ball's outward normal towards the palm
    with pytest.raises(ModelError, match=r"already intersects the palm \(palm_link_0\)"):
        close(hand, Sphere(pose=[0.0111 + R - 0.005, 0.0, -0.0475], radius=R), d, tips=list(ALLEGRO_TIPS))


@pytest.mark.parametrize("obj", [Sphere(pose=[0.08, 0.0, 0.09], radius=0.05),
                                 Box(pose=[0.08, 0.0, 0.09], size=(0.06, 0.06, 0.2))])
def test_no_link_ends_inside_the_object_and_the_stopped_links_touch(obj):
    """The closed posture: every piece clear of the object (conservative advancement never passes
    into it), and each contact's piece within a micrometre of it (checked by a direct coal call on
    the final posture)."""
    from fundamental.robots.closing import _fingers

    hand, d = allegro()
    closure = close(hand, obj, d, s_max=1.6, tips=list(ALLEGRO_TIPS))
    geo = link_geometry.for_hand(hand, _fingers(hand, list(ALLEGRO_TIPS)), 0.0, closure.q, d, 1.6)
    geo.place(closure.q)
    target = (obj.collision_shape(), obj.collision_placement())
    dist = {p.name: geo.distance(k, target).distance for k, p in enumerate(geo.pieces)}
    assert min(dist.values()) > -1e-9
    assert all(0 <= dist[c.piece] < 1e-6 for c in closure.contacts)


def test_hostile_closing_on_links():
    hand = two_link_finger()
    ball = Sphere(pose=[CX, CY, 0.0], radius=RC)
    for value in ("", "all", 3, None, ["links"]):
        with pytest.raises(ParameterError, match=r"^contacts\b"):
            close(hand, ball, [-1.0, -1.0], contacts=value)
    with pytest.raises(ModelError, match="no finger reaches the object"):  # away from the plane of closing
        close(hand, Sphere(pose=[CX, CY, 50.0], radius=RC), [-1.0, -1.0])
    with pytest.raises(ModelError, match="already intersects link 0 of finger f"):
        close(hand, Sphere(pose=[0.0, 1.0, 0.0], radius=0.5), [-1.0, -1.0])
    tiny = close(hand, ball, [-1.0, -1.0], link_radius=RL, tol=1e-300)  # below the float spacing: ends, converged
    assert [c.link for c in tiny.contacts] == [0, 1] and tiny.converged
    huge = close(hand, ball, [-1e6, -1e6], s_max=1.0)  # a huge direction: the steps shrink with it
    assert len(huge.contacts) == 2 and huge.converged


def test_a_urdf_link_without_collision_geometry_is_not_a_contact_and_a_hand_without_any_is_refused():
    """A finger whose links have no <collision> closes to its limit without a contact; a URDF with
    no collision geometry at all cannot close on its links (named, with the way out)."""
    link = ('<link name="{n}"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.02 0.02 0.1"/>'
            '</geometry></collision></link>')
    bare = '<link name="{n}"/>'
    joint = ('<joint name="j{i}" type="revolute"><parent link="{p}"/><child link="{c}"/><origin xyz="{x} 0 0"/>'
             '<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>')
    tip = '<joint name="t{i}" type="fixed"><parent link="{p}"/><child link="{c}"/><origin xyz="0 0 0.1"/></joint>'

    def urdf(geometry):
        parts = ['<robot name="r">', bare.format(n="palm")]
        for i, x in ((0, -0.05), (1, 0.05)):
            parts += [(link if i in geometry else bare).format(n=f"l{i}"), bare.format(n=f"tip{i}"),
                      joint.format(i=i, p="palm", c=f"l{i}", x=x), tip.format(i=i, p=f"l{i}", c=f"tip{i}")]
        return "".join(parts) + "</robot>"

    hand = UrdfHand(xml=urdf({0}))
    closure = close(hand, Sphere(pose=[0.0, 0.0, 0.07], radius=0.03), [1.0, -1.0], tips=["tip0", "tip1"])
    assert [c.finger for c in closure.contacts] == ["tip0"] and closure.missed == ["tip1"]
    assert np.isclose(closure.q[1], -2.0)  # the finger without geometry closed to its limit
    with pytest.raises(ModelError, match="no <collision> geometry"):
        close(UrdfHand(xml=urdf(set())),
              Sphere(pose=[0.0, 0.0, 0.07], radius=0.03), [1.0, -1.0], tips=["tip0", "tip1"])


def test_the_tips_closing_stops_a_joint_at_its_urdf_limit():
    """contacts="tips" on a URDF: a finger that closes away from the object stops at its joint's
    upper limit (0.5 rad, written in the URDF here), not at s_max times its speed (2 rad); the
    finger that reaches the object touches it within its limits."""
    link = ('<link name="{n}"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.02 0.02 0.1"/>'
            '</geometry></collision></link>')
    joint = ('<joint name="j{i}" type="revolute"><parent link="{p}"/><child link="{c}"/><origin xyz="{x} 0 0"/>'
             '<axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>')
    tip = '<joint name="t{i}" type="fixed"><parent link="{p}"/><child link="{c}"/><origin xyz="0 0 0.1"/></joint>'
    parts = ['<robot name="r">', '<link name="palm"/>']
    for i, x in ((0, -0.05), (1, 0.05)):
        parts += [link.format(n=f"l{i}"), f'<link name="tip{i}"/>', joint.format(i=i, p="palm", c=f"l{i}", x=x),
                  tip.format(i=i, p=f"l{i}", c=f"tip{i}")]
    hand = UrdfHand(xml="".join(parts) + "</robot>")
    closure = close(hand, Sphere(pose=[0.0, 0.0, 0.07], radius=0.03), [1.0, 1.0], tips=["tip0", "tip1"],
                    contacts="tips")
    assert [c.finger for c in closure.contacts] == ["tip0"] and closure.missed == ["tip1"]
    assert closure.q[1] == 0.5  # away from the sphere, to its limit
    assert 0.0 < closure.q[0] < 0.5


def _modular_with_palm():
    from fundamental.studies.grasp_synthesis import modular_palm
    from fundamental.studies.sample_hands import modular_chains

    chains = modular_chains()
    return ChainSet(chains, False), modular_palm(chains)


def test_a_chain_palm_is_coal_s_box_and_a_sphere_above_it_is_at_its_closed_form_distance():
    """The palm piece's distance to a sphere over its top face is coal's own distance between the
    same box and sphere, and the closed form: centre height - half thickness - radius, from the
    box's centre (here the palm: 1 cm thick, its top face at z = 0)."""
    import coal

    hand, palm = _modular_with_palm()
    geo = link_geometry.for_hand(hand, __import__("fundamental.robots.closing", fromlist=["x"])._fingers(hand, None),
                                 0.008, hand.q_ref, np.ones(9), 2.0, palm)
    k = len(geo.pieces) - 1
    assert geo.pieces[k].finger is None and geo.pieces[k].name == "palm"
    for h, r in ((0.05, 0.02), (0.031, 0.03), (0.2, 0.01)):
        ball = Sphere(pose=np.array([[1, 0, 0, 0.01], [0, 1, 0, 0.05], [0, 0, 1, h], [0, 0, 0, 1.0]]), radius=r)
        near = geo.distance(k, (ball.collision_shape(), ball.collision_placement()))
        box = coal.Box(0.16, 0.22, 0.01)  # the palm's sides: the row 8 cm + 2 x 2 cm, 2 cm behind to 10 cm ahead
        at = coal.Transform3s(np.eye(3), np.array([0.0, 0.04, -0.005]))
        own = coal.distance(box, at, coal.Sphere(r), coal.Transform3s(np.eye(3), np.array([0.01, 0.05, h])),
                            coal.DistanceRequest(), coal.DistanceResult())
        assert near.distance == pytest.approx(own, abs=1e-12)
        assert near.distance == pytest.approx((h - -0.005) - 0.005 - r, abs=1e-9)
        assert geo.kind(k, near) == "palm"
    assert geo.speeds(np.ones(9), np.ones(9, bool))[k] == 0.0  # no joint moves it


def test_the_palm_holds_an_object_set_down_on_it_and_gives_a_force_closure():
    """Closing the modular hand over a sphere above its palm: the sphere is set down on the palm
    (its centre at the radius above the top face, z = 0), the palm is a contact there with the
    normal -z, and the fingers over it; with friction 0.5 the grasp's epsilon is positive."""
    from fundamental.analysis import quality as Q

    hand, palm = _modular_with_palm()
    ball = Sphere(pose=np.array([[1, 0, 0, 0.0], [0, 1, 0, 0.05], [0, 0, 1, 0.06], [0, 0, 0, 1.0]]), radius=0.035)
    closure = close(hand, ball, np.ones(9), s_max=2.0, link_radius=0.008, tol=1e-5, palm=palm)
    assert closure.obj.centre[2] == pytest.approx(0.035, abs=1e-6)
    on_palm = [c for c in closure.contacts if c.kind == "palm"]
    assert len(on_palm) == 1 and on_palm[0].finger == "palm"
    np.testing.assert_allclose(on_palm[0].point, [0.0, 0.05, 0.0], atol=1e-6)
    np.testing.assert_allclose(on_palm[0].normal, [0.0, 0.0, -1.0], atol=1e-6)
    assert {c.finger for c in closure.contacts} >= {"finger2", "palm"}
    assert Q.indices(closure.grasp(), mu=0.5, which=["epsilon"])["epsilon"] > 0


def test_a_palm_that_is_not_a_palm_is_refused_naming_it():
    hand, _ = _modular_with_palm()
    ball = Sphere(pose=np.array([[1, 0, 0, 0.0], [0, 1, 0, 0.05], [0, 0, 1, 0.06], [0, 0, 0, 1.0]]), radius=0.035)
    with pytest.raises(ParameterError, match="^palm: expected"):
        close(hand, ball, np.ones(9), palm="box")
    with pytest.raises(ParameterError, match="palm half extents"):
        link_geometry.Palm([0.1, -0.1, 0.1], np.eye(4))
