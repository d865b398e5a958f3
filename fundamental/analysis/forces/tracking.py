"""The compliance-aware force optimum along a trajectory of postures, with one solver set up
once and updated in place (docs/theory/forces.md).

At each posture the controllable forces are f = f_0 + E z, E an orthonormal basis of
range R_f within ker G_b (``sets.compliant_set``; here from one SVD of R_f, whose factors
also give the joint references q_r that realize f). The problem keeps its structure from one
posture to the next: the number of variables (the rank of E), the constraint rows (the
contacts' margins) and, with E orthonormal, a constant Hessian. So the solver is set up once:

* pyramids (``cone="inner"`` or ``"outer"``), ``min_norm``: DAQP's workspace (``daqp.Model``),
  updated with the new constraint matrix and bounds and warm-started from the previous
  active set;
* exact cones, ``margin`` or ``min_norm``, and pyramids' ``margin`` (a linear program):
  Clarabel with its data updates (the matrix values in the fixed pattern, the right-hand side
  and the linear cost), its presolve off, its tolerances ``CONIC_TOL``.

When the rank of E changes the solver is set up again, and the result says so (``rebuilt``).
Every answer is checked against its constraints, as ``optimize``'s are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import checks
from ...checks import arguments
from ...core.tolerance import FEASIBILITY_RTOL, null_basis, singular_rank
from ...errors import ParameterError
from .constraints import constraints

PAIRS = {("inner", "min_norm"): "daqp", ("outer", "min_norm"): "daqp", ("inner", "margin"): "clarabel",
         ("outer", "margin"): "clarabel", ("exact", "margin"): "clarabel", ("exact", "min_norm"): "clarabel"}
#: Clarabel's gap and feasibility tolerances: at its defaults (1e-8) the min_norm forces of TALOS's
#: exact cones were 8e-6 of the force scale from a solve at 1e-11; at these 6e-7
CONIC_TOL = 1e-10


@dataclass
class Tracked:
    """One posture's optimum: status, forces f, coordinates z, joint references q_r, the
    objective's value, the smallest margin (N), the solver's own time (s), whether the solver
    was set up again at this posture."""
    status: str
    f: np.ndarray | None = None
    z: np.ndarray | None = None
    q_r: np.ndarray | None = None
    value: float | None = None
    margin: float | None = None
    solve_time: float | None = None
    rebuilt: bool = False
    detail: str = ""

    @property
    def ok(self) -> bool:
        """True when optimal and checked against the constraints."""
        return self.status == "optimal"


@arguments()
class ForceTracker:
    """Follow the compliance-aware optimum over postures: ``tracker.solve(f_0, R_f, G_b)``.

    Args:
        contacts: the stance's contacts (``HumanoidContact``), in the order of f; or a grasp's
            (``robots.embedded.grasp_force_contacts``), whose G takes G_b's place in ``solve``.
        objective: ``min_norm`` (the smallest ||f||^2) or ``margin`` (the largest smallest margin).
        cone: ``exact`` (Clarabel), or ``inner`` / ``outer`` pyramids of ``facets`` facets (DAQP
            for ``min_norm``, Clarabel for ``margin``).
        scale: the force scale (N) the problem is solved in; default the largest reference force
            or bound at the first posture.
    """

    def __init__(self, contacts, objective: str = "min_norm", cone: str = "inner", facets: int = 4,
                 scale: float | None = None):
        if not isinstance(cone, str) or not isinstance(objective, str) or (cone, objective) not in PAIRS:
            raise ParameterError(f"ForceTracker: cone {cone!r} with objective {objective!r} is not offered; "
                                 f"choose from {sorted(PAIRS)}")
        if scale is not None:
            scale = checks.positive(scale, "scale")
        if isinstance(contacts, (str, bytes)) or not isinstance(contacts, (list, tuple)):
            raise ParameterError(f"contacts: expected a list of contacts (HumanoidContact), got {type(contacts).__name__}")
        self.contacts, self.objective, self.cone = list(contacts), objective, cone
        self.solver = PAIRS[cone, objective]
        self.n_f = sum(c.dim for c in self.contacts)
        self.cons = constraints(self.contacts, self.n_f, cone, facets)
        self.scale, self._model, self._n_z, self._layout = scale, None, None, None

    # -- per posture --------------------------------------------------------------------------
    def solve(self, f_0, R_f, G_b) -> Tracked:
        """The optimum at one posture, from its reference forces f_0, R_f = M[f, q_r] and G_b."""
        f_0, R_f, G_b = self._checked(f_0, R_f, G_b)
        if self.scale is None:
            self.scale = max(1.0, float(np.abs(f_0).max()), float(np.abs(self.cons.h).max(initial=0.0)))
        E, to_q = self._basis(R_f, G_b)
        rebuilt = E.shape[1] != self._n_z
        if rebuilt:
            self._n_z = E.shape[1]
        if E.shape[1] == 0:  # nothing to choose (a rigid grasp, R_f = 0): f = f_0, feasible or not
            status, z, t, time = self._fixed(f_0)
        else:
            status, z, t, time = (self._daqp if self.solver == "daqp" else self._clarabel)(f_0 / self.scale, E, rebuilt)
        if z is None:
            return Tracked(status, solve_time=time, rebuilt=rebuilt)
        z = z * self.scale
        f = f_0 + E @ z
        margin = float(self.cons.margins(f).min())
        value = t * self.scale if self.objective == "margin" else float(f @ f)
        res = Tracked(status, f, z, to_q @ z, value, margin, time, rebuilt)
        need = value if self.objective == "margin" else 0.0
        if res.ok and margin < need - FEASIBILITY_RTOL * self.scale:
            res.status, res.detail = "inaccurate", f"smallest margin {margin:.3g} N below {need:.3g} N"
        elif res.ok and self.objective == "margin" and value < -FEASIBILITY_RTOL * self.scale:
            # as optimize says it: the best smallest margin is negative, so no force satisfies them all
            res.status = "infeasible"
            res.detail = (f"the largest smallest margin is {value:.6g} N < 0: no force satisfies every "
                          f"constraint (the best point is kept in z, f)")
        return res

    def _checked(self, f_0, R_f, G_b):
        arrays = [np.asarray(a, dtype=float) for a in (f_0, R_f, G_b)]
        want = {"f_0": (self.n_f,), "R_f": (self.n_f, None), "G_b": (6, self.n_f)}
        for (name, shape), a in zip(want.items(), arrays, strict=True):
            if a.ndim != len(shape) or any(w is not None and w != s for w, s in zip(shape, a.shape, strict=True)):
                raise ParameterError(f"ForceTracker.solve: {name} has shape {a.shape}, expected "
                                     f"{tuple('n_q' if w is None else w for w in shape)} (n_f = {self.n_f})")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"ForceTracker.solve: {name} has non-finite values")
        return arrays

    def _fixed(self, f_0):
        """The answer when E has no columns: f_0 itself, if it satisfies every margin."""
        least = float(self.cons.margins(f_0).min(initial=np.inf))
        if least >= -FEASIBILITY_RTOL * self.scale:
            return "optimal", np.zeros(0), least / self.scale, None
        return "infeasible", None, None, None

    @staticmethod
    def _basis(R_f, G_b):
        """E (orthonormal, range R_f within ker G_b) and the map z -> q_r with R_f q_r = E z.

        The rank of G_b U_r is judged against G_b's largest row (not against G_b U_r itself): where
        range R_f lies in ker G_b already (a grasp's G, a stance without geometric terms), G_b U_r
        is round-off, and judged against itself it read as full rank (E empty)."""
        U, s, Vt = np.linalg.svd(R_f, full_matrices=False)
        r = singular_rank(s)
        N = null_basis(G_b @ U[:, :r], scale=float(np.linalg.norm(G_b, axis=1).max(initial=0.0)))
        return U[:, :r] @ N, (Vt[:r].T / s[:r]) @ N

    # -- DAQP (pyramids) ----------------------------------------------------------------------
    def _daqp(self, a, E, rebuilt):
        """The QP: minimize 1/2 |z|^2 + (E^T a) . z (1/2 |a + E z|^2 less a constant) subject
        to G (a + E z) + h >= 0, in units of the force scale."""
        import daqp

        G, h = self.cons.G, self.cons.h / self.scale
        A, upper = -G @ E, G @ a + h
        lower = np.full(upper.shape, -1e30)
        if rebuilt:
            self._model = daqp.Model()
            self._model.setup(np.eye(E.shape[1]), E.T @ a, A, upper, lower, np.zeros(upper.size, dtype=np.int32))
            self._model.settings = {"primal_tol": 1e-10, "dual_tol": 1e-10}
        else:
            self._model.update(f=E.T @ a, A=A, bupper=upper, blower=lower)
        z, _, flag, info = self._model.solve()
        status = "optimal" if flag > 0 else {-1: "infeasible", -3: "unbounded"}.get(flag, f"failed (DAQP {flag})")
        return status, (np.array(z) if flag > 0 else None), 0.0, info.get("solve_time")

    # -- Clarabel (exact cones) ---------------------------------------------------------------
    def _clarabel(self, a, E, rebuilt):
        A, b, q = self._conic_data(a, E)
        if rebuilt:
            self._model = self._conic_setup(A, b, q)
        else:
            self._model.update(q=q, b=b, A=A.ravel(order="F")[self._flat])
        sol = self._model.solve()
        text = str(sol.status)
        if "Solved" not in text:
            status = "infeasible" if "PrimalInfeasible" in text else "unbounded" if "DualInfeasible" in text \
                else f"failed ({text})"
            return status, None, None, sol.solve_time
        x = np.array(sol.x)
        return "optimal", x[:-1], float(x[-1]), sol.solve_time

    def _rows(self):
        """Where each block of Clarabel's rows sits: (zero row, linear rows, cone heads, cone
        tails), and the cones' data stacked (made once: the rows do not change with the posture)."""
        if self._layout is None:
            cons, at = self.cons, int(self.objective == "min_norm")
            n_lin, k = cons.G.shape[0], len(cons.socs)
            dims = [T.shape[0] for _, _, T in cons.socs]
            heads = (at + n_lin + np.concatenate([[0], np.cumsum([1 + d for d in dims[:-1]])]).astype(int))[:k]
            tails = np.concatenate([[], *(h + 1 + np.arange(d) for h, d in zip(heads, dims, strict=True))]).astype(int)
            C0 = np.array([c0 for c0, _, _ in cons.socs]).reshape(k, self.n_f)
            H0 = np.array([h0 for _, h0, _ in cons.socs])
            T = np.vstack([T for _, _, T in cons.socs]) if k else np.zeros((0, self.n_f))
            self._layout = (at, np.arange(at, at + n_lin), heads, tails, C0, H0, T, at + n_lin + sum(1 + d for d in dims))
        return self._layout

    def _conic_data(self, a, E):
        """Clarabel's A, b, q in x = [z, t]: the linear margins, each cone as (c0 f + h0 - t, T f)
        in SOC; for min_norm t = 0 (a zero-cone row) and the cost |a + E z|^2 less a constant."""
        at, lin, heads, tails, C0, H0, T, m = self._rows()
        nz, cons = E.shape[1], self.cons
        A, b = np.zeros((m, nz + 1)), np.zeros(m)
        A[lin, :nz], A[lin, nz], b[lin] = -cons.G @ E, 1.0, cons.G @ a + cons.h / self.scale
        A[heads, :nz], A[heads, nz], b[heads] = -C0 @ E, 1.0, C0 @ a + H0 / self.scale
        A[tails, :nz], b[tails] = -T @ E, T @ a
        if at:
            A[0, nz] = 1.0
            q = np.concatenate([2.0 * E.T @ a, [0.0]])
        else:
            q = np.concatenate([np.zeros(nz), [-1.0]])
        return A, b, q

    def _conic_setup(self, A, b, q):
        import clarabel
        import scipy.sparse as sps

        nz = A.shape[1] - 1
        n_lin = self.cons.G.shape[0]
        cones = ([clarabel.ZeroConeT(1)] if self.objective == "min_norm" else []) + [clarabel.NonnegativeConeT(n_lin)] \
            + [clarabel.SecondOrderConeT(1 + T.shape[0]) for _, _, T in self.cons.socs]
        # the pattern is every entry of the E columns and the t column's ones: fixed across postures
        mask = np.zeros(A.shape, dtype=bool)
        mask[:, :nz] = True
        mask[:, nz] = A[:, nz] != 0
        self._flat = np.flatnonzero(mask.ravel(order="F"))  # CSC order: column by column
        pattern = sps.csc_matrix(mask.astype(float))
        pattern.data = A.ravel(order="F")[self._flat]
        P = sps.csc_matrix(np.diag(np.r_[np.full(nz, 2.0), 0.0]) if self.objective == "min_norm"
                           else np.zeros((nz + 1, nz + 1)))
        if self.objective == "min_norm":  # the pattern of P holds the diagonal of z only
            P = sps.triu(P).tocsc()
        settings = clarabel.DefaultSettings()
        settings.verbose, settings.presolve_enable, settings.input_sparse_dropzeros = False, False, False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = CONIC_TOL
        return clarabel.DefaultSolver(P, q, pattern, b, cones, settings)
