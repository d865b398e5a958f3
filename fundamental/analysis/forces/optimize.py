"""Contact-force optimization over a force set (docs/theory/forces.md).

Objectives: ``margin`` (maximize the smallest margin t: an LP or an SOCP), ``min_norm``
(minimize ||f||^2 with every margin >= 0: a QP or an SOCP with a quadratic objective),
``barrier`` (``barrier.barrier``), or a linear objective on z. Every answer is checked against
its constraints before it is returned (``result.verify``).
"""

from __future__ import annotations

import warnings

import numpy as np

from ... import checks
from ...checks import arguments
from ...core.tolerance import ACCURACY_RTOL, FEASIBILITY_RTOL
from ...errors import AccuracyWarning, ModelError, ParameterError
from .barrier import BARRIER_EPS, barrier
from .constraints import Constraints, constraints
from .result import ForceResult, verify
from .sets import ForceSet, compliant_set, rigid_set
from .solvers import casadi_qp, ipopt, socp

OBJECTIVES = ("margin", "min_norm", "barrier")


SOLVERS = ("clarabel", "ipopt", "daqp", "qpoases", "highs")
#: Clarabel's tolerances for a second solve when the first point's value is estimated less
#: accurate than ACCURACY_RTOL (its default 1e-8 are absolute: at a friction of 1e-9 the push is
#: 5e-10 of the force scale); 1e-12 stalls (AlmostSolved) where 1e-10 still converges
REFINED_TOL = 1e-10
CONIC = ("clarabel", "ipopt")


@arguments()
def default_solver(cone: str, objective: str) -> str:
    """Clarabel for exact cones; DAQP for a QP over pyramids, HiGHS for an LP."""
    if cone == "exact":
        return "clarabel"
    return "daqp" if objective == "min_norm" else "highs"


def _check_set(fs):
    """A force set of consistent shapes and finite numbers (a NaN load is an input error)."""
    if not isinstance(fs, ForceSet):
        raise ParameterError(f"fs: expected a ForceSet (rigid_set, compliant_set, with_columns), "
                             f"got {type(fs).__name__}")
    for field in ("a", "B", "C", "d"):  # real numbers: a boolean or complex set is not converted
        checks.real_array(getattr(fs, field), f"force set {fs.name!r}: {field}", finite=False)
    n, nz = fs.a.shape[0], fs.B.shape[1]
    shapes = {"a": (fs.a.shape, (n,)), "B": (fs.B.shape, (n, nz)), "C": (fs.C.shape, (fs.d.shape[0], nz)),
              "d": (fs.d.shape, (fs.C.shape[0],))}
    for field, (got, want) in shapes.items():
        if got != want:
            raise ParameterError(f"force set {fs.name!r}: {field} has shape {got}, expected {want}")
    for field in ("a", "B", "C", "d"):
        v = getattr(fs, field)
        if not np.all(np.isfinite(v)):
            raise ParameterError(f"force set {fs.name!r}: {field} (the load or the set) has non-finite values")


def _scaled(fs, cons, s: float):
    """The same problem in units of ``s`` newtons: margins, forces and z divide by s, so that the
    solvers' absolute tolerances mean the same at 10 N as at 50 kN."""
    return (ForceSet(fs.name, fs.a / s, fs.B, fs.C, fs.d / s, fs.E, fs.R_f),
            Constraints(cons.G, cons.h / s, [(c0, h0 / s, T) for c0, h0, T in cons.socs], cons.labels, cons.units))


