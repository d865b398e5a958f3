"""The grasp planner (studies.grasp_planner): reproducible by its seed, ranked by the index it
names (each candidate's index recomputed), the Allegro hand closing through pinocchio's
kinematics on a cylinder."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.analysis import quality as Q
from fundamental.errors import ParameterError
from fundamental.robots.objects import Cylinder, Sphere
from fundamental.robots.urdf import UrdfHand
from fundamental.studies.examples import ALLEGRO_TIPS, allegro_closing_direction
from fundamental.studies.grasp_planner import plan_grasps


def paradigmatic():
    g = F.examples.load("paradigmatic-hand")
    S1 = g.synergies[:, 0]
    return g.hand.at(g.q_ref + 1.5 * S1), Sphere(pose=np.asarray(g.object_position), radius=0.022), -S1


def test_the_planner_is_reproducible_and_ranked():
    hand, ball, d = paradigmatic()
    kw = dict(samples=6, seed=3, index="singularity_distance", spread=0.004, turn=0.2, progress=False,
              s_max=3.0, link_radius=0.004)
    a, b = plan_grasps(hand, ball, d, **kw), plan_grasps(hand, ball, d, **kw)
    assert [c.sample for c in a] == [c.sample for c in b]
    assert [c.quality for c in a] == [c.quality for c in b]
    ok = [c for c in a if np.isfinite(c.quality)]
    assert ok and all(x.quality >= y.quality for x, y in zip(ok, ok[1:], strict=False))
    for c in ok:  # the ranking's numbers are the index of the grasp it holds
        assert c.quality == Q.singularity_distance(c.grasp.grasp_matrix(), c.grasp.jacobian())
    for c in a[len(ok):]:
        assert c.reason


def test_the_allegro_hand_closes_on_a_cylinder():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hand = UrdfHand(robot="allegro_right_hand")
        direction = allegro_closing_direction(hand)
        options = dict(seed=1, index="min_singular_value_G", spread=0.005, turn=0.1, progress=False,
                       tips=list(ALLEGRO_TIPS), s_max=1.6, link_radius=0.012)
        out = plan_grasps(hand, Sphere(pose=[0.08, 0.0, 0.09], radius=0.05), direction, samples=4, **options)
        cyl = plan_grasps(hand, Cylinder(pose=[0.08, 0.0, 0.09], radius=0.04, height=0.2), direction, samples=1,
                          **options)
    best = out[0]
    assert np.isfinite(best.quality) and len(best.closure.contacts) >= 3
    assert len(cyl[0].closure.contacts) >= 3 and all(abs(cyl[0].closure.obj.distance(c.point)) < 1e-9
                                                     for c in cyl[0].closure.contacts)
    nf = F.canonical_form(best.grasp.system()).evaluate(best.grasp.parameters())
    assert np.all(np.isfinite(nf.named("grasp_compliance")))


def test_bad_planner_input():
    hand, ball, d = paradigmatic()
    with pytest.raises(ParameterError, match=r"^index: unknown 'grip'"):
        plan_grasps(hand, ball, d, index="grip")
    with pytest.raises(ParameterError, match="^samples: expected an integer from 1"):
        plan_grasps(hand, ball, d, samples=0)


HOSTILE = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], [1.0, 2.0]]


@pytest.mark.parametrize("name, values", [
    ("samples", HOSTILE + [0, -1, 2.0, 10**12]),
    ("seed", HOSTILE + [-1, 1.5, 2**64]),
    ("index", [None, "", "grip", 3, ["epsilon"]]),
    ("mu", HOSTILE + [0.0, -1.0, 1e308]),
    ("facets", HOSTILE + [2, 8.0, 10**12]),
    ("spread", HOSTILE + [-1.0, 1e308]),
    ("turn", HOSTILE + [-1.0, 4.0]),
    ("progress", [None, 1, "yes"]),
    ("grasp_options", ["k_c", [1], {"grip": 1.0}, {"k_c": -1.0}, {"k_q": True}, {"squeeze": float("nan")}]),
    ("steps", HOSTILE + [1, 10**7]),
    ("s_max", HOSTILE + [0.0, 1e308]),
    ("tol", HOSTILE + [0.0, -1.0]),
    ("link_radius", HOSTILE + [-1.0, 1e308]),
    ("direction", HOSTILE[:-1] + [np.zeros(20), np.ones(19)]),
    ("obj", [None, "ball"]),
])
def test_the_planner_refuses_hostile_arguments_before_any_sample(name, values):
    """Each argument is refused by name before the first sample: a bad closing option is not
    turned into as many rejected candidates."""
    hand, ball, d = paradigmatic()
    where = {"grasp_options": "(grasp_options|k_c|k_q|squeeze)", "obj": "obj"}.get(name, name)
    for value in values:
        args = dict(hand=hand, obj=ball, direction=d, samples=2, progress=False)
        args[name] = value
        with pytest.raises(ParameterError, match=rf"^{where}\b"):
            plan_grasps(**args)
    with pytest.raises(ParameterError, match=r"^close option: unknown 'step'"):
        plan_grasps(hand, ball, d, samples=2, progress=False, step=3)


def test_a_two_joint_planar_hand_has_no_manipulability_volume():
    """Two one-joint fingers on a disc: H_O is 3 x 2, so det(H_O H_O^T) = 0 for every sample and
    the volume is 0, the uniformity infinite (ranked last, with the reason); before, positive
    volumes (the product of H_O's two singular values) ranked the samples."""
    from fundamental.robots.hands import Chain, ChainSet, revolute

    hand = ChainSet([Chain("left", [revolute((-1.5, 0.0))], points=((-1.5, 0.0, 0.0), (-1.5, 3.0, 0.0))),
                     Chain("right", [revolute((1.5, 0.0))], points=((1.5, 0.0, 0.0), (1.5, 3.0, 0.0)))], planar=True)
    kw = dict(samples=3, seed=1, progress=False, spread=0.2, turn=0.4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        volume = plan_grasps(hand, Sphere(pose=[0.0, 2.0, 0.0], radius=1.0), [-1.0, 1.0], index="manipulability_volume",
                             **kw)
        uniform = plan_grasps(hand, Sphere(pose=[0.0, 2.0, 0.0], radius=1.0), [-1.0, 1.0], index="uniformity", **kw)
    assert len(volume) == 3 and all(c.grasp is not None and c.quality == 0.0 and not c.reason for c in volume)
    for c in volume:
        H = Q.hand_object_jacobian(c.grasp.grasp_matrix(), c.grasp.jacobian())
        assert H.shape == (3, 2) and abs(np.linalg.det(H @ H.T)) < 1e-12
    assert all(c.quality == np.inf and "H_O loses rank" in c.reason for c in uniform)
