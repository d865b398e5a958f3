"""Closing a hand on an object (robots.closing, robots.objects): a planar two-finger hand on a
circle against its closed-form contact angles and points; per-finger stopping; the grasp that
results; the paradigmatic hand on a sphere; bad input (nothing reached, an object inside a link)."""

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ModelError, ParameterError
from fundamental.robots.closing import close
from fundamental.robots.hands import Chain, ChainSet, revolute
from fundamental.robots.objects import Box, Cylinder, Sphere

D, H, R, L = 1.5, 2.0, 1.0, 3.0


def two_fingers(left=-D, right=D):
    """Two one-link fingers pivoting at (left, 0) and (right, 0), pointing up at q = 0."""
    chains = [Chain("left", [revolute((left, 0.0))], points=((left, 0.0, 0.0), (left, L, 0.0))),
              Chain("right", [revolute((right, 0.0))], points=((right, 0.0, 0.0), (right, L, 0.0)))]
    return ChainSet(chains, planar=True)


def test_two_fingers_close_at_the_closed_form_angles():
    """By hand: the link through P = (-D, 0) turned by theta towards the circle of radius R about
    (0, H) touches it when D cos(theta) - H sin(theta) = R, theta* = acos(R / rho) - atan2(H, D) with
    rho = sqrt(D^2 + H^2), at the foot of the perpendicular from the centre."""
    theta = np.arccos(R / np.hypot(D, H)) - np.arctan2(H, D)
    closure = close(two_fingers(), Sphere(pose=[0.0, H, 0.0], radius=R), [-1.0, 1.0])
    assert [c.finger for c in closure.contacts] == ["left", "right"] and not closure.missed
    for c, sign in zip(closure.contacts, (-1, 1), strict=True):
        assert abs(c.s - theta) < 1e-8
        u = np.array([-np.sin(sign * theta), np.cos(sign * theta), 0.0])
        P = np.array([sign * D, 0.0, 0.0])
        foot = P + ((np.array([0.0, H, 0.0]) - P) @ u) * u
        assert np.allclose(c.point, foot, atol=1e-7)
        assert np.allclose(c.normal, (foot - [0.0, H, 0.0]) / R, atol=1e-6)


def test_a_finger_stops_the_others_go_on():
    """The right finger's pivot is farther out: the left touches first and stops, the right
    closes further."""
    closure = close(two_fingers(right=2.2), Sphere(pose=[0.0, H, 0.0], radius=R), [-1.0, 1.0])
    s = {c.finger: c.s for c in closure.contacts}
    assert s["right"] > s["left"]
    assert np.allclose(closure.q, [-s["left"], s["right"]])


def test_the_closed_grasp_has_an_fge():
    closure = close(two_fingers(), Sphere(pose=[0.0, H, 0.0], radius=R), [-1.0, 1.0])
    g = closure.grasp(k_c=10.0, k_q=10.0)
    assert g.planar and g.n_c == 4 and np.abs(g.grasp_matrix() @ g.preload_forces()).max() < 1e-12
    nf = F.canonical_form(g.system()).evaluate(g.parameters())
    C = nf.named("grasp_compliance")
    assert np.all(np.isfinite(C)) and np.allclose(g.grasp_matrix() @ nf.named("force_transmission"), -np.eye(3))


def test_objects_distances():
    s, c, b = Sphere(radius=1.0), Cylinder(radius=0.5, height=2.0), Box(size=(2.0, 4.0, 6.0))
    assert abs(s.distance([2.0, 0, 0]) - 1.0) < 1e-15 and abs(c.distance([0, 0, 2.0]) - 1.0) < 1e-15
    assert abs(c.distance([1.0, 0, 0]) - 0.5) < 1e-15 and abs(b.distance([0, 0, 0]) + 1.0) < 1e-15
    assert abs(b.distance([2.0, 3.0, 0.0]) - np.hypot(1.0, 1.0)) < 1e-15  # an edge
    assert np.allclose(b.normal([0.0, 0.0, 5.0]), [0, 0, 1])
    d, t = c.capsule_distance([-2.0, 0, 0.5], [2.0, 0, 0.5], 0.1)
    assert abs(d + 0.6) < 1e-9 and abs(t - 0.5) < 1e-6  # the capsule passes through the axis


