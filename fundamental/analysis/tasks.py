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

from .. import checks
from ..checks import arguments
from ..core.algebra import BlockEvaluator
from ..core.blocks import BlockSystem
from ..core.dense import column_slices, dense, row_slices
from ..core.exact import exact_matrix, is_exact
from ..core.params import bind
from ..core.rational import ExplicitBlockEvaluator
from ..core.tolerance import RANK_RTOL, TINY, null_basis, numeric_rank, row_space_basis
from ..errors import ModelError, ParameterError

DEFAULT_RTOL = RANK_RTOL

DUAL = {"q": "tau", "q_r": "tau", "sigma": "eta", "sigma_r": "eta"}


@arguments()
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
    exact = []
    for name, value in params.items():
        try:
            exact.append(is_exact(value))
        except (ValueError, TypeError):  # numpy refuses a ragged nesting of lists
            raise ParameterError(f"{name}: expected a rectangular matrix (rows of equal length)") from None
    return all(exact)


def _rtol(value) -> float:
    try:
        return checks.real_scalar(value, "rtol", low=0.0, high=1.0, low_open=True, high_open=True)
    except ParameterError as e:
        raise ParameterError(f"{e} (the tolerance must be positive, below 1)") from None


def _names(value, what: str) -> tuple:
    """A list of variable names (a single name is not split into its letters)."""
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise ModelError(f"{what}: expected a list of variable names, got {type(value).__name__} {value!r}")
    for v in value:
        if not isinstance(v, str):
            raise ModelError(f"{what}: variable names are text, got {v!r}")
    return tuple(value)


def _params(system, params) -> dict:
    """``params`` checked as a dict with every parameter of ``system`` and no other (the numeric
    path's ``bind`` says the same; the exact path needs it before it reads a matrix)."""
    if not isinstance(params, dict):
        raise ParameterError(f"params: expected a dict from parameter names to matrices, got {type(params).__name__}")
    unknown = sorted(map(str, set(params) - set(system.parameters)))
    missing = sorted(set(system.parameters) - set(params))
    if unknown:
        raise ParameterError(f"params: unknown parameter(s) {unknown}; {system.title} takes {sorted(system.parameters)}")
    if missing:
        raise ParameterError(f"params: missing parameter(s) {missing}; {system.title} takes {sorted(system.parameters)}")
    for name, value in params.items():
        if isinstance(value, (str, bytes)) or value is None:
            raise ParameterError(f"{name}: expected a matrix of numbers or SymPy expressions, got {value!r}")
    return params


def _exact_entries(name: str, m: sp.Matrix):
    """Every entry real (not provably complex) and finite: an exact matrix holds no I, nan or oo."""
    for (i, j), x in np.ndenumerate(np.array(m.tolist(), dtype=object)):
        if x.has(sp.nan, sp.oo, -sp.oo, sp.zoo) or x.is_real is False:
            raise ParameterError(f"{name}[{i}, {j}]: entries must be finite real numbers or real expressions, "
                                 f"got {x}")


def _exact_spd(name: str, m: sp.Matrix):
    """The exact counterpart of ``core.params.check_spd``: square, symmetric exactly, positive
    definite (decided exactly for numbers; refused when provably not for expressions)."""
    if m.rows != m.cols:
        raise ParameterError(f"{name}: a stiffness must be square (SPD), got shape {m.shape}")
    if not sp.simplify(m - m.T).is_zero_matrix:
        raise ParameterError(f"{name}: a stiffness must be symmetric (SPD); {name} - {name}^T is not zero")
    if m.free_symbols:
        definite = m.is_positive_definite
        if definite is False:
            raise ParameterError(f"{name}: a stiffness must be positive definite; this one is not for any value "
                                 f"of {sorted(map(str, m.free_symbols))}")
        return
    minors = [m[:k, :k].det() for k in range(1, m.rows + 1)]  # Sylvester: every leading minor > 0
    bad = next((k for k, d in enumerate(minors, 1) if not d > 0), None)
    if bad is not None:
        raise ParameterError(f"{name}: a stiffness must be positive definite; its leading {bad} x {bad} minor is "
                             f"{minors[bad - 1]}")


