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

from .. import checks
from ..checks import arguments
from ..core.tolerance import TINY
from ..errors import AccuracyWarning, ConvergenceError, ParameterError
from .equations import Equilibrium, EquilibriumEquations

MAX_ITERATIONS = 30
MOST_ITERATIONS = 1000  # the most a caller may ask for: each iteration is one factorization
CONDITION_LIMIT = 1e12  # an FGM this ill-conditioned has no reliable Newton step
RELATIVE_TOL = 1e-10  # the default residual tolerance, relative to the forces present
RIGID_TOL = 1e-9  # a pose's rotation may be off orthonormal by this much (round-off of products)


@arguments()
def force_scale(eqs: EquilibriumEquations, v: dict, inputs: dict) -> float:
    """The scale of the forces the residual sums at a state: the preload and the reference load,
    the external wrench, the contact forces f = f_0 + K_c d and the torques J^T f that balance the
    springs there. A residual is small only against these: under a load of 1e4 N a residual of
    1e-8 N is converged, under 1e-4 N it is not (the same equilibrium in other units)."""
    terms = [eqs.f_ref, eqs.w_ref, inputs.get("w_e", np.zeros(0)), v["f"], v["tau"]]
    return float(max(np.abs(t).max(initial=0.0) for t in terms))


def tolerance(eqs: EquilibriumEquations, tol: float | None, v: dict | None = None, inputs: dict | None = None) -> float:
    """The residual tolerance: ``tol`` (absolute, in the residual's force units), or
    ``RELATIVE_TOL`` times the scale of the forces present (``force_scale`` at the state whose
    evaluation ``v`` is given, at its ``inputs``; the preload and the reference load without
    one); never zero."""
    if tol is not None:
        return checks.positive(tol, "tol")
    if v is None:
        scale = max(np.abs(eqs.f_ref).max(initial=0.0), np.abs(eqs.w_ref).max(initial=0.0))
    else:
        scale = force_scale(eqs, v, inputs or {})
    return RELATIVE_TOL * max(float(scale), TINY)


@arguments()
def check_pose(eqs: EquilibriumEquations, pose, name: str = "pose") -> np.ndarray:
    """``pose`` as a rigid transform of the object: a finite 4 x 4 array whose rotation is
    orthonormal with determinant +1 (to ``RIGID_TOL``) and last row (0, 0, 0, 1); in the plane
    of a planar grasp (a turn about z, at the reference's height).

    Raises:
        ParameterError: naming ``name`` and what is wrong.
    """
    g = checks.rigid_transform(pose, name, RIGID_TOL)
    R = g[:3, :3]
    if eqs.planar:
        tilt = max(float(np.abs(R[2, :2]).max()), float(np.abs(R[:2, 2]).max()),
                   abs(g[2, 3] - eqs.pose_ref[2, 3]))
        if tilt > RIGID_TOL:
            raise ParameterError(f"{name}: {eqs.grasp.name} is planar: the pose must turn about z and stay at "
                                 f"z = {eqs.pose_ref[2, 3]:g} (off by {tilt:.1e})")
    return g


def _largest(*parts) -> float:
    """The largest magnitude of the parts, NaN if any entry is NaN (Python's max would drop it)."""
    return float(np.max(np.abs(np.concatenate([np.ravel(p) for p in parts]))))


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


