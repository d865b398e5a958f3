"""Manipulation tasks as patterns of nullity (docs/theory/tasks.md) and the classical grasp classes.

A task is a solution of the FGE in which some variables vanish and others do not. From a basis
N of the solution space (the null space of the whole coefficient matrix): restrict to the
subspace where the "zero" variables vanish, then keep the directions that move the "non-zero"
ones. Numbers use rank-revealing SVDs with a scale-aware tolerance: the solution space is the
null space of Phi at ``rtol`` times Phi's largest singular value; its basis is orthonormal, so
a variable's block counts as non-zero where its singular values exceed ``rtol`` (against 1,
not against the block's own size, which would count pure round-off). Exact inputs
(integers, rationals, SymPy expressions) use exact arithmetic. No result depends on an
exact-zero test of floating-point numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..core.algebra import BlockEvaluator
from ..core.dense import column_slices, dense, row_slices
from ..core.exact import exact_matrix, is_exact
from ..core.params import bind
from ..core.rational import ExplicitBlockEvaluator
from ..core.tolerance import RANK_RTOL, TINY, null_basis, numeric_rank, row_space_basis
from ..errors import ModelError, ParameterError

DEFAULT_RTOL = RANK_RTOL

DUAL = {"q": "tau", "q_r": "tau", "sigma": "eta", "sigma_r": "eta"}


def named_tasks(system) -> dict:
    """The tasks of docs/theory/tasks.md for this system: name -> (zero, nonzero)."""
    command = system.default_inputs[-1]
    return {
        "internal": (["w_e"], []),
        "external": ([], ["w_e"]),
        "pure_squeeze": (["w_e", "u"], ["f"]),
        "spurious_squeeze": (["w_e"], ["f", "u"]),
        "kinematic_grasp_displacement": (["w_e", "f"], ["u"]),
        "redundant_motion": (["w_e", "f", "u"], ["q"]),
        "external_structural_force": ([command, DUAL.get(command, command)], ["f", "w_e"]),
    }


@dataclass
class Task:
    """A task's answer: feasible or not, its dimension and a basis split by variable block."""

    zero: tuple
    nonzero: tuple
    feasible: bool
    dimension: int
    basis: dict = field(default_factory=dict)  # variable -> (size x dimension) array or Matrix

    def __str__(self):
        head = f"zero {list(self.zero)}, non-zero {list(self.nonzero)}: "
        return head + (f"feasible, dimension {self.dimension}" if self.feasible else "not feasible")


class _Numeric:
    """Ranks against a reference scale, not each matrix's own largest singular value: a block
    of an orthonormal basis that is pure round-off must count as zero (the exact-zero trap in
    another guise), so blocks of bases are measured against 1."""

    def __init__(self, rtol):
        self.rtol = rtol

    def null(self, a, scale=1.0):
        return null_basis(a, self.rtol, scale)

    def rank(self, a, scale=1.0):
        return numeric_rank(a, self.rtol, scale)

    def range_complement(self, a, scale=1.0):
        """Directions (orthonormal columns) along which ``a`` does not vanish."""
        return row_space_basis(a, self.rtol, scale)

    def mul(self, a, b):
        return a @ b

    def stack(self, parts, cols):
        return np.vstack(parts) if parts else np.zeros((0, cols))


class _Exact:
    def null(self, a, scale=None):  # exact: no scale
        a = sp.Matrix(a)
        if a.rows == 0:
            return sp.eye(a.cols)
        ns = a.nullspace()
        return sp.Matrix.hstack(*ns) if ns else sp.zeros(a.cols, 0)

    def rank(self, a, scale=None):
        return sp.Matrix(a).rank() if sp.Matrix(a).rows else 0

    def range_complement(self, a, scale=None):
        a = sp.Matrix(a)
        if a.rows == 0:
            return sp.zeros(a.cols, 0)
        rows = a.rowspace()
        return sp.Matrix.vstack(*rows).T if rows else sp.zeros(a.cols, 0)

    def mul(self, a, b):
        return a * b

    def stack(self, parts, cols):
        return sp.Matrix.vstack(*parts) if parts else sp.zeros(0, cols)


def _is_exact(params: dict) -> bool:
    return all(is_exact(v) for v in params.values())


