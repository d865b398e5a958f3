"""Contact-force optimization (MATH.md 5).

A force set is f = a + B z with optional equalities C z = d:

* the rigid-body set: every f that balances the base, G_b f = w_g + w_e0 (z = f);
* the compliance-aware set: f = f_0 + E y, E an orthonormal basis of range R_f, what the
  joints can actually produce from the reference.

Per contact, with lambda = -f the environment's force on the robot, n the surface normal and
(t1, t2) its tangents, the constraints are written as margins s(f) >= 0:
friction (an exact second-order cone mu lambda_n - ||lambda_t||, or k facets
mu_k lambda_n - d_j . lambda_t with mu_k = mu cos(pi/k) for the inner pyramid and mu for the
outer one), normal bounds lambda_n - f_min and f_max - lambda_n, and for surface contacts the
torsion gamma lambda_n -+ n . m and the centre of pressure inside the sole.

Objectives: ``margin`` (maximize the smallest margin t: an LP or an SOCP), ``min_norm``
(minimize ||f||^2 with every margin >= 0: a QP or an SOCP with a quadratic objective),
``barrier`` (minimize V = sum phi(s), phi(s) = 1/(2 s^2) with a C^2 quadratic extension below
s = eps, by damped Newton steps: an infeasible start is allowed), or a linear objective on z.

Solvers: Clarabel for exact cones; through CasADi, DAQP (QPs) or qpOASES, and HiGHS (LPs) for
pyramids. Every answer is checked against the constraints before it is returned: a solver that
says "optimal" on a point that violates them gives status "inaccurate", never a silent answer.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .errors import ModelError, ParameterError
from .humanoids import tangents, unit

CONES = ("exact", "inner", "outer")
OBJECTIVES = ("margin", "min_norm", "barrier")
FEAS_TOL = 1e-6        # constraint violation accepted, relative to the force scale
BARRIER_EPS = 1e-2     # phi switches to its quadratic extension below this margin (N)


# -- constraints --------------------------------------------------------------------------------
@dataclass
class Constraints:
    """Margins in f: linear rows ``G f + h >= t`` and cones ``c0 . f + h0 - t >= ||T f||``."""
    G: np.ndarray
    h: np.ndarray
    socs: list = field(default_factory=list)   # (c0, h0, T) per exact friction cone
    labels: list = field(default_factory=list)  # one per linear row, then one per cone

    def margins(self, f) -> np.ndarray:
        lin = self.G @ f + self.h
        soc = [c0 @ f + h0 - np.linalg.norm(T @ f) for c0, h0, T in self.socs]
        return np.concatenate([lin, soc])


def _facets(k: int) -> np.ndarray:
    th = 2 * np.pi * np.arange(k) / k
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def constraints(contacts, n_f: int, cone="exact", facets=4) -> Constraints:
    """The margins of every contact, in the components of f (robot on environment)."""
    return _constraints(tuple(contacts), n_f, cone, facets)


@functools.lru_cache(maxsize=256)
def _constraints(contacts, n_f, cone, facets) -> Constraints:
    # cached: contacts are immutable, and sweeps (friction grids, slope bisection) repeat them
    if cone not in CONES:
        raise ParameterError(f"cone must be one of {CONES}, got {cone!r}")
    if cone != "exact" and (not isinstance(facets, (int, np.integer)) or facets < 3):
        raise ParameterError(f"facets must be an integer >= 3 for a pyramid, got {facets!r}")
    rows, h, socs, labels = [], [], [], []

    def row(coef_on_lambda, sl, const, label):
        r = np.zeros(n_f)
        r[sl] = -np.asarray(coef_on_lambda)  # lambda = -f
        rows.append(r)
        h.append(const)
        labels.append(label)

    k = 0
    for c in contacts:
        c.check()
        n, T = unit(c.normal), tangents(c.normal)
        force = slice(k, k + 3)
        moment = slice(k + 3, k + 6)
        name = c.label
        row(n, force, -c.f_min, f"{name}: normal >= f_min")
        if c.f_max is not None:
            row(-n, force, c.f_max, f"{name}: normal <= f_max")
        if cone == "exact":
            c0 = np.zeros(n_f)
            c0[force] = -c.mu * n
            Tf = np.zeros((2, n_f))
            Tf[:, force] = -T
            socs.append((c0, 0.0, Tf))
        else:
            mu_k = c.mu * (np.cos(np.pi / facets) if cone == "inner" else 1.0)
            for j, d in enumerate(_facets(facets)):
                row(mu_k * n - d @ T, force, 0.0, f"{name}: friction facet {j}")
        if c.kind == "soft_finger":  # |moment about n| <= torsion * lambda_n
            for sign in (1.0, -1.0):
                r = np.zeros(n_f)
                r[force] = -c.torsion * n
                r[k + 3] = sign
                rows.append(r)
                h.append(0.0)
                labels.append(f"{name}: torsion {'+' if sign > 0 else '-'}")
        if c.kind == "surface":
            m_rows = []
            if c.torsion is not None:
                m_rows += [(c.torsion, -n, "torsion +"), (c.torsion, n, "torsion -")]
            if c.half_size is not None:
                a, b = c.half_size
                # |moment about t2| <= a lambda_n and |moment about t1| <= b lambda_n
                m_rows += [(a, -T[1], "CoP t1 +"), (a, T[1], "CoP t1 -"),
                           (b, -T[0], "CoP t2 +"), (b, T[0], "CoP t2 -")]
            for scale, m_dir, what in m_rows:
                r = np.zeros(n_f)
                r[force] = -scale * n
                r[moment] = -m_dir
                rows.append(r)
                h.append(0.0)
                labels.append(f"{name}: {what}")
        k += c.dim
    if k != n_f:
        raise ModelError(f"the contacts have {k} force components but f has {n_f}")
    labels += [f"{c.label}: friction cone" for c in contacts] if cone == "exact" else []
    return Constraints(np.array(rows).reshape(-1, n_f), np.array(h), socs, labels)


# -- force sets ---------------------------------------------------------------------------------
@dataclass
class ForceSet:
    """f = a + B z, C z = d; ``name`` is "rigid" or "compliant"."""
    name: str
    a: np.ndarray
    B: np.ndarray
    C: np.ndarray
    d: np.ndarray
    E: np.ndarray | None = None      # compliance-aware: the basis of range R_f
    R_f: np.ndarray | None = None

    @property
    def n_z(self) -> int:
        return self.B.shape[1]

    def f(self, z) -> np.ndarray:
        return self.a + self.B @ z


def rigid_set(stance, w=None) -> ForceSet:
    """Every f with G_b f = w (default: the reference load w_g + w_e0)."""
    n = stance.n_c
    w = stance.w_g + stance.w_e0 if w is None else np.asarray(w, dtype=float)
    return ForceSet("rigid", np.zeros(n), np.eye(n), stance.G_b.copy(), w)


def range_basis(R: np.ndarray, rtol=1e-9) -> np.ndarray:
    U, s, _ = np.linalg.svd(R, full_matrices=False)
    rank = int(np.sum(s > rtol * max(s[0], 1e-300))) if s.size else 0
    return U[:, :rank]


def null_basis(A: np.ndarray, rtol=1e-9) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(A.shape[1])
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > rtol * max(s[0] if s.size else 0.0, 1e-300)))
    return Vt[rank:].T


def compliant_set(stance, R_f=None, joints="elastic", geometric=True) -> ForceSet:
    """f = f_0 + E y: the forces the joint references can produce from the reference that
    still balance the reference load (G_b E = 0).

    Without geometric terms range R_f lies in ker G_b already. With them, a joint motion also
    moves the base and the CoM, and R_f holds force changes that balance a displaced load; those
    are dropped, so that both sets are compared at the same load and the compliance-aware set
    is a subset of the rigid-body one.
    """
    if R_f is None:
        R_f = stance.canonical(joints, geometric, com=False).map("f", "q_r" if joints == "elastic" else "q")
    E = range_basis(R_f)
    E = E @ null_basis(stance.G_b @ E)
    if E.shape[1]:
        E = range_basis(E)
    return ForceSet("compliant", stance.f0.copy(), E, np.zeros((0, E.shape[1])), np.zeros(0), E=E, R_f=R_f)


def with_columns(fs: ForceSet, columns: np.ndarray, equal_rows=None, equal_to=None) -> ForceSet:
    """Add decision variables: f = a + B z + columns p (e.g. a push magnitude)."""
    B = np.hstack([fs.B, columns])
    C = np.hstack([fs.C, np.zeros((fs.C.shape[0], columns.shape[1]))])
    d = fs.d
    if equal_rows is not None:
        C, d = np.vstack([C, equal_rows]), np.concatenate([d, equal_to])
    return ForceSet(fs.name, fs.a, B, C, d, fs.E, fs.R_f)


# -- results ------------------------------------------------------------------------------------
@dataclass
class ForceResult:
    status: str                 # optimal, infeasible, unbounded, inaccurate, failed
    set: str
    cone: str
    objective: str
    solver: str
    z: np.ndarray | None = None
    f: np.ndarray | None = None
    margin: float | None = None
    value: float | None = None
    q_r: np.ndarray | None = None
    detail: str = ""
    duals: dict | None = None   # |multiplier| per constraint label: which limits bind
    solve_time: float | None = None  # the solver's own wall time (s), from its statistics

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    def __str__(self):
        if not self.ok:
            return f"{self.set} set, {self.cone} cones, {self.objective}: {self.status} ({self.solver}) {self.detail}"
        return (f"{self.set} set, {self.cone} cones, {self.objective}: value {self.value:.6g}, smallest margin "
                f"{self.margin:.6g} N ({self.solver})")


def _verify(res: ForceResult, fs: ForceSet, cons: Constraints, need_margin=0.0) -> ForceResult:
    """Check the solver's point against the constraints it was given."""
    f = fs.f(res.z)
    scale = max(1.0, np.abs(f).max(), np.abs(fs.d).max() if fs.d.size else 0.0)
    eq = np.abs(fs.C @ res.z - fs.d).max() if fs.d.size else 0.0
    margin = cons.margins(f).min() if cons.G.size or cons.socs else np.inf
    res.f, res.margin = f, float(margin)
    if res.ok and (eq > FEAS_TOL * scale or margin < need_margin - FEAS_TOL * scale):
        res.status = "inaccurate"
        res.detail = f"equality residual {eq:.2e}, smallest margin {margin:.2e}"
    if res.ok and fs.E is not None:
        res.q_r = np.linalg.lstsq(fs.R_f, f - fs.a, rcond=None)[0]
    return res


