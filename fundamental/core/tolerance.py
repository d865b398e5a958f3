"""The numerical tolerance policy: one place for every threshold and every rank decision.

A rank is the number of singular values above ``rtol`` times a *scale*: by default the matrix's
own largest singular value (a relative test, right for data such as G or a pivot block), or a
reference the caller names (1 for a block of an orthonormal basis, whose round-off must count as
zero however small the block is). Range and null-space bases come from the same SVD and the same
threshold, so a rank and its basis never disagree.

Named constants (each used wherever its decision is made):

* ``RANK_RTOL``: singular values below this fraction of the scale are zero (pivot blocks, ranks of
  G, J, R_f, solution spaces, ellipsoid axes).
* ``SYMMETRY_RTOL``: a stiffness whose relative asymmetry ||K - K^T|| / ||K|| exceeds this is refused.
* ``STRUCTURE_RTOL``: a value declared symmetric for generated C may differ from its transpose by
  this fraction of its largest entry.
* ``C_PIVOT_RTOL``: the generated C reports a singular factorization when a pivot falls below this
  fraction of the largest pivot. Above it an ill-conditioned pivot block is solved and its
  condition estimate decides (code 5, inaccurate, with the outputs): at 1e-12 a block of
  condition 1e12 was called singular although the outputs were right to 1e-2 and flagged.
* ``RESIDUAL_RTOL``: a linear-solver solve in generated C whose relative residual exceeds this is
  reported as failed.
* ``COMPARE_RTOL``: the default tolerance of a symbolic-against-numeric comparison.
* ``ACCURACY_RTOL``: a numeric canonical form whose estimated relative error exceeds this (fewer
  than six digits may be right) warns (``AccuracyWarning``); the estimate is on the form either way.
* ``FEASIBILITY_RTOL``: a force optimum may violate its constraints by this fraction of the force
  scale before it is called inaccurate.
* ``SMALL_BLOCK``: in a comparison, a block whose norm is below this fraction of the largest map
  is measured against that largest map (round-off of an exact cancellation is judged against the
  scale of the problem).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

from .. import checks

RANK_RTOL = 1e-9
SYMMETRY_RTOL = 1e-10
STRUCTURE_RTOL = 1e-12
C_PIVOT_RTOL = 1e-15
RESIDUAL_RTOL = 1e-8
COMPARE_RTOL = 1e-8
SMALL_BLOCK = 1e-6
FEASIBILITY_RTOL = 1e-6
ACCURACY_RTOL = 1e-6
TINY = 1e-300  # guards divisions by a norm that may be exactly zero


def singular_rank(s: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> int:
    """How many singular values ``s`` (descending) lie above ``rtol`` times the scale."""
    if not s.size:
        return 0
    ref = s[0] if scale is None else scale
    return int(np.sum(s > rtol * max(ref, TINY)))


def _matrix(a, rtol, scale) -> tuple:
    """The arguments of a rank decision, checked by the vocabulary: ``a`` a finite real 2-D array
    (booleans, text, complex numbers, NaN and other shapes refused, not cast), ``rtol`` a positive
    number, ``scale`` None or a finite number >= 0."""
    a = checks.real_array(a, "a", ndim=2)
    rtol = checks.positive(rtol, "rtol")
    if scale is not None:
        scale = checks.real_scalar(scale, "scale", low=0.0)
    return a, rtol, scale


def numeric_rank(a: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> int:
    """The numerical rank of ``a``: singular values above ``rtol`` times ``scale``.

    Args:
        a: a finite real 2-D array (an empty one has rank 0).
        rtol: the relative threshold, a positive number.
        scale: the reference the threshold is relative to, a finite number >= 0; ``None`` means
            the largest singular value of ``a`` itself.

    Raises:
        ParameterError: ``a`` not a finite real 2-D array, ``rtol`` not positive, a bad ``scale``
            (each named, with the shape or the value).

    Example:
        >>> numeric_rank(np.diag([1.0, 1e-12]))
        1
    """
    a, rtol, scale = _matrix(a, rtol, scale)
    if a.size == 0:
        return 0
    return singular_rank(np.linalg.svd(a, compute_uv=False), rtol, scale)


def split(a: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None):
    """(rank, U, s, V^T) of one full SVD of ``a``: the columns of U and rows of V^T before
    ``rank`` span the range and the row space, those after it the left and right null spaces
    (arguments as ``numeric_rank``'s)."""
    a, rtol, scale = _matrix(a, rtol, scale)
    u, s, vt = np.linalg.svd(a)
    return singular_rank(s, rtol, scale), u, s, vt


def range_basis(a: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> np.ndarray:
    """An orthonormal basis (columns) of the range of ``a`` (arguments as ``numeric_rank``'s)."""
    a, rtol, scale = _matrix(a, rtol, scale)
    if a.size == 0:
        return np.zeros((a.shape[0], 0))
    u, s, _ = np.linalg.svd(a, full_matrices=False)
    return u[:, :singular_rank(s, rtol, scale)]


def null_basis(a: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> np.ndarray:
    """An orthonormal basis (columns) of the null space of ``a``; a matrix with no rows
    constrains nothing, so its null space is everything (arguments as ``numeric_rank``'s)."""
    a, rtol, scale = _matrix(a, rtol, scale)
    if a.shape[0] == 0:
        return np.eye(a.shape[1])
    r, _, _, vt = split(a, rtol, scale)
    return vt[r:].T


def row_space_basis(a: np.ndarray, rtol: float = RANK_RTOL, scale: float | None = None) -> np.ndarray:
    """An orthonormal basis (columns) of the row space of ``a``: the directions along which
    ``a`` does not vanish (arguments as ``numeric_rank``'s)."""
    a, rtol, scale = _matrix(a, rtol, scale)
    if a.size == 0:
        return np.zeros((a.shape[1], 0))
    r, _, _, vt = split(a, rtol, scale)
    return vt[:r].T


def _geometric(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exponents r, c (base 2, not rounded) minimising the sum over the non-zeros of
    (log2 |a_ij| + r_i + c_j)^2: the scaling that makes the entries' magnitudes as alike as
    possible. It is exactly covariant: for a = diag(2^x) b diag(2^y) the scaled matrices agree,
    so a matrix in other units (forces in kN, stiffnesses times 1e30) scales to the same one."""
    m, n = a.shape
    nz = a != 0
    with np.errstate(divide="ignore"):
        log_a = np.where(nz, np.log2(np.where(nz, np.abs(a), 1.0)), 0.0)
    w = nz.astype(float)
    # the normal equations: the bipartite graph's Laplacian of the non-zero pattern
    lap = np.block([[np.diag(w.sum(axis=1)), w], [w.T, np.diag(w.sum(axis=0))]])
    rhs = -np.concatenate([log_a.sum(axis=1), log_a.sum(axis=0)])
    # (r + t, c - t) scales alike: v spans that freedom, and adding v v^T fixes it, at the
    # cost of one Cholesky factorization (the pattern of a regular matrix is connected)
    v = np.concatenate([np.ones(m), -np.ones(n)]) / np.sqrt(m + n)
    try:
        x = sl.cho_solve(sl.cho_factor(lap + np.outer(v, v), check_finite=False), rhs, check_finite=False)
    except np.linalg.LinAlgError:  # a pattern in several pieces: one freedom per piece
        x = np.linalg.lstsq(lap, rhs, rcond=None)[0]
    return x[:m], x[m:]


BALANCING_SWEEPS = 20  # Sinkhorn sweeps after the geometric start: the condition settles within ten


def _balanced(a, r, c, sweeps: int = BALANCING_SWEEPS):
    """Exponents r, c after Sinkhorn's balancing of |a| from (r, c): each sweep makes every row,
    then every column, of diag(2^r) |a| diag(2^c) sum to one. From a covariant start every sweep
    stays covariant, and balanced sums condition far better than the geometric mean alone (the
    talos stance: 1e3 against 2e9). Exponents that would not be finite leave (r, c) as they were."""
    A = np.abs(a)
    R, C = np.exp2(r), np.exp2(c)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        for _ in range(sweeps):
            rows = A @ C
            R = np.where(rows > 0, 1.0 / rows, R)
            cols = A.T @ R
            C = np.where(cols > 0, 1.0 / cols, C)
        out_r, out_c = np.log2(R), np.log2(C)
    if not (np.all(np.isfinite(out_r)) and np.all(np.isfinite(out_c))):
        return r, c
    return out_r, out_c


def max_scales(a: np.ndarray, sweeps: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scales (powers of two) from ``sweeps`` passes dividing each row, then each
    column, by its max norm, from no scaling: robust to round-off entries, blind to units (see
    ``scales``)."""
    a = np.asarray(a, dtype=float)
    return _max_passes(a, np.zeros(a.shape[0]), np.zeros(a.shape[1]), sweeps)


def _max_passes(a, r, c, sweeps):
    if not a.size or not np.all(np.isfinite(a)):
        return np.ones(a.shape[0]), np.ones(a.shape[1])
    with np.errstate(divide="ignore"):
        log_a = np.log2(np.abs(a))  # -inf at the zeros, which never decide a max
    for _ in range(sweeps):
        for axis in (1, 0):
            top = (log_a + r[:, None] + c[None, :]).max(axis=axis)
            top[~np.isfinite(top)] = 0.0  # an all-zero row or column stays as it is
            if axis == 1:
                r = r - np.round(top)
            else:
                c = c - np.round(top)
    return np.exp2(np.round(r)), np.exp2(np.round(c))


def scales(a: np.ndarray, sweeps: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scales r, c (powers of two) with diag(r) a diag(c) of max norms near one.

    First the geometric scaling (``_geometric``), which does not depend on the units the
    matrix is written in, refined by Sinkhorn's balancing of row and column sums
    (``_balanced``), which stays covariant; then ``sweeps`` passes dividing each row and each
    column by its max norm. The max passes alone are not enough: a column holding a stiffness times 1e-30 beside
    an identity keeps the identity's scale, and the stiffness then looks like round-off. The
    exponents are rounded once, at the end, so the scaling is exact.
    """
    a = np.asarray(a, dtype=float)
    if not a.size or not np.all(np.isfinite(a)):
        return np.ones(a.shape[0]), np.ones(a.shape[1])
    return _max_passes(a, *_balanced(a, *_geometric(a)), sweeps)


def equilibrate(a: np.ndarray, sweeps: int = 3) -> np.ndarray:
    """diag(r) a diag(c) with the row and column scales of ``scales``: every row and column of
    max norm within a factor two of one, by powers of two (so the scaling is exact).

    The rank is unchanged, but a matrix mixing physical units (contact stiffness 1e6 N/m next to
    unit Jacobian entries) no longer looks singular to a relative tolerance.
    """
    a = np.asarray(a, dtype=float)
    r, c = scales(a, sweeps)
    return r[:, None] * a * c[None, :]


def frobenius(a) -> float:
    """||a||_F without overflow or underflow: entries of 1e300 or 1e-300 are no reason for an
    infinite or zero norm (the largest magnitude is divided out first)."""
    a = np.asarray(a, dtype=float)
    top = float(np.abs(a).max(initial=0.0))
    if top == 0.0 or not np.isfinite(top):
        return top
    return top * float(np.linalg.norm(a / top))


def block_errors(a: dict, ref: dict, small: float = SMALL_BLOCK) -> dict:
    """Relative error per block, ||A - B||_F / ||B||_F, of ``a`` against ``ref`` (both: key ->
    array, ``a`` holding every key of ``ref``).

    A block that is numerically zero in the reference (norm below ``small`` times the largest
    reference block, e.g. R_f when n_c = n_w) is measured against that largest block instead,
    so that round-off in an exact cancellation is compared to the scale of the problem.
    """
    scale = max((frobenius(b) for b in ref.values()), default=0.0)
    out = {}
    for key, b in ref.items():
        nb = frobenius(b)
        denom = max(nb if nb >= small * scale else scale, TINY)
        out[key] = float(frobenius(np.asarray(a[key]) - b) / denom)
    return out