def _exact_bind(system, params: dict) -> tuple[dict, dict]:
    """Exact matrices for every parameter, their sizes bound, and the checks ``bind`` makes on
    numbers: 2-D, of the declared shape, sizes in agreement, real and finite, SPD stiffnesses."""
    mats, sizes, source = {}, {}, {}
    for name, p in system.parameters.items():
        m = exact_matrix(params[name], name)
        for dim, got in zip((p.rows, p.cols), m.shape, strict=True):
            dim = sp.sympify(dim)
            if dim.is_Integer and int(dim) != got:
                raise ParameterError(f"{name}: expected shape {(p.rows, p.cols)}, got {m.shape}")
            if dim.is_Symbol:
                if dim in sizes and sizes[dim] != got:
                    raise ParameterError(f"size conflict on {dim}: {source[dim]} {mats[source[dim]].shape} gives "
                                         f"{dim} = {sizes[dim]}, but {name} {m.shape} gives {dim} = {got}")
                sizes.setdefault(dim, got)
                source.setdefault(dim, name)
        _exact_entries(name, m)
        if p.structure == "spd":
            _exact_spd(name, m)
        mats[name] = m
    for name, p in system.parameters.items():  # compound sizes (n_f + n_h) once every symbol is bound
        want = tuple(int(sp.sympify(d).subs(sizes)) for d in (p.rows, p.cols))
        if want != mats[name].shape:
            raise ParameterError(f"{name}: expected shape {(p.rows, p.cols)} = {want}, got {mats[name].shape}")
    return sizes, mats


class SolutionSpace:
    """A basis of the FGE's solutions, numeric or exact, with its variables' row blocks."""

    def __init__(self, system, params: dict, rtol: float = DEFAULT_RTOL):
        rtol = _rtol(rtol)
        if not isinstance(system, BlockSystem):
            raise ModelError(f"system: expected a BlockSystem (fundamental.models), got {type(system).__name__}")
        if not system.variables or not system.equations:
            raise ModelError("system: an empty system has no solution space to analyse")
        params = _params(system, params)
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
        zero, nonzero = _names(zero, "zero"), _names(nonzero, "nonzero")
        names = set(self.system.variable_names)
        for what, given in (("zero", zero), ("nonzero", nonzero)):
            for v in given:
                if v not in names:
                    raise ModelError(f"{what}: unknown variable {v!r} in the task; variables are "
                                     f"{self.system.variable_names}")
        both = set(zero) & set(nonzero)
        if both:
            raise ModelError(f"zero, nonzero: variables {sorted(both)} are asked to be both zero and non-zero")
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
    """Phi with exact entries, from SymPy (or integer) matrices, checked as ``bind`` checks numbers."""
    sizes, mats = _exact_bind(system, _params(system, params))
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
    (ker J^T), hyperstatic (ker [J^T; G]); each with the dimension of its subspace.

    Raises:
        ParameterError: params without G or J, entries that are not real numbers (or, exact,
            real SymPy expressions), G and J of different contact counts, a bad rtol.
    """
    rtol = _rtol(rtol)
    if not isinstance(params, dict) or "G" not in params or "J" not in params:
        raise ParameterError("params: expected a dict with the grasp matrix G and the hand Jacobian J")
    alg = _Exact() if _is_exact({"G": params["G"], "J": params["J"]}) else _Numeric(rtol)
    G, J = params["G"], params["J"]
    if isinstance(alg, _Exact):
        G, J = exact_matrix(G, "G"), exact_matrix(J, "J")
        _exact_entries("G", G)
        _exact_entries("J", J)
    else:
        G, J = checks.real_array(G, "G", ndim=2), checks.real_array(J, "J", ndim=2)
    if G.shape[1] != J.shape[0]:
        raise ParameterError(f"G, J: G (n_w x n_c) and J (n_c x n_q) disagree on n_c: G {G.shape}, J {J.shape}")
    if isinstance(alg, _Exact):
        JtG = sp.Matrix.vstack(J.T, G)
        shape = lambda m: m.shape  # noqa: E731
    else:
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