class SolutionSpace:
    """A basis of the FGE's solutions, numeric or exact, with its variables' row blocks."""

    def __init__(self, system, params: dict, rtol: float = DEFAULT_RTOL):
        if not rtol > 0:
            raise ParameterError(f"the tolerance must be positive, got {rtol}")
        if not system.variables or not system.equations:
            raise ModelError("an empty system has no solution space to analyse")
        self.system = system
        self.exact = _is_exact(params)
        self.alg = _Exact() if self.exact else _Numeric(rtol)
        if self.exact:
            phi, self.rows = _exact_phi(system, params)
        else:
            sizes, arrays = bind(system, params)
            phi = dense(system, BlockEvaluator(arrays, sizes))
            self.rows = column_slices(system, sizes)
        scale = None if self.exact else np.linalg.norm(phi, 2)  # Phi's own scale
        self.basis = self.alg.null(phi, scale)  # orthonormal: its blocks are measured against 1

    def block(self, name, basis=None):
        """The rows of ``basis`` (default: the solution basis) that hold variable ``name``."""
        basis = self.basis if basis is None else basis
        s = self.rows[name]
        return basis[s.start:s.stop, :]

    def task(self, zero=(), nonzero=()) -> Task:
        """Is there a solution with the ``zero`` variables zero and the ``nonzero`` ones not?

        Raises:
            ModelError: an unknown variable, or one asked to be both zero and non-zero.
        """
        zero, nonzero = tuple(zero), tuple(nonzero)
        names = set(self.system.variable_names)
        for v in zero + nonzero:
            if v not in names:
                raise ModelError(f"unknown variable {v!r} in the task; variables are {self.system.variable_names}")
        both = set(zero) & set(nonzero)
        if both:
            raise ModelError(f"variables {sorted(both)} are asked to be both zero and non-zero")
        alg, N = self.alg, self.basis
        cols = N.shape[1]
        Z = alg.stack([self.block(v) for v in zero], cols)
        N1 = alg.mul(N, alg.null(Z)) if zero else N  # solutions where the zero variables vanish
        if not nonzero:
            dim = N1.shape[1]
            return Task(zero, nonzero, dim > 0, dim, self._split(N1))
        feasible = all(alg.rank(self.block(v, N1)) > 0 for v in nonzero)
        V = alg.stack([self.block(v, N1) for v in nonzero], N1.shape[1])
        T = alg.mul(N1, alg.range_complement(V))  # directions that move the non-zero variables
        dim = T.shape[1] if feasible else 0
        return Task(zero, nonzero, feasible, dim, self._split(T) if feasible else {})

    def _split(self, basis) -> dict:
        return {v: self.block(v, basis) for v in self.system.variable_names}


def _exact_phi(system, params):
    """Phi with exact entries, from SymPy (or integer) matrices."""
    mats = {k: exact_matrix(v, k) for k, v in params.items()}
    sizes = {}
    for name, p in system.parameters.items():
        for d, got in zip((p.rows, p.cols), mats[name].shape, strict=True):
            sizes[sp.sympify(d)] = got
    ev = ExplicitBlockEvaluator(mats, factor=False)
    rows = row_slices(system, sizes)
    cols = column_slices(system, sizes)
    n_r, n_c = max(s.stop for s in rows.values()), max(s.stop for s in cols.values())
    phi = sp.zeros(n_r, n_c)
    for (i, j), poly in system.poly_blocks().items():
        r, c = rows[system.equations[i].name], cols[system.variables[j].name]
        phi[r, c] = ev.sympy(ev(poly, r.stop - r.start, c.stop - c.start))
    return phi, cols


def task(system, params: dict, zero=(), nonzero=(), rtol: float = DEFAULT_RTOL) -> Task:
    """Is there a solution with the ``zero`` variables zero and the ``nonzero`` ones not?"""
    return SolutionSpace(system, params, rtol).task(zero, nonzero)


def all_named_tasks(system, params: dict, rtol: float = DEFAULT_RTOL) -> dict:
    """Every named task of ``named_tasks`` on one solution space: name -> Task."""
    space = SolutionSpace(system, params, rtol)
    return {name: space.task(z, nz) for name, (z, nz) in named_tasks(system).items()}


def grasp_classes(params: dict, rtol: float = DEFAULT_RTOL) -> dict:
    """docs/theory/tasks.md: graspable (ker G), indeterminate (ker G^T), redundant (ker J), defective
    (ker J^T), hyperstatic (ker [J^T; G]); each with the dimension of its subspace."""
    alg = _Exact() if _is_exact({"G": params["G"], "J": params["J"]}) else _Numeric(rtol)
    G, J = params["G"], params["J"]
    if isinstance(alg, _Exact):
        G, J = exact_matrix(G, "G"), exact_matrix(J, "J")
        JtG = sp.Matrix.vstack(J.T, G)
        shape = lambda m: m.shape  # noqa: E731
    else:
        G, J = np.asarray(G, dtype=float), np.asarray(J, dtype=float)
        JtG = np.vstack([J.T, G])
        shape = np.shape
    def r(m):  # G and J against their own scale (they are data, not bases)
        return alg.rank(m) if isinstance(alg, _Exact) else alg.rank(m, max(np.linalg.norm(m, 2), TINY))
    dims = {
        "graspable": shape(G)[1] - r(G),
        "indeterminate": shape(G)[0] - r(G),
        "redundant": shape(J)[1] - r(J),
        "defective": shape(J)[0] - r(J),
        "hyperstatic": shape(JtG)[1] - r(JtG),
    }
    return {k: (v > 0, v) for k, v in dims.items()}
