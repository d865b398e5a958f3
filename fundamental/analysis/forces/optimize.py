"""Contact-force optimization over a force set (MATH.md 5).

Objectives: ``margin`` (maximize the smallest margin t: an LP or an SOCP), ``min_norm``
(minimize ||f||^2 with every margin >= 0: a QP or an SOCP with a quadratic objective),
``barrier`` (``barrier.barrier``), or a linear objective on z. Every answer is checked against
its constraints before it is returned (``result.verify``).
"""

from __future__ import annotations

import numpy as np

from ...errors import ModelError, ParameterError
from .barrier import barrier
from .constraints import constraints
from .result import ForceResult, verify
from .sets import compliant_set, rigid_set
from .solvers import casadi_qp, ipopt, socp

OBJECTIVES = ("margin", "min_norm", "barrier")


def default_solver(cone: str, objective: str) -> str:
    """Clarabel for exact cones; DAQP for a QP over pyramids, HiGHS for an LP."""
    if cone == "exact":
        return "clarabel"
    return "daqp" if objective == "min_norm" else "highs"


def optimize(fs, contacts, objective: str = "margin", cone: str = "exact", facets: int = 4,
             solver: str | None = None, linear=None) -> ForceResult:
    """Optimize over a force set.

    Args:
        fs: the force set (``rigid_set``, ``compliant_set``, ``with_columns``).
        contacts: the contacts of f, in order (``HumanoidContact``).
        objective: ``margin``, ``min_norm`` or ``barrier``.
        cone: ``exact`` (second-order cones), ``inner`` or ``outer`` (pyramids of ``facets`` facets).
        facets: facets of a pyramid.
        solver: ``clarabel``, ``ipopt`` (exact cones), ``daqp``, ``qpoases``, ``highs`` (pyramids);
            default ``default_solver(cone, objective)``.
        linear: a vector c: maximize c . z instead (every margin >= 0).

    Returns:
        The ForceResult, its point checked against the constraints.

    Raises:
        ParameterError: an unknown objective, cone or solver, a solver that cannot take the
            problem, a bad facet count or linear objective.
    """
    if objective not in OBJECTIVES and linear is None:
        raise ParameterError(f"objective must be one of {OBJECTIVES} (or pass linear=c), got {objective!r}")
    cons = constraints(contacts, fs.a.size, cone, facets)
    name = "linear" if linear is not None else objective
    solver = solver or default_solver(cone, name)
    if cone == "exact" and solver not in ("clarabel", "ipopt"):
        raise ParameterError(f"exact cones need a conic solver (clarabel, or ipopt as a check); got {solver!r}")
    label = cone if cone == "exact" else f"{cone} {facets}-facet"
    if objective == "barrier" and linear is None:
        return verify(barrier(fs, cons, label), fs, cons)
    nz = fs.n_z
    if linear is not None:
        c = np.asarray(linear, dtype=float)
        if c.shape != (nz,):
            raise ParameterError(f"linear objective: expected {nz} coefficients, got shape {c.shape}")
        P_z, q_z, t_mode = np.zeros((nz, nz)), np.concatenate([-c, [0.0]]), "zero"
    elif objective == "margin":
        P_z, q_z, t_mode = np.zeros((nz, nz)), np.concatenate([np.zeros(nz), [-1.0]]), "free"
    else:  # min ||a + B z||^2
        P_z, q_z, t_mode = fs.B.T @ fs.B, np.concatenate([fs.B.T @ fs.a, [0.0]]), "zero"
    if solver == "clarabel":
        out = socp(fs, cons, P_z, q_z, t_mode)
    elif solver == "ipopt":
        out = ipopt(fs, cons, P_z, q_z, t_mode)
    else:
        if cons.socs:
            raise ParameterError(f"{solver} cannot take exact cones; use cone='inner' or 'outer'")
        if solver == "daqp" and name != "min_norm":
            raise ParameterError(f"daqp needs a positive definite Hessian and cannot solve the {name} LP; "
                                 f"use highs or qpoases")
        out = casadi_qp(fs, cons, P_z, q_z, t_mode, solver)
    res = ForceResult(out.status, fs.name, label, name, solver, z=out.z, solve_time=out.time)
    if out.duals is not None:
        res.duals = dict(zip(cons.labels, out.duals, strict=True))
    if out.z is None:
        return res
    if name == "margin":
        res.value = float(out.t)
    elif linear is not None:
        res.value = float(np.asarray(linear) @ out.z)
    else:
        res.value = float(np.sum(fs.f(out.z) ** 2))
    return verify(res, fs, cons, need_margin=res.value if name == "margin" else 0.0)


def reference_forces(stance) -> np.ndarray:
    """Minimum-norm forces inside exact friction cones that balance the reference load."""
    res = optimize(rigid_set(stance), stance.contacts, "min_norm", "exact")
    if not res.ok:
        raise ModelError(f"no contact forces balance the load at this stance within the friction cones "
                         f"and normal bounds ({res.status}); give f0 or change the contacts")
    return res.f


def side_by_side(stance, objective="margin", cone="exact", facets=4, solver=None) -> dict:
    """The rigid-body and the compliance-aware optimum of one objective."""
    return {s.name: optimize(s, stance.contacts, objective, cone, facets, solver)
            for s in (rigid_set(stance), compliant_set(stance))}
