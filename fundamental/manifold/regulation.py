"""Grasp compliance regulation on the equilibrium manifold (docs/theory/manifold.md).

With variable stiffness actuators the grasp compliance C_g = M[u, w_e] depends on the
commands and on the stiffness inputs p. Regulation steers those controls until C_g (all of
it, chosen entries, compliances along chosen directions, or its eigenvalues) reaches a target
while the object stays still:

1. at the current equilibrium the controls that keep du = 0 to first order span the null space
   N of M[u, controls] (the canonical form's maps);
2. the sensitivity D of the compliance error along each column of N is a difference between
   the equilibrium here and one a small step away, held at the same object pose (``hold``);
3. a Gauss-Newton step -D^+ e in those directions, shortened to ``max_step``, to the stiffness
   range and, with ``friction``, until every contact force stays in its cone;
4. ``hold`` corrects the step back onto the manifold with the object at its start pose, so
   the size of du stays at Newton's tolerance all along.

It stops when the relative error is below ``tol`` (reached) or when it no longer decreases: the
target is then out of reach, and the result says what limits it (a stiffness input at its
bound, a friction cone, or fewer independent directions than the target asks for).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import real_array
from ..core.tolerance import numeric_rank
from ..errors import ConvergenceError, ParameterError
from .equations import Equilibrium, EquilibriumEquations
from .newton import _columns, check_equilibrium, hold

KINDS = ("matrix", "directions", "eigenvalues")
MAX_STEPS = 10_000  # each step is a few held Newton solves: more would not end in a working day
STALL_WINDOW, STALL_DECREASE = 6, 0.02  # out of reach: the error fell less than 2 % over 5 steps


@dataclass
class Regulation:
    """A regulation run: the equilibria visited, the relative compliance error and the object's
    displacement from its start at each, ``status`` (reached / out of reach) and ``limits`` (what
    stopped it, when it did not reach)."""
    equilibria: list
    errors: list
    displacements: list
    status: str
    limits: list = field(default_factory=list)
    target: np.ndarray = None
    achieved: np.ndarray = None

    @property
    def reached(self) -> bool:
        """Whether the target was reached to the tolerance."""
        return self.status == "reached"


def _entries(entries, n: int) -> list:
    """The (i, j) entries of C_g to match: a non-empty list of index pairs of an n x n matrix."""
    if not isinstance(entries, (list, tuple)) or not entries:
        raise ParameterError(f"entries: expected a non-empty list of (i, j) pairs indexing the {n} x {n} C_g, got "
                             f"{type(entries).__name__} {entries!r:.60}")
    out = []
    for e in entries:
        if not isinstance(e, (list, tuple)) or len(e) != 2:
            raise ParameterError(f"entries: expected (i, j) pairs indexing the {n} x {n} C_g, got {e!r:.60}")
        out.append(tuple(checks.count(k, f"entries (index of the {n} x {n} C_g)", least=0, most=n - 1) for k in e))
    return out


def _directions(directions, n: int, count: int) -> np.ndarray:
    """The rows of ``directions`` as unit n-vectors, one per target value: finite, non-zero.

    Raises:
        ParameterError: naming ``directions``: missing, not real, non-finite, of another shape,
            or a row of zero length (it has no direction, and d^T C_g d would be 0 for any C_g).
    """
    if directions is None:
        raise ParameterError(f"directions: kind 'directions' needs one {n}-vector per target value ({count})")
    d = checks.real_array(directions, "directions")
    if d.ndim == 1 and count == 1:
        d = d[None]
    if d.shape != (count, n):
        raise ParameterError(f"directions: one {n}-vector per target value ({count}), expected shape ({count}, {n}), "
                             f"got {d.shape}")
    lengths = np.linalg.norm(d, axis=1)
    scale = float(np.abs(d).max(initial=0.0))
    for i, length in enumerate(lengths):
        if not length > 0 or length <= 1e3 * np.finfo(float).eps * scale:
            raise ParameterError(f"directions: row {i} has zero length ({d[i].tolist()}): no direction to regulate")
    return d / lengths[:, None]


class _Objective:
    """The compliance error: its kind, the target, and which part of C_g it reads."""

    def __init__(self, eqs, target, kind, entries, directions):
        if kind not in KINDS:
            raise ParameterError(f"regulation target kind {kind!r} is not one of {KINDS}")
        n = eqs.n_w
        self.kind = kind
        t = real_array(target, "regulation target")
        if kind == "matrix":
            if t.shape != (n, n):
                raise ParameterError(f"regulation target: C_g is {n} x {n}, got shape {t.shape}")
            self.entries = [(i, j) for i in range(n) for j in range(n)] if entries is None else _entries(entries, n)
            self.target = np.array([t[i, j] for i, j in self.entries])
        elif kind == "directions":
            self.directions = _directions(directions, n, t.size)
            self.target = t.ravel()
        else:
            if t.ndim != 1 or not 1 <= t.size <= n:
                raise ParameterError(f"regulation eigenvalues: 1 to {n} values (the smallest first), got {t.shape}")
            self.target = t
        if not np.all(np.isfinite(self.target)):
            raise ParameterError("regulation target: values must be finite")
        if kind != "matrix" and not np.all(self.target > 0):  # a stable grasp's sym(C_g) is positive definite
            raise ParameterError(f"regulation target: compliances along directions and eigenvalues of sym(C_g) are "
                                 f"positive, got {self.target.tolist()}")
        self.scale = max(float(np.abs(self.target).max()), 1e-300)

    def values(self, C) -> np.ndarray:
        if self.kind == "matrix":
            return np.array([C[i, j] for i, j in self.entries])
        if self.kind == "directions":
            return np.einsum("ki,ij,kj->k", self.directions, C, self.directions)
        return np.linalg.eigvalsh((C + C.T) / 2)[:self.target.size]

    def error(self, C) -> np.ndarray:
        return (self.values(C) - self.target) / self.scale


@arguments()
def regulate(eqs: EquilibriumEquations, target, start: Equilibrium | None = None, kind: str = "matrix",
             entries=None, directions=None, controls=None, friction: float | None = None, tol: float = 1e-6,
             max_steps: int = 100, max_step: float = 0.1) -> Regulation:
    """Steer the controls (default: the command and the stiffness inputs) from ``start`` (default:
    the reference) until C_g matches ``target`` to ``tol`` (relative), the object still.

    ``kind``: ``matrix`` (``target`` n_w x n_w; ``entries``: the (i, j) to match, default all),
    ``directions`` (``target``: compliances d^T C_g d along the rows of ``directions``) or
    ``eigenvalues`` (``target``: the smallest eigenvalues of sym(C_g), ascending).

    Raises:
        ParameterError: a bad target, control or step; a start that is not an equilibrium.
    """
    tol = checks.positive(tol, "tol")
    max_step = checks.positive(max_step, "max_step")
    max_steps = checks.count(max_steps, "max_steps", most=MAX_STEPS)
    kind = checks.choice(kind, "kind", KINDS)
    if friction is not None:
        friction = checks.positive(friction, "friction")
    start = start or eqs.reference()
    check_equilibrium(eqs, start)
    controls = [n for n, _ in eqs.inputs if n != "w_e"] if controls is None else controls
    cols = _columns(eqs, controls)
    goal = _Objective(eqs, target, kind, entries, directions)
    run = _Run(eqs, goal, start, cols, controls, friction, max_step)
    return run.go(tol, max_steps)


class _Run:
    """The state of one regulation: the trajectory so far and the limits met."""

    def __init__(self, eqs, goal, start, cols, controls, friction, max_step):
        self.eqs, self.goal, self.cols, self.controls = eqs, goal, cols, controls
        self.friction, self.max_step = friction, max_step
        self.pose, self.u0 = start.pose.copy(), eqs.displacement(start)
        self.eq = eqs.evaluated(start)
        self.C = eqs.compliance(self.eq)
        self.out = Regulation([self.eq], [self._norm(goal.error(self.C))], [0.0], "running", target=goal.target)
        self.frozen: set = set()
        if friction is not None:  # said first: a start outside the cones limits every step after it
            margins = eqs.friction_margins(self.eq.forces, friction)
            outside = [int(i) for i in np.flatnonzero(margins < 0)]
            if outside:
                self.out.limits.append(f"the start is already outside the friction cones of contacts {outside} "
                                       f"(margins {np.round(margins[outside], 6).tolist()}); a step is taken only "
                                       f"into the cones")

    def _norm(self, e) -> float:
        return float(np.abs(e).max())

    def go(self, tol, max_steps) -> Regulation:
        for _ in range(max_steps):
            if self.out.errors[-1] <= tol:
                return self._end("reached")
            if not self._step():
                return self._end("out of reach")
            recent = self.out.errors[-STALL_WINDOW:]
            if len(recent) == STALL_WINDOW and recent[-1] > (1 - STALL_DECREASE) * recent[0]:
                self.out.limits.append(f"the error stopped decreasing (by {1 - recent[-1] / recent[0]:.1%} over the "
                                       f"last {STALL_WINDOW - 1} steps): the closest compliance on this way is "
                                       f"{recent[-1]:.2e} from the target")
                self._explain_end()
                return self._end("out of reach")
        return self._end("reached" if self.out.errors[-1] <= tol else "out of reach")

    def _end(self, status) -> Regulation:
        self.out.status, self.out.achieved = status, self.goal.values(self.C)
        if status != "reached" and not self.out.limits:
            self.out.limits.append(f"no convergence in the steps allowed (error {self.out.errors[-1]:.2e})")
        return self.out

    def _null_space(self) -> np.ndarray:
        """Control directions (in the stacked input vector) that keep du = 0 to first order."""
        eqs = self.eqs
        free = [c for c in self.cols if c not in self.frozen]
        M = eqs.tangent(self.eq)[:eqs.n_w][:, free]
        _, s, Vt = np.linalg.svd(M)
        r = numeric_rank(M)
        N = np.zeros((eqs.input_vector(self.eq.inputs).size, Vt.shape[0] - r))
        N[free] = Vt[r:].T
        return N

    def _moved(self, dx) -> Equilibrium | None:
        """The equilibrium after the control step dx, held at the start pose; None if it fails."""
        eqs = self.eqs
        x = eqs.input_vector(self.eq.inputs) + dx
        if not self._in_range(x):
            return None
        dz = eqs.tangent(self.eq) @ dx
        guess = eqs._step(self.eq, dz).with_inputs(**eqs.input_dict(x))
        try:
            return hold(eqs, self.pose, guess, self.controls)
        except ConvergenceError:
            return None

    def _in_range(self, x) -> bool:
        vsa = self.eqs.vsa
        if vsa is None:
            return True
        p = vsa.p_ref + self.eqs.input_dict(x)["p"]
        return bool(np.all(p >= vsa.lower - 1e-12) and np.all(p <= vsa.upper + 1e-12))

    def _sensitivity(self, N) -> np.ndarray:
        """D[:, k]: the change of the error along N[:, k], by a held step of length h."""
        e0, cols = self.goal.error(self.C), []
        for k in range(N.shape[1]):
            for h in (1e-6, -1e-6):  # the other side when the first leaves the stiffness range
                moved = self._moved(h * N[:, k])
                if moved is not None:
                    cols.append((self.goal.error(self.eqs.compliance(moved)) - e0) / h)
                    break
            else:
                cols.append(np.zeros_like(e0))
        return np.column_stack(cols) if cols else np.zeros((e0.size, 0))

    def _step(self) -> bool:
        N = self._null_space()
        if N.shape[1] == 0:
            self.out.limits.append("no control moves the compliance while the object stays still")
            return False
        D = self._sensitivity(N)
        e = self.goal.error(self.C)
        dy = -np.linalg.lstsq(D, e, rcond=None)[0]
        dx = N @ dy
        if np.linalg.norm(dx) > self.max_step:
            dx *= self.max_step / np.linalg.norm(dx)
        dx = self._clip(dx)
        if dx is None:
            return self._step() if self._frozen_more() else False
        for _ in range(12):  # shorten until the error falls and the forces stay in their cones
            moved = self._moved(dx)
            if moved is not None and self._inside(moved):
                C = self.eqs.compliance(moved)
                if self._norm(self.goal.error(C)) < self.out.errors[-1]:
                    self._accept(moved, C)
                    return True
            dx = dx / 2
        self._explain(D, e)
        return False

    def _clip(self, dx):
        """The step dx shortened to stay in the stiffness range; None when an input at its bound blocks it."""
        vsa = self.eqs.vsa
        if vsa is None:
            return dx
        x = self.eqs.input_vector(self.eq.inputs)
        p, dp = vsa.p_ref + self.eqs.input_dict(x)["p"], self.eqs.input_dict(dx)["p"]
        room = np.where(dp > 0, vsa.upper - p, np.where(dp < 0, vsa.lower - p, np.inf))
        with np.errstate(divide="ignore", invalid="ignore"):
            alpha = np.min(np.where(dp != 0, room / dp, np.inf), initial=1.0)
        self._blocking = [j for j in range(dp.size) if dp[j] != 0 and abs(room[j] / dp[j]) < 1e-9]
        return dx * alpha if alpha > 1e-9 else None

    def _frozen_more(self) -> bool:
        """Freeze the stiffness inputs at their bounds (the step is recomputed without them)."""
        offset = _columns(self.eqs, ["p"])[0]
        new = {offset + j for j in self._blocking} - self.frozen
        for c in sorted(new):
            self.out.limits.append(f"stiffness input p[{c - offset}] at its bound")
        self.frozen |= new
        return bool(new)

    def _inside(self, eq) -> bool:
        if self.friction is None:
            return True
        margins = self.eqs.friction_margins(eq.forces, self.friction)
        if np.all(margins >= 0):
            return True
        self._outside = [int(i) for i in np.flatnonzero(margins < 0)]
        return False

    def _accept(self, eq, C):
        self.eq, self.C = eq, C
        self.out.equilibria.append(eq)
        self.out.errors.append(self._norm(self.goal.error(C)))
        self.out.displacements.append(float(np.abs(self.eqs.displacement(eq) - self.u0).max()))

    def _explain_end(self):
        """What bounds the run when it stops: fewer directions than target values, and the
        stiffness inputs at (or within 1 % of) their bounds."""
        if self.friction is not None:
            margins = self.eqs.friction_margins(self.eq.forces, self.friction)
            edge = self.friction * np.abs(self.eqs.normal_forces(self.eq.forces))
            near = [i for i in range(margins.size) if margins[i] <= 0.01 * edge[i]]
            if near:
                self.out.limits.append(f"the friction cones of contacts {near} (their forces at the cones' edge)")
        free = self._null_space().shape[1]
        if free < self.goal.target.size:
            self.out.limits.append(f"the target sets {self.goal.target.size} values; the controls that keep the "
                                   f"object still span {free} directions, so most targets are off the manifold")
        vsa = self.eqs.vsa
        if vsa is None:
            return
        p = vsa.p_ref + self.eq.inputs["p"]
        span = np.where(np.isfinite(vsa.upper - vsa.lower), vsa.upper - vsa.lower, 1.0)
        near = [j for j in range(p.size) if min(p[j] - vsa.lower[j], vsa.upper[j] - p[j]) <= 0.01 * span[j]]
        if near:
            self.out.limits.append(f"stiffness inputs {near} at their bounds")

    def _explain(self, D, e):
        """Why no step reduces the error: friction, the stiffness range, or too few directions."""
        if getattr(self, "_outside", None):
            self.out.limits.append(f"the friction cones of contacts {self._outside}")
        r = numeric_rank(D) if D.size else 0
        if D.shape[1] and r < e.size:
            self.out.limits.append(f"the target asks for {e.size} values, the controls that keep the object still "
                                   f"move only {r} of them independently here")
        if not self.out.limits:
            self.out.limits.append("no shorter step reduces the error (a local minimum of the mismatch)")
