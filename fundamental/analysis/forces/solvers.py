"""The solvers behind ``optimize``: Clarabel for exact cones (SOCPs); through CasADi, DAQP and
qpOASES for QPs and HiGHS (or qpOASES) for LPs; Ipopt with smoothed norms as an independent check.
Each wrapper takes the problem in x = [z, t] (t the smallest margin, where it is maximized) and
returns a ``Solved`` record.
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import NamedTuple

import numpy as np


class Solved(NamedTuple):
    """What a solver wrapper returns: z, t and the multipliers are None unless optimal."""
    status: str
    z: np.ndarray | None = None
    t: float | None = None
    duals: np.ndarray | None = None  # |multiplier| per linear row, then per cone
    time: float | None = None        # the solver's own wall time (s), from its statistics
    error: float | None = None       # an estimate of the objective's error (``objective_error``), where known


def objective_error(P, q, A, b, blocks, x, y) -> float:
    """An estimate of how far the objective at ``x`` is from the optimum of min 1/2 x'Px + q'x
    subject to b - A x in the cones ``blocks`` ((kind, rows): 'zero', 'nonnegative', 'soc'), from
    the primal-dual pair itself: the duality gap, each constraint's violation at x weighed by its
    multiplier (to first order, what the violation is worth in objective), and the dual
    residual's worth over x. Computed here, not taken from the solver's report: its tolerances
    are absolute, this is the error of this point."""
    gap = abs(float(x @ P @ x + q @ x + b @ y))
    s = b - A @ x
    worth, at = 0.0, 0
    for kind, n in blocks:
        sb, yb = s[at:at + n], y[at:at + n]
        if kind == "zero":
            worth += float(np.abs(yb) @ np.abs(sb))
        elif kind == "nonnegative":
            worth += float(np.abs(yb) @ np.maximum(0.0, -sb))
        else:  # a second-order cone: (s_0, s_1..) with s_0 >= ||s_1..||
            worth += float(np.linalg.norm(yb)) * max(0.0, float(np.linalg.norm(sb[1:]) - sb[0]))
        at += n
    dual_residual = P @ x + q + A.T @ y
    return gap + worth + float(np.abs(dual_residual) @ np.abs(x))


def _clarabel(P, q, A, b, cones, tol=None):
    import clarabel
    import scipy.sparse as sps

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    if tol is not None:
        settings.tol_feas = settings.tol_gap_abs = settings.tol_gap_rel = tol
    solver = clarabel.DefaultSolver(sps.csc_matrix(P), q, sps.csc_matrix(A), b, cones, settings)
    sol = solver.solve()
    status = str(sol.status)
    if "Solved" in status:  # AlmostSolved too: the point is verified against the constraints afterwards
        return "optimal", np.array(sol.x), np.array(sol.z), sol.solve_time
    if "PrimalInfeasible" in status:
        return "infeasible", None, None, sol.solve_time
    if "DualInfeasible" in status:
        return "unbounded", None, None, sol.solve_time
    return f"failed ({status})", None, None, sol.solve_time


def socp(fs, cons, P_z, q_z, t_mode, tol=None):
    """Clarabel: x = [z, t]; t_mode: 'free' (maximized via q), 'zero'; ``tol``: its feasibility
    and gap tolerances (default Clarabel's, 1e-8).

    Each margin is written in units of its own capacity (``Constraints.units``): a friction
    facet's row and a friction cone's rows divided by mu, so that the solver's absolute
    tolerances resolve the tangential forces to the same fraction of mu lambda_n at any mu (at
    mu = 1e-9 they were resolved to 1e-8 of the whole load, ten times the friction force itself).
    Where Clarabel makes no progress on that form (it can, next to a feasibility limit, where
    the other form still gives a verdict) the same problem is solved with the rows as given;
    either point is verified in units afterwards (``result.verify``)."""
    ones = np.ones(cons.G.shape[0] + len(cons.socs))
    out = _socp(fs, cons, P_z, q_z, t_mode, tol, cons.unit)
    if out.z is None and out.status.startswith("failed") and not np.array_equal(cons.unit, ones):
        return _socp(fs, cons, P_z, q_z, t_mode, tol, ones)
    return out


def _socp(fs, cons, P_z, q_z, t_mode, tol, unit):
    """``socp`` with each margin's rows divided by ``unit`` (one per linear row, then per cone)."""
    import clarabel

    nz = fs.n_z
    nx = nz + 1
    P = np.zeros((nx, nx))
    P[:nz, :nz] = P_z
    A, b, cones, blocks = [], [], [], []
    if fs.d.size:
        A.append(np.hstack([fs.C, np.zeros((fs.C.shape[0], 1))]))
        b.append(fs.d)
        cones.append(clarabel.ZeroConeT(fs.C.shape[0]))
        blocks.append(("zero", fs.C.shape[0]))
    if t_mode == "zero":
        A.append(np.eye(1, nx, nz))
        b.append(np.zeros(1))
        cones.append(clarabel.ZeroConeT(1))
        blocks.append(("zero", 1))
    nG = cons.G.shape[0]
    if cons.G.size:
        # G (a + B z) + h - t >= 0  ->  [-G B, 1] x + s = G a + h, s >= 0 (each row over its unit)
        A.append(np.hstack([-cons.G @ fs.B, np.ones((nG, 1))]) / unit[:nG, None])
        b.append((cons.G @ fs.a + cons.h) / unit[:nG])
        cones.append(clarabel.NonnegativeConeT(nG))
        blocks.append(("nonnegative", nG))
    for (c0, h0, T), u in zip(cons.socs, unit[nG:], strict=True):
        # (c0 . f + h0 - t, T f) in SOC, over the cone's unit (the same cone)
        A.append(np.vstack([np.concatenate([-c0 @ fs.B, [1.0]]),
                            np.hstack([-T @ fs.B, np.zeros((T.shape[0], 1))])]) / u)
        b.append(np.concatenate([[c0 @ fs.a + h0], T @ fs.a]) / u)
        cones.append(clarabel.SecondOrderConeT(1 + T.shape[0]))
        blocks.append(("soc", 1 + T.shape[0]))
    A, b = np.vstack(A), np.concatenate(b)
    status, x, y, time = _clarabel(P, q_z, A, b, cones, tol)
    if x is None:
        return Solved(status, time=time)
    error = objective_error(P, q_z, A, b, blocks, x, y)
    # multipliers of the margins as given (a row over its unit has its multiplier times the unit):
    # one per linear row, the norm of the block per cone
    at = fs.d.size + (t_mode == "zero")
    duals = list(np.abs(y[at:at + nG]) / unit[:nG])
    at += nG
    for (_, _, T), u in zip(cons.socs, unit[nG:], strict=True):
        duals.append(np.linalg.norm(y[at:at + 1 + T.shape[0]]) / u)
        at += 1 + T.shape[0]
    return Solved(status, x[:nz], x[nz], np.array(duals), time, error)


_CONICS = {}


def _conic(solver, h_sp, a_sp):
    """One CasADi conic per solver and sparsity pattern: building it costs far more than a solve
    (a slope bisection or a friction sweep reuses it)."""
    import casadi as ca

    key = (solver, h_sp.serialize(), a_sp.serialize())
    if key not in _CONICS:
        opts = {"error_on_fail": False}
        if solver == "qpoases":
            opts["printLevel"] = "none"
        elif solver == "highs":
            opts["highs"] = {"output_flag": False, "primal_feasibility_tolerance": 1e-10,
                             "dual_feasibility_tolerance": 1e-10}
        elif solver == "daqp":  # problems come in units of their force scale: ask for more than 1e-6
            opts["daqp"] = {"primal_tol": 1e-10, "dual_tol": 1e-10}
        with _quiet(solver == "qpoases"):
            _CONICS[key] = ca.conic("forces", solver, {"h": h_sp, "a": a_sp}, opts)
    return _CONICS[key]


@contextlib.contextmanager
def _quiet(on=True):
    """QpOASES prints its licence banner from C on every new problem, whatever its print level:
    silence the process's stdout while it runs."""
    if not on:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def casadi_qp(fs, cons, P_z, q_z, t_mode, solver):
    """CasADi conic (DAQP, qpOASES, HiGHS): x = [z, t], or x = z when t is fixed at 0 (DAQP
    needs a positive definite Hessian, so t is not carried as a dead variable)."""
    import casadi as ca

    nz = fs.n_z
    with_t = t_mode == "free"
    nx = nz + with_t
    H = np.zeros((nx, nx))
    H[:nz, :nz] = P_z
    g = q_z[:nx]
    t_col = np.ones((cons.G.shape[0], 1)) if with_t else np.zeros((cons.G.shape[0], 0))
    unit = cons.unit[:cons.G.shape[0]]  # each margin's row over its unit (socp's docstring)
    A = np.vstack([np.hstack([fs.C, np.zeros((fs.C.shape[0], nx - nz))]),
                   np.hstack([cons.G @ fs.B, -t_col]) / unit[:, None]])
    lba = np.concatenate([fs.d, -(cons.G @ fs.a + cons.h) / unit])
    uba = np.concatenate([fs.d, np.full(cons.G.shape[0], np.inf)])
    S = _conic(solver, ca.DM(H).sparsity(), ca.DM(A).sparsity())
    with _quiet(solver == "qpoases"):
        r = S(h=H, g=g, a=A, lba=lba, uba=uba, lbx=np.full(nx, -np.inf), ubx=np.full(nx, np.inf))
    stats = S.stats()
    time = stats.get("t_wall_solver")
    x = np.array(r["x"]).ravel()
    if stats.get("success"):
        duals = np.abs(np.array(r["lam_a"]).ravel()[fs.C.shape[0]:]) / unit
        return Solved("optimal", x[:nz], (x[nz] if with_t else 0.0), duals, time)
    text = str(stats.get("return_status", ""))
    if solver == "daqp":  # DAQP's exit flags: -1 infeasible, -3 unbounded
        text = {"-1": "infeasible", "-3": "unbounded"}.get(text, f"DAQP exit flag {text}")
    low = text.lower()
    if "infeas" in low:
        return Solved("infeasible", time=time)
    if "unbounded" in low:
        return Solved("unbounded", time=time)
    return Solved(f"failed ({text})", time=time)


def ipopt(fs, cons, P_z, q_z, t_mode):
    """A second, independent solver (an interior-point NLP method) for exact cones and pyramids,
    for checks; the cones are written as s >= 0 and s^2 >= ||T f||^2."""
    import casadi as ca

    nz = fs.n_z
    x = ca.SX.sym("x", nz + 1)
    z, t = x[:nz], x[nz]
    f = ca.DM(fs.a) + ca.DM(fs.B) @ z
    obj = 0.5 * ca.dot(z, ca.DM(P_z) @ z) + ca.dot(ca.DM(q_z[:nz]), z) + q_z[nz] * t
    g, lbg, ubg = [], [], []
    if fs.d.size:
        g.append(ca.DM(fs.C) @ z - ca.DM(fs.d))
        lbg += [0.0] * fs.d.size
        ubg += [0.0] * fs.d.size
    if cons.G.size:
        g.append(ca.DM(cons.G) @ f + ca.DM(cons.h) - t)
        lbg += [0.0] * cons.G.shape[0]
        ubg += [np.inf] * cons.G.shape[0]
    for c0, h0, T in cons.socs:
        # s >= ||T f|| as s >= 0 and s^2 - ||T f||^2 >= 0: smooth where the norm is not (at the
        # cone's axis), which interior points need (the norm form stalls on TALOS's stance)
        s = ca.dot(ca.DM(c0), f) + h0 - t
        g += [s, s ** 2 - ca.sumsqr(ca.DM(T) @ f)]
        lbg += [0.0, 0.0]
        ubg += [np.inf, np.inf]
    lbx = [-np.inf] * (nz + 1)
    ubx = [np.inf] * (nz + 1)
    if t_mode == "zero":
        lbx[nz] = ubx[nz] = 0.0
    S = ca.nlpsol("forces", "ipopt", {"x": x, "f": obj, "g": ca.vertcat(*g)},
                  {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10,
                   "ipopt.constr_viol_tol": 1e-10, "ipopt.acceptable_iter": 0, "ipopt.bound_relax_factor": 0.0})
    r = S(x0=np.zeros(nz + 1), lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
    st = S.stats()
    time = st.get("t_wall_total")
    xv = np.array(r["x"]).ravel()
    if st["success"]:
        lam = np.abs(np.array(r["lam_g"]).ravel()[fs.d.size:])
        n_lin = cons.G.shape[0]
        duals = np.concatenate([lam[:n_lin], lam[n_lin + 1::2]])  # per cone: its squared form's multiplier
        return Solved("optimal", xv[:nz], xv[nz], duals, time)
    if "Infeasible" in st["return_status"]:
        return Solved("infeasible", time=time)
    return Solved(f"failed ({st['return_status']})", time=time)