def box_normal(size, x):
    """By hand, a box's outward normal at x: outside, sign(x) max(|x| - size/2, 0) normalized (the
    nearest face, edge or corner); inside, the nearest face's axis."""
    d = np.abs(x) - np.asarray(size) / 2
    n = np.sign(x) * np.maximum(d, 0.0) if d.max() > 0 else np.sign(x) * (d == d.max())
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("scale", [1e-300, 1e-8, 1.0, 1e8, 1e90])
def test_object_normals_do_not_depend_on_the_unit(scale):
    """The same objects and points in metres and in another unit (x scale) have the same normals:
    the box's by hand, the sphere's (p - c) / |p - c|, the cylinder's radial or axial one. Before,
    the difference step was 1e-7 absolute: a 10 nm box gave (0.995, 0.099, 0) for (1, 0, 0) and a
    1e-300 box called a point outside a face 'equidistant in every direction' (its distance's
    squares underflowed to 0)."""
    size = np.array([2.0, 4.0, 6.0])
    b = Box(size=tuple(scale * size))
    for x in ([2.0, 0.4, 0.0], [2.0, 3.0, 0.0], [2.0, 3.0, 4.0], [0.5, 0.2, -2.9], [1.0, 0.0, 0.0], [50.0, 1.0, 0.0]):
        assert np.allclose(b.normal(scale * np.array(x)), box_normal(size, np.array(x)), atol=1e-6), x
        assert abs(b.distance(scale * np.array(x)) / scale - Box(size=tuple(size)).distance(x)) < 1e-12, x
    s = Sphere(pose=list(scale * np.array([1.0, 2.0, 3.0])), radius=scale * 2.0)
    p = np.array([3.0, -4.0, 7.0])
    assert np.allclose(s.normal(scale * p), (p - [1, 2, 3]) / np.linalg.norm(p - [1, 2, 3]), atol=1e-6)
    assert abs(s.distance(scale * p) / scale - (np.linalg.norm(p - [1, 2, 3]) - 2)) < 1e-12  # no square underflows
    c = Cylinder(radius=scale * 0.5, height=scale * 2.0)
    assert np.allclose(c.normal(scale * np.array([0.3, 0.4, 0.2])), [0.6, 0.8, 0.0], atol=1e-6)
    assert np.allclose(c.normal(scale * np.array([0.1, 0.1, 1.5])), [0.0, 0.0, 1.0], atol=1e-6)


def test_the_paradigmatic_hand_closes_on_a_sphere_along_its_first_synergy():
    g = F.examples.load("paradigmatic-hand")
    S1 = g.synergies[:, 0]
    opened = g.hand.at(g.q_ref + 1.5 * S1)  # the first synergy opens the hand: start open, close along -S1
    ball = Sphere(pose=np.asarray(g.object_position), radius=0.022)
    closure = close(opened, ball, -S1, s_max=3.0, link_radius=0.004)
    print("contacts", [(c.finger, c.link, round(c.s, 4)) for c in closure.contacts], "missed", closure.missed)
    assert len(closure.contacts) >= 3
    grasp = closure.grasp()
    assert grasp.n_q == 20
    for c in closure.contacts:
        assert abs(ball.distance(c.point)) < 1e-9


def test_bad_closing_input():
    hand = two_fingers()
    with pytest.raises(ModelError, match="no finger reaches the object"):
        close(hand, Sphere(pose=[0.0, 50.0, 0.0], radius=1.0), [-1.0, 1.0], s_max=0.5)
    with pytest.raises(ModelError, match="already intersects link 0 of finger left"):
        close(hand, Sphere(pose=[-D, 1.0, 0.0], radius=0.5), [-1.0, 1.0])
    with pytest.raises(ParameterError, match=r"^direction: expected shape \(2,\), got \(1,\)"):
        close(hand, Sphere(radius=1.0), [1.0])
    with pytest.raises(ModelError, match="link points"):
        close(F.examples.load("precision-grasp").hand, Sphere(radius=1.0), np.ones(4))


HOSTILE_REALS = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], [1.0, 2.0]]
HOSTILE_VECTOR = [v for v in HOSTILE_REALS if v != [1.0, 2.0]] + [[1.0, 2.0, 3.0]]
BALL = dict(pose=[0.0, H, 0.0], radius=R)


@pytest.mark.parametrize("name, values", [
    ("direction", HOSTILE_VECTOR + [[0.0, 0.0], [True, 1.0], [1.0, float("nan")], [[1.0], [1.0]]]),
    ("s_max", HOSTILE_REALS + [1e308, 0.0, -1, 10**12]),
    ("steps", [float("nan"), True, 1 + 2j, "3", None, [], 80.0, 1, -1, 10**7, 10**12]),
    ("link_radius", HOSTILE_REALS + [1e308, -1]),
    ("tol", HOSTILE_REALS + [0.0, -1, 1e308]),
    ("tips", [["tip"], "tip"]),
    ("hand", [None, [], "hand", 3]),
    ("obj", [None, "sphere", (0.0, 0.0, 0.0)]),
])
def test_close_refuses_hostile_arguments_by_name(name, values):
    """Each argument of close() is refused before any work, with its name first."""
    for value in values:
        args = dict(hand=two_fingers(), obj=Sphere(**BALL), direction=[-1.0, 1.0])
        args[name] = value
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            close(**args)


def test_closing_with_a_tolerance_below_the_float_spacing_ends():
    """tol = 1e-300 cannot be reached near s ~ 0.5 (floats there are 1e-16 apart): the bisection
    stops at adjacent floats, at the closed-form angle, instead of looping for ever."""
    theta = np.arccos(R / np.hypot(D, H)) - np.arctan2(H, D)
    closure = close(two_fingers(), Sphere(**BALL), [-1.0, 1.0], tol=1e-300)
    assert all(abs(c.s - theta) < 1e-12 for c in closure.contacts)


