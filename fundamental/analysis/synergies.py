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

from ..core.tolerance import RANK_RTOL, TINY, numeric_rank


def adaptive_maps(R, E) -> tuple[np.ndarray, np.ndarray]:
    """S_a and C_a of docs/theory/design.md."""
    R, E = np.asarray(R, dtype=float), np.asarray(E, dtype=float)
    Ei = np.linalg.inv(E)
    S_a = Ei @ R.T @ np.linalg.inv(R @ Ei @ R.T)
    return S_a, Ei - S_a @ R @ Ei


def soft_compliance(K_q, S=None, K_sigma=None) -> np.ndarray:
    """C_s = K_q^-1 + S K_sigma^-1 S^T (K_q^-1 alone without synergy stiffness)."""
    C = np.linalg.inv(K_q)
    if S is not None and K_sigma is not None:
        C = C + S @ np.linalg.inv(K_sigma) @ S.T
    return C


def same_span(A, B, rtol=RANK_RTOL) -> bool:
    """Whether the columns of A and B span the same subspace (numerically)."""
    r = numeric_rank(np.hstack([A, B]), rtol)
    return r == numeric_rank(A, rtol) == numeric_rank(B, rtol)


def equivalence(J, S, C_s, S_a, C_a, rtol=RANK_RTOL) -> dict:
    """The conditions of docs/theory/design.md, and whether both hold."""
    spans = same_span(J @ S, J @ S_a, rtol)
    a, b = J @ C_s @ J.T, J @ C_a @ J.T
    compliances = np.linalg.norm(a - b) <= rtol * max(np.linalg.norm(b), np.linalg.norm(a), TINY) * 1e3
    return {"spans agree": spans, "contact compliances agree": bool(compliances),
            "equivalent": spans and bool(compliances)}


def same_controllable_subspaces(num_a, num_b, rtol=RANK_RTOL) -> dict:
    """Whether two numeric canonical forms control the same internal forces and displacements."""
    return {name: same_span(num_a.named(name), num_b.named(name), rtol)
            for name in ("controllable_internal_forces", "controllable_object_displacements")}