@arguments()
def solve(eqs: EquilibriumEquations, inputs: dict | None = None, start: Equilibrium | None = None,
          tol: float | None = None, max_iterations: int = MAX_ITERATIONS) -> Equilibrium:
    """The equilibrium at ``inputs`` (variations from the reference) by Newton's method from
    ``start`` (default: the reference). A step that raises the residual is halved (up to eight
    times). Returns the Equilibrium with its residual history (quadratic convergence shows as
    the exponent doubling per iteration). Converged means the residual, recomputed at the state
    returned, is finite and within the tolerance (``tolerance``: by default relative to the
    forces present there).

    Raises:
        ParameterError: unknown, mis-sized or non-finite inputs; a bad start, tol or
            max_iterations.
        ConvergenceError: no convergence in ``max_iterations``, or a singular FGM on the way (the
            message gives the residual per iteration).
    """
    max_iterations = checks.count(max_iterations, "max_iterations", most=MOST_ITERATIONS)
    if tol is not None:
        tol = checks.positive(tol, "tol")
    if start is not None:
        eqs.check_state(start, "start")
    x = eqs.check_inputs(inputs if inputs is not None else (start.inputs if start else None))
    eq = (start or eqs.reference()).with_inputs(**x)
    history = []
    v = eqs._evaluate(eq)
    for _ in range(max_iterations + 1):
        res = _largest(v["r"])
        history.append(res)
        if not np.isfinite(res):
            _refuse(eqs, history, "the residual is not finite")
        limit = tolerance(eqs, tol, v, x)
        if res <= limit:
            return _finish(eqs, eq, history, tol)
        if len(history) > max_iterations:
            break
        dz = _newton_step(eqs, v["A"], v["r"], history)
        for _ in range(9):  # backtracking: the full step first
            trial = eqs._step(eq, dz)
            vt = eqs._evaluate(trial)
            rt = _largest(vt["r"])
            if rt < res or rt <= tolerance(eqs, tol, vt, x):
                break
            dz = dz / 2
        eq, v = trial, vt
    _refuse(eqs, history, f"not converged in {max_iterations} iterations (tolerance {limit:.1e})")


def _finish(eqs, eq, history, tol, target=None) -> Equilibrium:
    """The converged state, verified: the residual recomputed there is finite and within the
    tolerance at that state and, for ``hold``, the object is at the ``target`` pose."""
    v = eqs._evaluate(eq)
    res = _largest(v["r"])
    limit = tolerance(eqs, tol, v, eq.inputs)
    if not res <= limit:
        _refuse(eqs, history + [res], f"the residual recomputed at the final state is {res:.2e}, above the "
                                      f"tolerance {limit:.1e}")
    if target is not None:
        err = _largest(eqs._twist(target, eq.pose)) * _scale(eqs)
        if not err <= limit:
            _refuse(eqs, history + [err], f"the object is not at the pose asked for (pose error {err:.2e} in force "
                                          f"units, tolerance {limit:.1e})")
        res = max(res, err)
    cond = float(condition(v["A"])[1])
    if cond * np.finfo(float).eps > 1e-6:
        warnings.warn(f"{eqs.grasp.name}: the FGM at this equilibrium has condition {cond:.1e}: its neighbours "
                      f"and maps are accurate to about {cond * np.finfo(float).eps:.0e} only", AccuracyWarning,
                      stacklevel=3)
    return dataclasses.replace(eq, forces=v["f"], torques=v["tau"], residual=res, history=history, condition=cond)


def check_equilibrium(eqs: EquilibriumEquations, eq: Equilibrium, tol: float | None = None, what="start"):
    """Refuse a state that is not an equilibrium at its inputs (ParameterError with the residual),
    or not a state of the grasp (``EquilibriumEquations.check_state``)."""
    eqs.check_state(eq, what)
    v = eqs._evaluate(eq)
    limit = 1e3 * tolerance(eqs, tol, v, eq.inputs)
    res = _largest(v["r"])
    if not res <= limit:
        worst = int(np.nanargmax(np.abs(v["r"]))) if np.any(np.isfinite(v["r"])) else 0
        raise ParameterError(f"{what}: {eqs.grasp.name}: not an equilibrium: residual {res:.2e} (row {worst}, "
                             f"of {[n for n, _ in eqs.rows]}) against a tolerance {limit:.1e}; solve it first")
    return v


