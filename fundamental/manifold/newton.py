"""Newton's method on the equilibrium manifold, with the FGM as its Jacobian (docs/theory/manifold.md).

``solve`` finds the equilibrium at given inputs from a start (by default the reference): each
step solves FGM dz = -r and moves the object on its group, the joints and synergies in their
spaces. ``hold`` finds the equilibrium where the object sits at a given pose, the inputs
changing as little as possible (a minimum-norm Newton step in the inputs too): the corrector of
compliance regulation and the goal of a planned motion.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..errors import AccuracyWarning, ConvergenceError, ParameterError
from .equations import Equilibrium, EquilibriumEquations

MAX_ITERATIONS = 30
CONDITION_LIMIT = 1e12  # an FGM this ill-conditioned has no reliable Newton step


def tolerance(eqs: EquilibriumEquations, tol: float | None) -> float:
    """The residual tolerance: ``tol``, or 1e-10 times the grasp's force scale (the preload, the
    reference load and 1, whichever is largest)."""
    if tol is not None:
        if not tol > 0:
            raise ParameterError(f"tolerance must be positive, got {tol}")
        return float(tol)
    return 1e-10 * max(1.0, float(np.abs(eqs.f_ref).max(initial=0.0)), float(np.abs(eqs.w_ref).max(initial=0.0)))


def _refuse(eqs, history, why):
    trail = ", ".join(f"{r:.2e}" for r in history)
    raise ConvergenceError(f"{eqs.grasp.name}: no equilibrium reached: {why}; residual per iteration [{trail}]",
                           history)


def condition(A) -> tuple:
    """(LU factors, LAPACK's estimate of the 1-norm condition number) of a square matrix: one
    factorization serves the step and the accuracy check (an SVD would cost ten solves)."""
    import scipy.linalg as sl

    lu = sl.lu_factor(A, check_finite=False)
    rcond, info = sl.lapack.dgecon(lu[0], np.abs(A).sum(axis=0).max(), norm="1")
    return lu, (1 / rcond if rcond > 0 and info == 0 else np.inf)


def _newton_step(eqs, A, r, history):
    import scipy.linalg as sl

    lu, cond = condition(A)
    if not cond < CONDITION_LIMIT:
        _refuse(eqs, history, f"the FGM is singular here (condition {cond:.1e}): a singular grasp, or a fold of "
                              f"the manifold")
    return -sl.lu_solve(lu, r, check_finite=False)


def solve(eqs: EquilibriumEquations, inputs: dict | None = None, start: Equilibrium | None = None,
          tol: float | None = None, max_iterations: int = MAX_ITERATIONS) -> Equilibrium:
    """The equilibrium at ``inputs`` (variations from the reference) by Newton's method from
    ``start`` (default: the reference). A step that raises the residual is halved (up to eight
    times). Returns the Equilibrium with its residual history (quadratic convergence shows as
    the exponent doubling per iteration).

    Raises:
        ParameterError: unknown, mis-sized or non-finite inputs.
        ConvergenceError: no convergence in ``max_iterations``, or a singular FGM on the way (the
            message gives the residual per iteration).
    """
    tol = tolerance(eqs, tol)
    x = eqs.check_inputs(inputs if inputs is not None else (start.inputs if start else None))
    eq = (start or eqs.reference()).with_inputs(**x)
    history = []
    v = eqs.evaluate(eq)
    for _ in range(max_iterations + 1):
        res = float(np.abs(v["r"]).max())
        history.append(res)
        if not np.isfinite(res):
            _refuse(eqs, history, "the residual is not finite")
        if res <= tol:
            return _finish(eqs, eq, v, history)
        if len(history) > max_iterations:
            break
        dz = _newton_step(eqs, v["A"], v["r"], history)
        for _ in range(9):  # backtracking: the full step first
            trial = eqs.step(eq, dz)
            vt = eqs.evaluate(trial)
            if np.abs(vt["r"]).max() < res or np.abs(vt["r"]).max() <= tol:
                break
            dz = dz / 2
        eq, v = trial, vt
    _refuse(eqs, history, f"not converged in {max_iterations} iterations (tolerance {tol:.1e})")


def _finish(eqs, eq, v, history) -> Equilibrium:
    cond = float(condition(v["A"])[1])
    if cond * np.finfo(float).eps > 1e-6:
        warnings.warn(f"{eqs.grasp.name}: the FGM at this equilibrium has condition {cond:.1e}: its neighbours "
                      f"and maps are accurate to about {cond * np.finfo(float).eps:.0e} only", AccuracyWarning,
                      stacklevel=3)
    return dataclasses.replace(eq, forces=v["f"], torques=v["tau"], residual=history[-1], history=history,
                               condition=cond)


def check_equilibrium(eqs: EquilibriumEquations, eq: Equilibrium, tol: float | None = None, what="start"):
    """Refuse a state that is not an equilibrium at its inputs (ParameterError with the residual)."""
    tol = tolerance(eqs, tol)
    v = eqs.evaluate(eq)
    res = float(np.abs(v["r"]).max())
    if not res <= 1e3 * tol:
        worst = int(np.argmax(np.abs(v["r"])))
        raise ParameterError(f"{eqs.grasp.name}: the {what} is not an equilibrium: residual {res:.2e} (row {worst}, "
                             f"of {[n for n, _ in eqs.rows]}) against a tolerance {1e3 * tol:.1e}; solve it first")
    return v


def hold(eqs: EquilibriumEquations, pose: np.ndarray, start: Equilibrium, controls: list | None = None,
         tol: float | None = None, max_iterations: int = MAX_ITERATIONS, keep_forces: bool = False) -> Equilibrium:
    """The equilibrium with the object at ``pose`` (4 x 4), reached by changing the inputs named in
    ``controls`` (default: the command and p) from ``start``'s: Newton on [r; log(pose^-1 g)] = 0
    in (unknowns, controls). Of the steps that solve it, each takes the shortest one or, with
    ``keep_forces``, the one that keeps the contact forces nearest the start's (the squeeze
    survives a large motion). A pose too far for one Newton iteration is approached along the
    geodesic from the start's pose, in 2, 4, ... 64 stages.

    Raises:
        ConvergenceError: the controls cannot put the object there (the message says how far).
    """
    import pinocchio as pin

    rel = pin.SE3(*_split(np.linalg.solve(start.pose, np.asarray(pose, dtype=float))))
    xi = pin.log6(rel)
    for stages in (1, 2, 4, 8, 16, 32, 64):
        eq = start
        try:
            for k in range(1, stages + 1):
                step = pin.exp6(xi * (k / stages)).homogeneous
                eq = _hold(eqs, start.pose @ step, eq, controls, tol, max_iterations,
                           start.forces if keep_forces else None)
            return eq
        except ConvergenceError as e:
            failure = e
    raise failure


def _split(g):
    return g[:3, :3], g[:3, 3]


def _hold(eqs, pose, start, controls, tol, max_iterations, forces=None) -> Equilibrium:
    tol = tolerance(eqs, tol)
    names = [n for n, _ in eqs.inputs]
    controls = controls or [n for n in names if n != "w_e"]
    cols = _columns(eqs, controls)
    target = np.asarray(pose, dtype=float)
    eq, history = start, []
    n_z = eqs.n_unknowns
    for _ in range(max_iterations + 1):
        v = eqs.evaluate(eq)
        err = eqs.twist(target, eq.pose)  # from the target to the current pose: first order is enough
        res = max(float(np.abs(v["r"]).max()), float(np.abs(err).max()) * _scale(eqs))
        history.append(res)
        if res <= tol:
            return _finish(eqs, eq, v, history)
        if len(history) > max_iterations or not np.isfinite(res):
            break
        top = np.hstack([v["A"], v["B"][:, cols]])
        bottom = np.hstack([np.eye(eqs.n_w, n_z), np.zeros((eqs.n_w, len(cols)))])
        soft = None if forces is None else \
            (np.hstack([v["F"], np.zeros((v["F"].shape[0], len(cols)))]), v["f"] - forces)
        step = _constrained_step(np.vstack([top, bottom]), np.concatenate([v["r"], err]), soft)
        x = eqs.input_vector(eq.inputs)
        x[cols] += step[n_z:]
        eq = eqs.step(eq, step[:n_z]).with_inputs(**eqs.input_dict(x))
    _refuse(eqs, history, f"the controls {controls} do not hold the object at that pose")


def _constrained_step(H, h, soft=None) -> np.ndarray:
    """The step s with H s = -h: the shortest, or (``soft`` = (F, e)) the one nearest F s = -e,
    the rest of its freedom spent on shortness (a null-space solution)."""
    s = -np.linalg.lstsq(H, h, rcond=None)[0]
    if soft is None:
        return s
    F, e = soft
    _, sv, Vt = np.linalg.svd(H)
    N = Vt[int(np.sum(sv > sv[0] * 1e-12)):].T
    if N.shape[1] == 0:
        return s
    small = 1e-6 * np.abs(F).max(initial=1.0)
    y = -np.linalg.lstsq(np.vstack([F @ N, small * N]), np.concatenate([F @ s + e, small * s]), rcond=None)[0]
    return s + N @ y


def _scale(eqs) -> float:
    """Pose errors in the residual's units: the contact stiffness times a unit displacement."""
    return float(np.abs(np.diag(eqs.params["K_c"])).max())


def _columns(eqs, controls) -> list:
    """The indices of the named inputs in the stacked input vector."""
    out, at = [], 0
    names = [n for n, _ in eqs.inputs]
    for c in controls:
        if c not in names:
            raise ParameterError(f"{eqs.grasp.name}: unknown control {c!r}; inputs are {names}")
    for n, k in eqs.inputs:
        if n in controls:
            out += list(range(at, at + k))
        at += k
    return out
