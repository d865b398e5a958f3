"""Solves that know their accuracy, for the numeric paths (the dense reference and the closed
forms on numbers).

A ``Factorization`` of a square block equilibrates it (row and column scales, powers of two so
that scaling is exact), LU-factors the scaled block, and estimates its condition number from the
factors (LAPACK's ``gecon``). A block is *singular* only when its scaled condition number is
beyond what double precision resolves (reciprocal below n eps); an ill-conditioned but regular block
is solved, and the estimate travels with the result. Solves refine once, with the residual
accumulated in extended precision, so that the backward error is at the level of round-off.

``Accuracy`` is what a numeric canonical form reports about itself: the backward error of its
maps in the whole system Phi_D M + Phi_I = 0, the condition number of the scaled Phi_D, and the
resulting estimate of the relative forward error.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
from scipy.linalg import lapack

from ..errors import SingularPivot
from .tolerance import TINY, frobenius, max_scales, numeric_rank, scales

EPS = np.finfo(float).eps


class Factorization:
    """An equilibrated LU factorization of a square block, with its condition estimate.

    Args:
        a: the block.
        label: how errors name it (``"pivot block C_u := (G K G^T)^-1 (row ..., column ...)"``).
        block: the ``SingularPivot.block`` field of an error.

    Raises:
        SingularPivot: a non-finite block, or one whose scaled condition number exceeds 1 / eps.
    """

    def __init__(self, a: np.ndarray, label: str = "block", block=None):
        a = np.asarray(a, dtype=float)
        n = a.shape[0]
        if a.shape != (n, n):
            raise SingularPivot(f"{label} is not square: shape {a.shape}", block=block)
        if not np.all(np.isfinite(a)):
            raise SingularPivot(f"{label} has non-finite entries", block=block, size=n)
        self.a, self.n = a, n
        # two scalings, the better conditioned kept: the geometric one is covariant with units
        # (a stiffness times 1e-30 beside identities), the max passes alone are robust to
        # round-off entries (1e-19 in a block of 300), which the geometric one over-weights
        best = None
        for r, c in (scales(a), max_scales(a)):
            scaled = r[:, None] * a * c[None, :]
            with warnings.catch_warnings():  # an exactly singular block is reported below, by name
                warnings.simplefilter("ignore", sl.LinAlgWarning)
                lu = sl.lu_factor(scaled, check_finite=False)
            anorm = np.abs(scaled).sum(axis=0).max() if n else 0.0
            rcond = lapack.dgecon(lu[0], anorm, norm="1")[0] if n else 1.0
            rcond = float(rcond) if np.isfinite(rcond) else 0.0
            if best is None or rcond > best[0]:
                best = (rcond, r, c, lu, scaled)
        self.rcond, self.r, self.c, self.lu, scaled = best
        if n and self.rcond < n * EPS:  # singular to working precision
            rank = numeric_rank(scaled)
            raise SingularPivot(f"{label} is singular on these numbers: numeric rank {rank} of {n} (condition number "
                                f"{1 / max(self.rcond, TINY):.1e} after row and column scaling, beyond double "
                                f"precision); the whole FGE may still be well posed (block elimination passes "
                                f"through this pivot): fundamental.numeric_canonical_form solves it densely",
                                block=block, rank=rank, size=n)

    @property
    def condition(self) -> float:
        """The 1-norm condition number of the scaled block (an estimate)."""
        return 1.0 / max(self.rcond, TINY)

    def _raw(self, b: np.ndarray, transpose: bool) -> np.ndarray:
        if transpose:  # a^T x = b with a = R^-1 S C^-1: S^T (R^-1 x) = C b
            y = sl.lu_solve(self.lu, self.c[:, None] * b, trans=1, check_finite=False)
            return self.r[:, None] * y
        y = sl.lu_solve(self.lu, self.r[:, None] * b, check_finite=False)
        return self.c[:, None] * y

    def solve(self, b: np.ndarray, transpose: bool = False) -> np.ndarray:
        """a^{-1} b (a^{-T} b with ``transpose``), refined once with an extended-precision residual."""
        b = np.asarray(b, dtype=float)
        vec = b.ndim == 1
        b2 = b[:, None] if vec else b
        x = self._raw(b2, transpose)
        a = self.a.T if transpose else self.a
        resid = (b2.astype(np.longdouble) - a.astype(np.longdouble) @ x.astype(np.longdouble)).astype(float)
        x = x + self._raw(resid, transpose)
        return x[:, 0] if vec else x


@dataclass(frozen=True)
class Accuracy:
    """How far a numeric canonical form may be from the exact maps.

    ``backward_error``: ||D_r (Phi_D M + Phi_I)|| / (||D_r Phi_D D_c|| ||D_c^-1 M|| + ||D_r Phi_I||)
    on the equilibrated system (Frobenius norms); ``condition``: the condition number of the
    scaled Phi_D; ``error_estimate``: their product (plus round-off of the result itself), an
    estimate of the relative error of M in the scaled norm.
    """

    backward_error: float
    condition: float
    error_estimate: float

    def __str__(self):
        return (f"estimated relative error {self.error_estimate:.1e} (backward error {self.backward_error:.1e}, "
                f"condition {self.condition:.1e})")


def assess(phi_d: np.ndarray, phi_i: np.ndarray, m: np.ndarray, factor: Factorization | None = None) -> Accuracy:
    """The accuracy of maps ``m`` as a solution of Phi_D M = -Phi_I (see ``Accuracy``).

    The input columns are scaled too (powers of two, each to a max norm near one after the row
    scaling), so that an input in large units does not hide the error of the others: the
    estimate is the same whatever units the inputs are written in."""
    if factor is None:
        factor = Factorization(phi_d, "Phi_D", "Phi_D")
    r, c = factor.r, factor.c
    d = r[:, None] * phi_d * c[None, :]
    i = r[:, None] * phi_i
    with np.errstate(divide="ignore"):
        top = np.abs(i).max(axis=0, initial=0.0)
        ci = np.where(top > 0, np.exp2(-np.round(np.log2(np.where(top > 0, top, 1.0)))), 1.0)
    i = i * ci[None, :]
    ms = m * ci[None, :] / c[:, None]
    resid = (d.astype(np.longdouble) @ ms.astype(np.longdouble) + i.astype(np.longdouble)).astype(float)
    denom = frobenius(d) * frobenius(ms) + frobenius(i)
    eta = float(frobenius(resid) / max(denom, TINY))
    cond = factor.condition
    return Accuracy(eta, cond, float(cond * eta + EPS))
