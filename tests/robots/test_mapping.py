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
    with pytest.raises(ParameterError, match="human synergies: expected shape"):
        map_synergies(human.hand, np.ones((19, 2)), human.hand)
    with pytest.raises(ParameterError, match="at least three fingertips"):
        virtual_sphere(np.ones((2, 3)))
    with pytest.raises(ParameterError, match="tip frames"):
        map_synergies(human.hand, human.synergies, F.examples.load("allegro-sphere").hand)