@arguments()
def optimize(fs, contacts, objective: str = "margin", cone: str = "exact", facets: int = 4,
             solver: str | None = None, linear=None) -> ForceResult:
    """Optimize over a force set.

    The problem is solved in units of its own force scale (the largest load, reference force or
    bound), so that exact cones and pyramids agree on feasibility at any load. A ``margin``
    optimum below zero means no force satisfies every constraint: the status is ``infeasible``
    and ``value`` / ``margin`` report how far (the best smallest margin).

    Args:
        fs: the force set (``rigid_set``, ``compliant_set``, ``with_columns``).
        contacts: the contacts of f, in order (``HumanoidContact``).
        objective: ``margin``, ``min_norm`` or ``barrier``.
        cone: ``exact`` (second-order cones), ``inner`` or ``outer`` (pyramids of ``facets`` facets).
        facets: facets of a pyramid (3 to ``MAX_FACETS``).
        solver: one of ``SOLVERS``: ``clarabel``, ``ipopt`` (exact cones or pyramids), ``daqp``,
            ``qpoases``, ``highs`` (pyramids); default ``default_solver(cone, objective)``.
        linear: a vector c: maximize c . z instead (every margin >= 0).

    Returns:
        The ForceResult, its point checked against the constraints.

    Raises:
        ParameterError: an unknown objective, cone or solver, a solver that cannot take the
            problem, a bad facet count, a non-finite load, bound or linear objective.
    """
    res = _optimize(fs, contacts, objective, cone, facets, solver, linear)
    if res.status == "inaccurate" and solver is None and res.solver != "clarabel":
        # the default QP/LP solver's point failed the check (DAQP can report success on an
        # infeasible problem): the conic solver decides, and the detail says so
        second = _optimize(fs, contacts, objective, cone, facets, "clarabel", linear)
        second.detail = f"{res.solver}'s point failed the check ({res.detail}); solved again by clarabel. " + second.detail
        return second
    return res


def _optimize(fs, contacts, objective, cone, facets, solver, linear) -> ForceResult:
    """``optimize`` with one solver."""
    if linear is None and (not isinstance(objective, str) or objective not in OBJECTIVES):
        raise ParameterError(f"objective must be one of {OBJECTIVES} (or pass linear=c), got {objective!r}")
    if solver is not None and (not isinstance(solver, str) or solver not in SOLVERS):
        raise ParameterError(f"unknown solver {solver!r}; solvers are {SOLVERS}")
    _check_set(fs)
    cons = constraints(contacts, fs.a.size, cone, facets)
    name = "linear" if linear is not None else objective
    solver = solver or default_solver(cone, name)
    if cone == "exact" and solver not in CONIC:
        raise ParameterError(f"exact cones need a conic solver {CONIC}; got {solver!r}")
    label = cone if cone == "exact" else f"{cone} {facets}-facet"
    if objective == "barrier" and linear is None:  # the barrier's eps is in newtons: no rescaling
        # Newton from the max-margin point (strictly inside when anything is): from far outside,
        # damped steps crawl through the cones' curvature and may not arrive in 100 iterations
        centre = _optimize(fs, contacts, "margin", cone, facets, None, None)
        start = centre.z if centre.ok and centre.margin is not None and centre.margin > BARRIER_EPS else None
        return verify(barrier(fs, cons, label, start=start), fs, cons)
    nz = fs.n_z
    if linear is not None:
        c = checks.real_array(linear, "linear objective", finite=False)
        if c.shape != (nz,) or not np.all(np.isfinite(c)):
            raise ParameterError(f"linear objective: expected {nz} finite coefficients, got shape {c.shape}")
    scale = max(1.0, *(float(np.abs(v).max()) for v in (fs.a, fs.d, cons.h) if v.size))
    sfs, scons = _scaled(fs, cons, scale)
    if linear is not None:
        P_z, q_z, t_mode = np.zeros((nz, nz)), np.concatenate([-c, [0.0]]), "zero"
    elif objective == "margin":
        P_z, q_z, t_mode = np.zeros((nz, nz)), np.concatenate([np.zeros(nz), [-1.0]]), "free"
    else:  # min ||a + B z||^2
        P_z, q_z, t_mode = sfs.B.T @ sfs.B, np.concatenate([sfs.B.T @ sfs.a, [0.0]]), "zero"
    # the smallest force the constraints resolve: the force scale in the smallest margin's unit
    # (mu, for a friction cone of mu < 1): a value is accurate to ACCURACY_RTOL of itself plus that
    resolution = scale * float(cons.unit.min(initial=1.0))
    floor = {"margin": resolution, "min_norm": resolution**2}.get(name, resolution * float(np.abs(c).sum())
                                                                   if linear is not None else resolution)
    res = _result(fs, cons, sfs, scons, P_z, q_z, t_mode, solver, name, label, scale, c if linear is not None else None)
    if res.ok and res.accuracy is not None and res.accuracy > ACCURACY_RTOL * (abs(res.value) + floor) \
            and solver == "clarabel":  # again to tighter tolerances: Clarabel's 1e-8 are absolute
        again = _result(fs, cons, sfs, scons, P_z, q_z, t_mode, solver, name, label, scale,
                        c if linear is not None else None, tol=REFINED_TOL)
        if again.ok and again.accuracy is not None and again.accuracy < res.accuracy:
            res = again
    if res.ok and res.accuracy is not None and res.accuracy > ACCURACY_RTOL * (abs(res.value) + floor):
        res.status = "inaccurate"
        res.detail = (f"the value {res.value:.6g} is estimated accurate to {res.accuracy:.2e} only, more than "
                      f"{ACCURACY_RTOL:g} of it (its smallest margins are {resolution / scale:.3g} of the {scale:.3g} N "
                      "force scale, near double precision); the point satisfies its constraints and is kept")
        warnings.warn(f"force optimization ({fs.name} set, {label} cones, {name}): {res.detail}", AccuracyWarning,
                      stacklevel=4)
    if name == "margin" and res.ok and res.value < -FEASIBILITY_RTOL * resolution:
        res.status = "infeasible"
        res.detail = (f"the largest smallest margin is {res.value:.6g} N < 0: no force satisfies every "
                      f"constraint (the best point is kept in z, f)")
    return res