@arguments()
def hold(eqs: EquilibriumEquations, pose: np.ndarray, start: Equilibrium, controls: list | None = None,
         tol: float | None = None, max_iterations: int = MAX_ITERATIONS, keep_forces: bool = False) -> Equilibrium:
    """The equilibrium with the object at ``pose`` (4 x 4), reached by changing the inputs named in
    ``controls`` (default: the command and p) from ``start``'s: Newton on [r; log(pose^-1 g)] = 0
    in (unknowns, controls). Of the steps that solve it, each takes the shortest one or, with
    ``keep_forces``, the one that keeps the contact forces nearest the start's (the squeeze
    survives a large motion). A pose too far for one Newton iteration is approached along the
    geodesic from the start's pose, in 2, 4, ... 64 stages. The state returned is verified: its
    residual recomputed, and its pose the one asked for.

    Raises:
        ParameterError: a pose that is not a finite rigid transform (``check_pose``), a bad
            start, control, tol, max_iterations or keep_forces.
        ConvergenceError: the controls cannot put the object there (the message says how far).
    """
    import pinocchio as pin

    pose = check_pose(eqs, pose)
    eqs.check_state(start, "start")
    keep_forces = checks.flag(keep_forces, "keep_forces")
    max_iterations = checks.count(max_iterations, "max_iterations", most=MOST_ITERATIONS)
    if tol is not None:
        tol = checks.positive(tol, "tol")
    if controls is not None:
        _columns(eqs, controls)
    rel = pin.SE3(*_split(np.linalg.solve(start.pose, pose)))
    xi = pin.log6(rel)
    for stages in (1, 2, 4, 8, 16, 32, 64):
        eq = start
        try:
            for k in range(1, stages + 1):
                step = pin.exp6(xi * (k / stages)).homogeneous
                eq = _hold(eqs, start.pose @ step, eq, controls, tol, max_iterations,
                           start.forces if keep_forces else None)
            return _finish(eqs, eq, eq.history, tol, target=pose)
        except ConvergenceError as e:
            failure = e
    raise failure


def _split(g):
    return g[:3, :3], g[:3, 3]


def _hold(eqs, pose, start, controls, tol, max_iterations, forces=None) -> Equilibrium:
    names = [n for n, _ in eqs.inputs]
    controls = controls or [n for n in names if n != "w_e"]
    cols = _columns(eqs, controls)
    target = np.asarray(pose, dtype=float)
    eq, history = start, []
    n_z = eqs.n_unknowns
    for _ in range(max_iterations + 1):
        v = eqs._evaluate(eq)
        err = eqs._twist(target, eq.pose)  # from the target to the current pose: first order is enough
        res = max(_largest(v["r"]), _largest(err) * _scale(eqs)) if np.all(np.isfinite(err)) else float("nan")
        history.append(res)
        if not np.isfinite(res):
            break
        if res <= tolerance(eqs, tol, v, eq.inputs):
            return _finish(eqs, eq, history, tol, target=target)
        if len(history) > max_iterations:
            break
        top = np.hstack([v["A"], v["B"][:, cols]])
        bottom = np.hstack([np.eye(eqs.n_w, n_z), np.zeros((eqs.n_w, len(cols)))])
        soft = None if forces is None else \
            (np.hstack([v["F"], np.zeros((v["F"].shape[0], len(cols)))]), v["f"] - forces)
        step = _constrained_step(np.vstack([top, bottom]), np.concatenate([v["r"], err]), soft)
        x = eqs.input_vector(eq.inputs)
        x[cols] += step[n_z:]
        eq = eqs._step(eq, step[:n_z]).with_inputs(**eqs.input_dict(x))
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
    if isinstance(controls, str) or not isinstance(controls, (list, tuple)) or not controls:
        raise ParameterError(f"controls: expected a non-empty list of input names from {names}, got "
                             f"{type(controls).__name__} {controls!r:.60}")
    for c in controls:
        if c not in names:
            raise ParameterError(f"{eqs.grasp.name}: unknown control {c!r}; inputs are {names}")
    for n, k in eqs.inputs:
        if n in controls:
            out += list(range(at, at + k))
        at += k
    return out
