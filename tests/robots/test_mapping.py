"""Synergy mapping through virtual spheres (robots.mapping): the robot's fingertips reproduce the
human virtual sphere's motion (translation and size scaled by the radii's ratio), checked by
fitting the sphere motion to each hand's fingertip velocities; the sphere model recovers a
known rigid motion exactly."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ParameterError
from fundamental.robots.mapping import map_synergies, virtual_sphere
from fundamental.studies.examples import ALLEGRO_TIPS


def test_the_sphere_model_recovers_a_rigid_motion_and_a_growth():
    rng = np.random.default_rng(0)
    s = virtual_sphere(rng.standard_normal((5, 3)))
    v, w, rho = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.1, -0.4]), 0.05
    tips = [v + np.cross(w, p - s.centre) + rho * (p - s.centre) / s.radius for p in s.tips]
    assert np.allclose(s.motion(tips), np.r_[v, w, rho], atol=1e-12)


def test_the_allegro_hand_reproduces_the_human_virtual_sphere():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        human = F.examples.load("paradigmatic-hand", synergies=3)
        robot = F.examples.load("allegro-sphere").hand
        m = map_synergies(human.hand, human.synergies, robot, robot_tips=list(ALLEGRO_TIPS))
    assert m.S_robot.shape == (16, 3)
    assert np.linalg.matrix_rank(m.J_robot) == 12  # the fingertips move independently
    scaled = np.diag([m.scale] * 3 + [1.0] * 3 + [m.scale]) @ m.human_motion(human.synergies)
    assert np.allclose(m.robot_motion(), scaled, atol=1e-9 * np.abs(scaled).max())
    assert 0.5 < m.scale < 3


def test_bad_mapping_input():
    human = F.examples.load("paradigmatic-hand")
    with pytest.raises(ParameterError, match=r"^S_human: expected shape \(20, any\), got \(19, 2\)"):
        map_synergies(human.hand, np.ones((19, 2)), human.hand)
    with pytest.raises(ParameterError, match="^points: at least three fingertips"):
        virtual_sphere(np.ones((2, 3)))
    with pytest.raises(ParameterError, match="^robot_tips: expected a list of at least 3 frame names"):
        map_synergies(human.hand, human.synergies, F.examples.load("allegro-sphere").hand)


HOSTILE = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], -1, 10**12]


def test_map_synergies_refuses_hostile_synergies_and_hands_by_name():
    """Booleans, complex numbers and text in S_human are refused, not converted (the README's
    promise); so are hands that are not hands and tips on a chain of screws."""
    human = F.examples.load("paradigmatic-hand", synergies=2)
    S = human.synergies
    bad = HOSTILE + [S.tolist()[:-1], S[:, 0], np.zeros((20, 0)), np.where(S > 0, 1 + 2j, S),
                     [[True] + row[1:] for row in S.tolist()], [[*row[:-1], "3"] for row in S.tolist()],
                     np.where(S > 0, np.nan, S)]
    for value in bad:
        with pytest.raises(ParameterError, match=r"^S_human\b"):
            map_synergies(human.hand, value, human.hand)
    for kw, name in ((dict(human=None), "human"), (dict(robot="allegro"), "robot"),
                     (dict(human_tips=["thumb"]), "human_tips"), (dict(robot_tips=[]), "robot_tips")):
        args = {"human": human.hand, "S_human": S, "robot": human.hand} | kw
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            map_synergies(**args)


def test_urdf_tips_are_checked_by_name():
    robot = F.examples.load("allegro-sphere").hand
    human = F.examples.load("paradigmatic-hand", synergies=2)
    tips = list(ALLEGRO_TIPS)
    for value, error, pattern in ((tips[:2], ParameterError, "^robot_tips: expected a list of at least 3"),
                                  (tips[:2] + [tips[0]], ParameterError, "^robot_tips: a frame repeats"),
                                  (tips[:2] + [3], ParameterError, r"^robot_tips\[2\]: expected text"),
                                  (tips[:2] + ["link_3.0_tipp"], F.ModelError,
                                   r"no frame 'link_3.0_tipp'.*closest: \['link_3.0_tip'.*known: \[")):
        with pytest.raises(error, match=pattern):
            map_synergies(human.hand, human.synergies, robot, robot_tips=value)


@pytest.mark.parametrize("value", HOSTILE + [np.zeros((3, 3)), np.ones((5, 2)), [[True, 0, 0]] * 3,
                                             [[0, 0, 0], [1, 0, 0], [0, 1e308, 0]]])
def test_virtual_sphere_refuses_hostile_points(value):
    with pytest.raises(ParameterError, match=r"^points\b"):
        virtual_sphere(value)


def test_virtual_sphere_motion_refuses_hostile_velocities():
    """The velocity of a sphere turning about z (w = e_z) is recovered; bad velocities are refused."""
    tips = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    s = virtual_sphere(tips)
    assert np.allclose(s.motion(np.cross([0, 0, 1.0], tips)), [0, 0, 0, 0, 0, 1.0, 0])
    for value in HOSTILE + [np.ones(11), np.ones((3, 4)), [[True, 0, 0]] * 4]:
        with pytest.raises(ParameterError, match=r"^tip_velocities\b"):
            s.motion(value)
