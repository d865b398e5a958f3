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
    with pytest.raises(ParameterError, match="closing direction: 2 finite values"):
        close(hand, Sphere(radius=1.0), [1.0])
    with pytest.raises(ModelError, match="link points"):
        close(F.examples.load("precision-grasp").hand, Sphere(radius=1.0), np.ones(4))
    with pytest.raises(ParameterError, match="positive finite sizes"):
        Sphere(radius=-1.0)
