"""Statuses that verify themselves (manifold.newton): ``hold`` refuses a pose that is not a finite
rigid transform and reports only a hold whose residual, recomputed, is small and whose pose is
the one asked for; Newton's tolerance is relative to the forces present, so the same equilibrium
in other units (stiffness, preload and load times 1e-4 ... 1e8) converges to the same state, and
an equilibrium under a large load is not called unconverged. The states are checked against the
object's equilibrium G f + w = 0 evaluated directly with numpy, and against each other."""

import copy
import dataclasses

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ConvergenceError, ParameterError
from fundamental.manifold import EquilibriumEquations, hold, solve
from fundamental.manifold import newton as N
from fundamental.robots import kinematics as K
from fundamental.robots.hands import rot_z

LOAD = np.array([0.3, -0.2, 0.01])


def in_units(s: float, preload: bool = True):
    """The precision grasp with its stiffnesses (and, with ``preload``, its preload) times s."""
    g = copy.deepcopy(F.examples.load("precision-grasp"))
    g.contacts = [dataclasses.replace(c, stiffness=np.asarray(c.stiffness, dtype=float) * s,
                                      preload=None if c.preload is None or not preload
                                      else tuple(np.asarray(c.preload, dtype=float) * s))
                  for c in g.contacts]
    g.joint_stiffness = np.asarray(g.joint_stiffness, dtype=float) * s
    return EquilibriumEquations(g)


def object_balance(eqs, eq) -> float:
    """|G f + w_0 + w_e| / |w_0 + w_e| by numpy: the object row of the equilibrium, with the load
    fixed in the object frame (the precision grasp's) and the forces as returned."""
    w = eqs.w_ref + eq.inputs["w_e"]
    return float(np.abs(eqs.params["G"] @ eq.forces + w).max() / np.abs(w).max())


@pytest.fixture(scope="module")
def unit():
    return in_units(1.0)


@pytest.mark.parametrize("s", [1e-4, 1e4, 1e8])
def test_the_same_equilibrium_in_other_units_converges_to_the_same_state(unit, s):
    """Stiffness, preload and load times s: the displacements are the same, the forces s times.
    With the old absolute floor (1e-10 N) the 1e-4 grasp stopped at a relative 1e-6."""
    ref = solve(unit, {"w_e": LOAD})
    other = in_units(s)
    eq = solve(other, {"w_e": s * LOAD})
    assert np.abs(other.coordinates(eq) - unit.coordinates(ref)).max() < 1e-9
    assert np.abs(eq.forces / s - ref.forces).max() < 1e-9 * np.abs(ref.forces).max()
    assert object_balance(other, eq) < 1e-9


def test_a_large_load_on_a_stiff_grasp_is_converged_not_refused():
    """Stiffness 1e9, load 3e7 N, preload 1 N: Newton reaches a residual of about 1e-6 N, a
    relative 4e-14 (round-off); the old tolerance, 2e-10 N from the preload alone, called it
    unconverged after 30 iterations. The state balances the object to 1e-12 of the load."""
    eqs = in_units(1e8, preload=False)
    eq = solve(eqs, {"w_e": 1e8 * LOAD})
    assert eq.residual <= N.RELATIVE_TOL * 3e7
    assert object_balance(eqs, eq) < 1e-12
    v = eqs.evaluate(eq)  # the residual recomputed at the returned state
    assert np.abs(v["r"]).max() == pytest.approx(eq.residual, rel=1e-6, abs=1e-300)


def test_an_unconverged_final_state_is_never_reported(unit, monkeypatch):
    """_finish recomputes the residual at the state it returns: if that state is off the manifold
    (here, moved after the loop), it is refused, not reported converged."""
    real = unit._evaluate  # what the solvers' loops call (the state checked once, at the start)
    calls = []

    def stale(eq, x=None):  # the loop sees a converged residual, the final check the truth
        out = real(eq, x)
        calls.append(1)
        return {**out, "r": out["r"] * 0.0} if len(calls) == 1 else out

    start = unit.reference()
    monkeypatch.setattr(unit, "_evaluate", stale)
    with pytest.raises(ConvergenceError, match="recomputed at the final state"):
        solve(unit, {"w_e": LOAD}, start=start)


def rigid(eqs, angle=0.05, dx=0.01):
    g = eqs.pose_ref.copy()
    return g @ K.pose(rot_z(angle), [dx, 0.0, 0.0])


@pytest.mark.parametrize("make, why", [
    (lambda g: np.full((4, 4), np.nan), "non-finite value nan"),
    (lambda g: np.where(np.eye(4) > 0, np.inf, 0.0), "non-finite value inf"),
    (lambda g: g @ np.diag([1.0, 1.0, -1.0, 1.0]), "determinant -1"),
    (lambda g: g @ np.diag([2.0, 1.0, 1.0, 1.0]), "not orthonormal"),
    (lambda g: np.vstack([g[:3], [0.0, 0.0, 1.0, 1.0]]), r"ends with the row \(0, 0, 0, 1\)"),
    (lambda g: g[:3], r"expected shape \(4, 4\)"),
    (lambda g: g > 0, "booleans"),
    (lambda g: g @ K.pose(np.array([[1.0, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])),
     "is planar"),
])
def test_hold_refuses_a_pose_that_is_not_a_rigid_transform(unit, make, why):
    """These used to return the start with residual 0.0, as if the object were held there."""
    with pytest.raises(ParameterError, match=why) as e:
        hold(unit, make(rigid(unit)), unit.reference())
    assert str(e.value).startswith("pose")


def test_a_reported_hold_is_at_the_pose_and_on_the_manifold(unit):
    """The pose reached is the one asked for (its twist from it below 1e-12) and the object
    balances, by numpy; the residual field is the recomputed one."""
    target = rigid(unit)
    eq = hold(unit, target, unit.reference())
    assert np.abs(unit.twist(target, eq.pose)).max() < 1e-11
    assert object_balance(unit, eq) < 1e-9
    assert np.abs(unit.evaluate(eq)["r"]).max() <= eq.residual + 1e-300


def test_hold_checks_its_other_arguments_by_name(unit):
    ref, target = unit.reference(), rigid(unit)
    for kwargs, name in ((dict(controls="q_r"), "controls"), (dict(controls=[]), "controls"),
                         (dict(tol=-1.0), "tol"), (dict(max_iterations=0), "max_iterations"),
                         (dict(max_iterations=10**9), "max_iterations"), (dict(keep_forces=1), "keep_forces")):
        with pytest.raises(ParameterError) as e:
            hold(unit, target, ref, **kwargs)
        assert str(e.value).startswith(name), kwargs
    with pytest.raises(ParameterError, match="^start: expected an Equilibrium"):
        hold(unit, target, None)
    with pytest.raises(ParameterError, match="^max_iterations"):
        solve(unit, {"w_e": LOAD}, max_iterations=2.0)
