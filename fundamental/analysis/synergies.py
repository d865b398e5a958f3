"""Adaptive against soft synergies (docs/theory/design.md).

An adaptive-synergy hand (tendon routing R, joint springs E) moves as q = S_a sigma - C_a tau
with S_a = E^-1 R^T (R E^-1 R^T)^-1 and C_a = E^-1 - S_a R E^-1; a soft-synergy hand as
q = S sigma_r - C_s tau with C_s = K_q^-1 + S K_sigma^-1 S^T. Both enter the grasp only through
J S and J C J^T (the reduced FGE: (K_c^-1 + J C J^T) f = J S x - G^T u), so without preload
they have the same controllable internal forces and object displacements when the spans of
J S and J S_a agree and J C_s J^T = J C_a J^T: the compliances match on the directions the
contacts see.
"""

from __future__ import annotations

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import stiffness_matrix
from ..core.tolerance import RANK_RTOL, frobenius, numeric_rank
from ..errors import ParameterError


def _matrix(value, name: str, rows=None) -> np.ndarray:
    return checks.real_array(value, name, shape=(rows, None))


def _rtol(value) -> float:
    return checks.real_scalar(value, "rtol", low=0.0, high=1.0, low_open=True, high_open=True)


@arguments()
def adaptive_maps(R, E) -> tuple[np.ndarray, np.ndarray]:
    """S_a and C_a of docs/theory/design.md.

    Raises:
        ParameterError: R not an (n_s, n_q) real matrix of full row rank (R E^-1 R^T would be
            singular), E not an SPD n_q x n_q stiffness (a number or n_q values: a diagonal).
    """
    R = _matrix(R, "R")
    E = stiffness_matrix(E, R.shape[1], "E (n_q x n_q, n_q the columns of R)")
    if numeric_rank(R) < R.shape[0]:
        raise ParameterError(f"R: the tendon routing must have full row rank (independent tendons), rank "
                             f"{numeric_rank(R)} < {R.shape[0]}")
    Ei = np.linalg.inv(E)
    S_a = Ei @ R.T @ np.linalg.inv(R @ Ei @ R.T)
    return S_a, Ei - S_a @ R @ Ei


@arguments()
def soft_compliance(K_q, S=None, K_sigma=None) -> np.ndarray:
    """C_s = K_q^-1 + S K_sigma^-1 S^T (K_q^-1 alone without synergy stiffness).

    The synergy term needs both S and K_sigma; either given alone is still checked (a bad
    argument is refused, never dropped unread).

    Raises:
        ParameterError: K_q not an SPD matrix, K_sigma not an SPD stiffness (a number, n_s values
            or a matrix), S not an (n_q, n_s) real matrix.
    """
    K_q = checks.real_array(K_q, "K_q", ndim=2)
    K_q = stiffness_matrix(K_q, K_q.shape[0], "K_q")
    C = np.linalg.inv(K_q)
    if S is not None:
        S = _matrix(S, "S", K_q.shape[0])
    if K_sigma is not None:
        k = checks.real_array(K_sigma, "K_sigma")
        n_s = S.shape[1] if S is not None else (k.shape[0] if k.ndim else 1)  # without S, as K_sigma says
        K_sigma = stiffness_matrix(k, n_s, "K_sigma")
    if S is not None and K_sigma is not None:
        C = C + S @ np.linalg.inv(K_sigma) @ S.T
    if not np.all(np.isfinite(C)):  # a stiffness so small (1e-320) that its compliance overflows
        raise ParameterError(f"K_q, K_sigma: the compliance is not finite in double precision (stiffnesses down to "
                             f"{min(np.abs(np.diag(K_q)).min(), np.inf if K_sigma is None else np.abs(np.diag(K_sigma)).min()):g}); "
                             f"scale the units")
    return C


@arguments()
def same_span(A, B, rtol=RANK_RTOL) -> bool:
    """Whether the columns of A and B span the same subspace (numerically)."""
    A, rtol = _matrix(A, "A"), _rtol(rtol)
    B = _matrix(B, "B (as many rows as A)", A.shape[0])
    if A.size == 0 or B.size == 0:  # no rows or no columns: there is no subspace to compare
        raise ParameterError(f"A, B: matrices with rows and columns, got shapes {A.shape} and {B.shape}")
    r = numeric_rank(np.hstack([A, B]), rtol)
    return r == numeric_rank(A, rtol) == numeric_rank(B, rtol)


@arguments()
def equivalence(J, S, C_s, S_a, C_a, rtol=RANK_RTOL) -> dict:
    """The conditions of docs/theory/design.md, and whether both hold: J S and J S_a span the
    same subspace (``same_span`` at ``rtol``), and the contact compliances agree to ``rtol``
    relative, ||J C_s J^T - J C_a J^T||_F <= rtol max(||J C_s J^T||_F, ||J C_a J^T||_F)."""
    J = _matrix(J, "J")
    n_q = J.shape[1]
    rows = " (n_q rows, n_q the columns of J)"
    S, S_a = _matrix(S, "S" + rows, n_q), _matrix(S_a, "S_a" + rows, n_q)
    C_s = checks.real_array(C_s, "C_s (n_q x n_q, n_q the columns of J)", shape=(n_q, n_q))
    C_a = checks.real_array(C_a, "C_a (n_q x n_q, n_q the columns of J)", shape=(n_q, n_q))
    rtol = _rtol(rtol)
    spans = same_span(J @ S, J @ S_a, rtol)
    a, b = J @ C_s @ J.T, J @ C_a @ J.T
    compliances = frobenius(a - b) <= rtol * max(frobenius(a), frobenius(b))  # scale-free: no absolute floor
    return {"spans agree": spans, "contact compliances agree": bool(compliances),
            "equivalent": spans and bool(compliances)}


@arguments(has={"num_a": ("named",), "num_b": ("named",)})
def same_controllable_subspaces(num_a, num_b, rtol=RANK_RTOL) -> dict:
    """Whether two numeric canonical forms control the same internal forces and displacements."""
    return {name: same_span(num_a.named(name), num_b.named(name), rtol)
            for name in ("controllable_internal_forces", "controllable_object_displacements")}