# -- solvers ------------------------------------------------------------------------------------
class _Solved(NamedTuple):
    """What a solver wrapper returns: z, t and the multipliers are None unless optimal."""
    status: str
    z: np.ndarray | None = None
    t: float | None = None
    duals: np.ndarray | None = None  # |multiplier| per linear row, then per cone
    time: float | None = None        # the solver's own wall time (s), from its statistics


def _clarabel(P, q, A, b, cones):
    import clarabel
    import scipy.sparse as sps

    settings = clarabel.DefaultSettings()
    settings.verbose = False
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


def _socp(fs: ForceSet, cons: Constraints, P_z, q_z, t_mode):
    """Clarabel: x = [z, t]; t_mode: 'free' (maximized via q), 'zero'."""
    import clarabel

    nz = fs.n_z
    nx = nz + 1
    P = np.zeros((nx, nx))
    P[:nz, :nz] = P_z
    A, b, cones = [], [], []
    if fs.d.size:
        A.append(np.hstack([fs.C, np.zeros((fs.C.shape[0], 1))]))
        b.append(fs.d)
        cones.append(clarabel.ZeroConeT(fs.C.shape[0]))
    if t_mode == "zero":
        A.append(np.eye(1, nx, nz))
        b.append(np.zeros(1))
        cones.append(clarabel.ZeroConeT(1))
    if cons.G.size:
        # G (a + B z) + h - t >= 0  ->  [-G B, 1] x + s = G a + h, s >= 0
        A.append(np.hstack([-cons.G @ fs.B, np.ones((cons.G.shape[0], 1))]))
        b.append(cons.G @ fs.a + cons.h)
        cones.append(clarabel.NonnegativeConeT(cons.G.shape[0]))
    for c0, h0, T in cons.socs:
        # (c0 . f + h0 - t, T f) in SOC
        A.append(np.vstack([np.concatenate([-c0 @ fs.B, [1.0]]),
                            np.hstack([-T @ fs.B, np.zeros((T.shape[0], 1))])]))
        b.append(np.concatenate([[c0 @ fs.a + h0], T @ fs.a]))
        cones.append(clarabel.SecondOrderConeT(1 + T.shape[0]))
    status, x, y, time = _clarabel(P, q_z, np.vstack(A), np.concatenate(b), cones)
    if x is None:
        return _Solved(status, time=time)
    # multipliers: one per linear row, the norm of the block per cone
    at = fs.d.size + (t_mode == "zero")
    nG = cons.G.shape[0]
    duals = list(np.abs(y[at:at + nG]))
    at += nG
    for _, _, T in cons.socs:
        duals.append(np.linalg.norm(y[at:at + 1 + T.shape[0]]))
        at += 1 + T.shape[0]
    return _Solved(status, x[:nz], x[nz], np.array(duals), time)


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
            opts["highs"] = {"output_flag": False}
        with _quiet(solver == "qpoases"):
            _CONICS[key] = ca.conic("forces", solver, {"h": h_sp, "a": a_sp}, opts)
    return _CONICS[key]


