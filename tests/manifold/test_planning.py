"""Planning on the equilibrium manifold with OMPL (manifold.planning): every state of the path is
an equilibrium to the planner's tolerance (checked by our own equations, not OMPL's), inside the
friction cones, from the start pose to the goal pose; the same seed gives the same path in a
fresh process; bad goals are refused before planning."""

import subprocess
import sys

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ParameterError
from fundamental.manifold import EquilibriumEquations, plan
from fundamental.robots import kinematics as K
from fundamental.robots.hands import rot_z


@pytest.fixture(scope="module")
def eqs():
    return EquilibriumEquations(F.examples.load("precision-grasp"))


def goal(eqs, angle=0.2, dy=-0.3):
    return K.pose(rot_z(angle), eqs.pose_ref[:3, 3] + [0.0, dy, 0.0])


def test_a_planned_reorientation_stays_on_the_manifold_and_in_the_cones(eqs):
    g = goal(eqs)
    out = plan(eqs, g, friction=1.5, time_limit=30)
    assert out.solved and len(out.equilibria) > 10
    # the equations themselves, evaluated at every state OMPL returned
    assert out.residuals.max() <= out.tolerance
    assert out.margins.min() >= 0
    for e in out.equilibria:
        assert eqs.friction_margins(e.forces, 1.5).min() >= 0
    assert np.abs(out.equilibria[0].pose - eqs.pose_ref).max() < 1e-9
    assert np.abs(out.equilibria[-1].pose - g).max() < 1e-6


def test_the_same_seed_gives_the_same_path_in_a_fresh_process():
    argv = [sys.executable, "-m", "fundamental", "manifold", "precision-grasp", "plan", "--friction", "1.5",
            "--seed", "7"]
    runs = [subprocess.run(argv, capture_output=True, text=True, timeout=300) for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    lines = [[line for line in r.stdout.splitlines() if line.startswith(("midway", "OMPL"))] for r in runs]
    assert lines[0][1] == lines[1][1] and "midway: u" in lines[0][1]
    assert "leaked" not in runs[0].stderr  # OMPL's bindings are released before exit


def test_bad_goals_are_refused_before_planning(eqs):
    with pytest.raises(ParameterError, match=r"^goal_pose: expected shape \(4, 4\), got \(3, 3\)"):
        plan(eqs, np.eye(3))
    with pytest.raises(ParameterError, match="^goal_pose: the rotation has determinant -1"):
        plan(eqs, np.diag([1.0, -1.0, 1.0, 1.0]) @ goal(eqs))
    with pytest.raises(ParameterError, match="no equilibrium holds the object at the goal pose"):
        plan(eqs, goal(eqs, angle=1.2, dy=0.0), friction=1.5)
    with pytest.raises(ParameterError, match="violates the friction cones"):
        plan(eqs, goal(eqs), friction=0.5)  # the start's forces lean 45 degrees: outside a cone of 0.5
    with pytest.raises(ParameterError, match="^seed: expected an integer from 1 to 4294967295"):
        plan(eqs, goal(eqs), seed=0)


def test_joint_limits_are_checked_by_name_and_shape_before_planning(eqs):
    """(lower, upper) were flattened (a 2 x 2 taken as 4 values) and NaN limits accepted."""
    for limits, why in (((np.full((2, 2), -3.0), np.full((2, 2), 3.0)), r"joint_limits lower: expected shape \(4,\)"),
                        ((np.full(4, np.nan), np.full(4, 3.0)), "joint_limits lower: non-finite"),
                        ((np.full(4, -3.0), np.full(4, 1e200)), "joint_limits upper: value 1e\\+200 at index"),
                        (np.zeros(4), r"joint_limits: expected \(lower, upper\)")):
        with pytest.raises(ParameterError, match=f"^{why}"):
            plan(eqs, goal(eqs), joint_limits=limits)


def test_the_allegro_hand_turns_its_sphere():
    """The Allegro hand (URDF kinematics in CasADi) turns the sphere by 0.05 rad about z through
    equilibria inside friction cones of 1.0 and the URDF's joint limits."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eqs = EquilibriumEquations(F.examples.load("allegro-sphere"))
    g = eqs.pose_ref.copy()
    g[:3, :3] = rot_z(0.05) @ g[:3, :3]
    out = plan(eqs, g, friction=1.0, time_limit=60)
    assert out.solved and out.residuals.max() <= out.tolerance and out.margins.min() >= 0
    lo, hi = eqs.grasp.hand.model.lowerPositionLimit, eqs.grasp.hand.model.upperPositionLimit
    assert all(np.all(e.q >= lo) and np.all(e.q <= hi) for e in out.equilibria)
    assert np.abs(out.equilibria[-1].pose - g).max() < 1e-6


def test_an_exact_solution_is_reported_only_when_every_state_verifies(eqs):
    """OMPL's word is checked: a path whose states are off the manifold (here, a state moved off
    it by hand) or outside a cone is not reported solved."""
    from fundamental.manifold import planning as P

    chart = P._Chart(eqs, [eqs.command], eqs.reference().inputs)
    valid = P._Validity(eqs, chart, None, None)
    on = chart.encode(eqs.reference())
    off = on.copy()
    off[0] += 0.05  # the object moved, the hand not: the springs pull, the residual is large
    good = P._result(eqs, chart, valid, [on, on], "Exact solution", 0.0, 1e-8)
    bad = P._result(eqs, chart, valid, [on, off], "Exact solution", 0.0, 1e-8)
    assert good.solved and good.residuals.max() <= 1e-8
    assert not bad.solved and bad.status.startswith("unverified") and bad.residuals.max() > 1e-8
    assert not P._result(eqs, chart, valid, [], "Exact solution", 0.0, 1e-8).solved