def _result(fs, cons, sfs, scons, P_z, q_z, t_mode, solver, name, label, scale, c, tol=None) -> ForceResult:
    """One solve of the scaled problem, its point in newtons, its value and accuracy, verified."""
    out = _solve(sfs, scons, P_z, q_z, t_mode, solver, name, tol)
    res = ForceResult(out.status, fs.name, label, name, solver, solve_time=out.time)
    if out.duals is not None:
        res.duals = dict(zip(cons.labels, out.duals, strict=True))  # of the problem in units of scale
    if out.z is None:
        return res
    res.z = out.z * scale
    if name == "margin":
        res.value = float(out.t * scale)
    elif c is not None:
        res.value = float(c @ res.z)
    else:
        res.value = float(np.sum(fs.f(res.z) ** 2))
    if out.error is not None:  # the scaled objective's error, in the value's units
        res.accuracy = float(out.error * (2 * scale**2 if name == "min_norm" else scale))
    return verify(res, fs, cons, need_margin=res.value if name == "margin" else 0.0)


def _solve(fs, cons, P_z, q_z, t_mode, solver, name, tol=None):
    """Dispatch to the solver, refusing a problem it cannot take (``tol``: Clarabel's)."""
    if solver == "clarabel":
        return socp(fs, cons, P_z, q_z, t_mode, tol)
    if solver == "ipopt":
        return ipopt(fs, cons, P_z, q_z, t_mode)
    if cons.socs:
        raise ParameterError(f"{solver} cannot take exact cones; use cone='inner' or 'outer'")
    if solver == "daqp" and name != "min_norm":
        raise ParameterError(f"daqp needs a positive definite Hessian and cannot solve the {name} LP; "
                             f"use highs or qpoases")
    return casadi_qp(fs, cons, P_z, q_z, t_mode, solver)


@arguments()
def reference_forces(stance) -> np.ndarray:
    """Minimum-norm forces inside exact friction cones that balance the reference load."""
    res = optimize(rigid_set(stance), stance.contacts, "min_norm", "exact")
    if not res.ok:
        raise ModelError(f"no contact forces balance the load at this stance within the friction cones "
                         f"and normal bounds ({res.status}); give f0 or change the contacts")
    return res.f


@arguments()
def side_by_side(stance, objective="margin", cone="exact", facets=4, solver=None) -> dict:
    """The rigid-body and the compliance-aware optimum of one objective."""
    return {s.name: optimize(s, stance.contacts, objective, cone, facets, solver)
            for s in (rigid_set(stance), compliant_set(stance))}
