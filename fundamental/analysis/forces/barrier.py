"""The barrier objective V = sum phi(s) over the margins s (docs/theory/forces.md), minimized by damped Newton
steps from any start (an infeasible one included): phi(s) = 1/(2 s^2), with a C^2 quadratic
extension below s = eps."""

from __future__ import annotations

import numpy as np

from ... import checks
from ...core.tolerance import null_basis
from .result import ForceResult

BARRIER_EPS = 1e-2     # phi switches to its quadratic extension below this margin (N)


#: the most damped Newton steps (each a solve of the free directions' Hessian)
MAX_ITERATIONS = 10_000


def phi(s, eps=BARRIER_EPS):
    """1/(2 s^2) above eps; below it the quadratic with the same value, slope and curvature."""
    import casadi as ca
    quad = 1 / (2 * eps ** 2) - (s - eps) / eps ** 3 + 1.5 * (s - eps) ** 2 / eps ** 4
    return ca.if_else(s >= eps, 1 / (2 * ca.fmax(s, eps) ** 2), quad)


_BARRIERS = {}


def _barrier_functions(cons, n_f: int, m: int):
    """V, its gradient and Hessian in y, and the margins, for f = c + D y: built once per
    constraint set and dimension (c and D are inputs), since building costs far more than the
    Newton iterations."""
    import casadi as ca

    key = (id(cons), n_f, m)
    if key not in _BARRIERS:
        y, c, D = ca.SX.sym("y", m), ca.SX.sym("c", n_f), ca.SX.sym("D", n_f, m)
        f = c + D @ y
        margins = [ca.DM(cons.G) @ f + ca.DM(cons.h)] if cons.G.size else []
        margins += [ca.dot(ca.DM(c0), f) + h0 - ca.sqrt(ca.sumsqr(ca.DM(T) @ f) + 1e-9) for c0, h0, T in cons.socs]
        s = ca.vertcat(*margins)
        V = ca.sum1(phi(s))
        H, grad = ca.hessian(V, y)
        # the constraints are kept alive with the functions, so that their id stays theirs
        _BARRIERS[key] = (cons, ca.Function("V", [y, c, D], [V, grad, H]), ca.Function("V0", [y, c, D], [V]),
                          ca.Function("s", [y, c, D], [s]))
    return _BARRIERS[key][1:]


def barrier(fs, cons, cone: str, iters=100, start=None) -> ForceResult:
    """Minimize V(y) = sum phi(s_j) over the set's free directions by damped Newton steps, from
    ``start`` (a point z of the set; default its least-squares point), at most ``iters`` steps
    (1 to ``MAX_ITERATIONS``)."""
    iters = checks.count(iters, "iters", least=1, most=MAX_ITERATIONS)
    # free directions: z = z_p + N y with C z_p = d
    if fs.d.size:
        z_p = np.linalg.lstsq(fs.C, fs.d, rcond=None)[0]
        N = null_basis(fs.C)
    else:
        z_p, N = np.zeros(fs.n_z), np.eye(fs.n_z)
    c, D = fs.a + fs.B @ z_p, fs.B @ N
    full, value, margins = _barrier_functions(cons, c.size, N.shape[1])

    def fun(y):
        return full(y, c, D)

    def V(y):  # the line search needs the value only
        return float(value(y, c, D))
    # N is orthonormal: the start's coordinates in the free directions
    yk = np.zeros(N.shape[1]) if start is None else N.T @ (np.asarray(start, dtype=float) - z_p)
    status = "failed (no convergence)"
    for _ in range(iters):
        v, g, Hk = (np.array(a) for a in fun(yk))
        v, g = float(v.item()), g.ravel()
        step = -np.linalg.solve(Hk + 1e-12 * np.eye(len(g)), g)
        dec = -g @ step
        if dec < 1e-12 * max(1.0, v):
            status = "optimal"
            break
        a = 1.0
        while V(yk + a * step) > v - 0.25 * a * dec and a > 1e-12:
            a *= 0.5
        yk = yk + a * step
        if np.linalg.norm(yk) > 1e9:
            status = "unbounded"
            break
    z = z_p + N @ yk
    res = ForceResult(status, fs.name, cone, "barrier", "newton", z=z)
    res.value = V(yk)
    if status == "optimal" and np.min(np.array(margins(yk, c, D))) < BARRIER_EPS:
        res.status = "infeasible"
        res.detail = "the barrier's minimizer leaves a margin below eps: no strictly feasible force"
    return res