@pytest.mark.parametrize("name, values", [
    ("k_c", [float("nan"), True, 1 + 2j, "3", None, -1.0, 0.0, [[1.0, 2.0], [0.0, 1.0]], -np.eye(2)]),
    ("k_q", [float("nan"), True, "3", None, -1.0, np.ones(3)]),
    ("synergies", [[1.0], [[True], [1.0]], [[1 + 2j], [1.0]], np.zeros((2, 0)), "S"]),
    ("squeeze", [float("nan"), float("inf"), True, 1 + 2j, "3", None, 1e308]),
    ("name", [None, "", 3]),
])
def test_closure_grasp_refuses_hostile_arguments_by_name(name, values):
    closure = close(two_fingers(), Sphere(**BALL), [-1.0, 1.0])
    for value in values:
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            closure.grasp(**{name: value})


@pytest.mark.parametrize("make, name, values", [
    (lambda v: Sphere(radius=v), "radius", HOSTILE_REALS + [1e308, 0.0, -1.0, 10**200]),
    (lambda v: Cylinder(radius=v), "radius", HOSTILE_REALS + [1e308, 0.0, -1.0]),
    (lambda v: Cylinder(height=v), "height", HOSTILE_REALS + [1e308, 0.0, -1.0]),
    (lambda v: Box(size=v), "size", HOSTILE_REALS + [[1.0, True, 1.0], [1.0, 0.0, 1.0], [1.0, -1.0, 1.0],
                                                     [1.0, 1e308, 1.0], [1.0, 1.0, 1.0, 1.0], 1.0]),
    (lambda v: Sphere(pose=v), "pose", [v for v in HOSTILE_REALS if v is not None] + [[0.0, float("inf"), 0.0], [True, 0.0, 0.0], np.ones((4, 4)),
                                                        np.diag([1.0, 1.0, -1.0, 1.0]), [0.0, 1e308, 0.0]]),
])
def test_objects_refuse_hostile_sizes_and_poses_by_name(make, name, values):
    """Sizes are finite positive reals (booleans, complex numbers, text refused, not converted);
    a pose is a position or a rigid transformation (a reflection refused)."""
    for value in values:
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            make(value)


@pytest.mark.parametrize("call, name", [
    (lambda o, v: o.distance(v), "point"), (lambda o, v: o.normal(v), "point"),
    (lambda o, v: o.surface_point(v), "point"), (lambda o, v: o.capsule_distance(v, [0, 0, 1.0], 0.1), "capsule end a"),
    (lambda o, v: o.capsule_distance([0, 0, 1.0], v, 0.1), "capsule end b"),
])
def test_object_queries_refuse_hostile_points(call, name):
    for obj in (Sphere(radius=1.0), Box(size=(1.0, 2.0, 3.0))):
        for value in HOSTILE_REALS + [[1.0, 2.0], [True, 0.0, 0.0], [0.0, 1e308, 0.0]]:
            with pytest.raises(ParameterError, match=rf"^{name}\b"):
                call(obj, value)
    with pytest.raises(ParameterError, match=r"^radius\b"):
        Sphere().capsule_distance([0, 0, 2.0], [0, 1.0, 2.0], -1.0)


@pytest.mark.parametrize("make, fields", [
    (lambda: Sphere(pose=[0.0, 1.0, 0.0], radius=0.5), {"radius": -5.0, "pose": None}),
    (lambda: Cylinder(radius=0.5, height=2.0), {"radius": -1.0, "height": 0.0, "pose": None}),
    (lambda: Box(size=(1.0, 2.0, 3.0)), {"size": (-1.0, 2.0, 3.0), "pose": None}),
])
def test_objects_cannot_be_broken_after_their_checks(make, fields):
    """Sphere().radius = -5 made distance([3, 0, 0]) 8 (|p| - r): the fields were checked once, at
    construction, and could then change. Now neither a field nor an entry of the pose or a box's
    sizes can be set; dataclasses.replace makes a new object, checked again."""
    import dataclasses

    obj = make()
    point = np.array([3.0, 0.4, 0.2])
    before = obj.distance(point)
    for name, value in fields.items():
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, value)
    with pytest.raises(ValueError, match="read-only"):
        obj.pose[0, 3] = 5.0
    if isinstance(obj, Box):
        with pytest.raises(ValueError, match="read-only"):
            obj.size[0] = -1.0
    assert obj.distance(point) == before
    name, value = next((n, v) for n, v in fields.items() if n != "pose")
    with pytest.raises(ParameterError, match=f"^{name}"):
        dataclasses.replace(obj, **{name: value})
    sphere = Sphere(radius=1.0)
    assert dataclasses.replace(sphere, radius=2.0).distance([3.0, 0.0, 0.0]) == 1.0  # |p| - r by hand