@contextlib.contextmanager
def _quiet(on=True):
    """qpOASES prints its licence banner from C on every new problem, whatever its print level:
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


def _casadi_qp(fs: ForceSet, cons: Constraints, P_z, q_z, t_mode, solver):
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
    A = np.vstack([np.hstack([fs.C, np.zeros((fs.C.shape[0], nx - nz))]), np.hstack([cons.G @ fs.B, -t_col])])
    lba = np.concatenate([fs.d, -(cons.G @ fs.a + cons.h)])
    uba = np.concatenate([fs.d, np.full(cons.G.shape[0], np.inf)])
    S = _conic(solver, ca.DM(H).sparsity(), ca.DM(A).sparsity())
    with _quiet(solver == "qpoases"):
        r = S(h=H, g=g, a=A, lba=lba, uba=uba, lbx=np.full(nx, -np.inf), ubx=np.full(nx, np.inf))
    stats = S.stats()
    time = stats.get("t_wall_solver")
    x = np.array(r["x"]).ravel()
    if stats.get("success"):
        duals = np.abs(np.array(r["lam_a"]).ravel()[fs.C.shape[0]:])
        return _Solved("optimal", x[:nz], (x[nz] if with_t else 0.0), duals, time)
    text = str(stats.get("return_status", ""))
    if solver == "daqp":  # DAQP's exit flags: -1 infeasible, -3 unbounded
        text = {"-1": "infeasible", "-3": "unbounded"}.get(text, f"DAQP exit flag {text}")
    low = text.lower()
    if "infeas" in low:
        return _Solved("infeasible", time=time)
    if "unbounded" in low:
        return _Solved("unbounded", time=time)
    return _Solved(f"failed ({text})", time=time)


def default_solver(cone: str, objective: str) -> str:
    if cone == "exact":
        return "clarabel"
    return "daqp" if objective == "min_norm" else "highs"


def optimize(fs: ForceSet, contacts, objective="margin", cone="exact", facets=4, solver=None,
             linear=None) -> ForceResult:
    """Optimize over a force set. ``linear``: a vector c; maximize c . z instead (margins >= 0)."""
    if objective not in OBJECTIVES and linear is None:
        raise ParameterError(f"objective must be one of {OBJECTIVES} (or pass linear=c), got {objective!r}")
    cons = constraints(contacts, fs.a.size, cone, facets)
    name = "linear" if linear is not None else objective
    solver = solver or default_solver(cone, name)
    if cone == "exact" and solver not in ("clarabel", "ipopt"):
        raise ParameterError(f"exact cones need a conic solver (clarabel, or ipopt as a check); got {solver!r}")
    label = cone if cone == "exact" else f"{cone} {facets}-facet"
    if objective == "barrier" and linear is None:
        return _verify(barrier(fs, cons, label), fs, cons)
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
        out = _socp(fs, cons, P_z, q_z, t_mode)
    elif solver == "ipopt":
        out = _ipopt(fs, cons, P_z, q_z, t_mode)
    else:
        if cons.socs:
            raise ParameterError(f"{solver} cannot take exact cones; use cone='inner' or 'outer'")
        if solver == "daqp" and name != "min_norm":
            raise ParameterError(f"daqp needs a positive definite Hessian and cannot solve the {name} LP; "
                                 f"use highs or qpoases")
        out = _casadi_qp(fs, cons, P_z, q_z, t_mode, solver)
    res = ForceResult(out.status, fs.name, label, name, solver, z=out.z, solve_time=out.time)
    if out.duals is not None:
        res.duals = dict(zip(cons.labels, out.duals))
    if out.z is None:
        return res
    if name == "margin":
        res.value = float(out.t)
    elif linear is not None:
        res.value = float(np.asarray(linear) @ out.z)
    else:
        res.value = float(np.sum(fs.f(out.z) ** 2))
    return _verify(res, fs, cons, need_margin=res.value if name == "margin" else 0.0)


def _ipopt(fs, cons, P_z, q_z, t_mode):
    """A second, independent solver for exact cones (smoothed norms), for checks."""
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
        g.append(ca.dot(ca.DM(c0), f) + h0 - t - ca.sqrt(ca.sumsqr(ca.DM(T) @ f) + 1e-12))
        lbg.append(0.0)
        ubg.append(np.inf)
    lbx = [-np.inf] * (nz + 1)
    ubx = [np.inf] * (nz + 1)
    if t_mode == "zero":
        lbx[nz] = ubx[nz] = 0.0
    S = ca.nlpsol("forces", "ipopt", {"x": x, "f": obj, "g": ca.vertcat(*g)},
                  {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-10})
    r = S(x0=np.zeros(nz + 1), lbg=lbg, ubg=ubg, lbx=lbx, ubx=ubx)
    st = S.stats()
    time = st.get("t_wall_total")
    xv = np.array(r["x"]).ravel()
    if st["success"]:
        return _Solved("optimal", xv[:nz], xv[nz], np.abs(np.array(r["lam_g"]).ravel()[fs.d.size:]), time)
    if "Infeasible" in st["return_status"]:
        return _Solved("infeasible", time=time)
    return _Solved(f"failed ({st['return_status']})", time=time)


# -- the barrier --------------------------------------------------------------------------------
def phi(s, eps=BARRIER_EPS):
    """1/(2 s^2) above eps; below it the quadratic with the same value, slope and curvature."""
    import casadi as ca
    quad = 1 / (2 * eps ** 2) - (s - eps) / eps ** 3 + 1.5 * (s - eps) ** 2 / eps ** 4
    return ca.if_else(s >= eps, 1 / (2 * ca.fmax(s, eps) ** 2), quad)


_BARRIERS = {}


def _barrier_functions(cons: Constraints, n_f: int, m: int):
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


def barrier(fs: ForceSet, cons: Constraints, cone: str, iters=100) -> ForceResult:
    """Minimize V(y) = sum phi(s_j) over the set's free directions by damped Newton steps."""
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
    yk = np.zeros(N.shape[1])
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


# -- a stance's reference forces and the two sets side by side ----------------------------------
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
