"""Variable stiffness actuators (VSA): joint and synergy stiffnesses that move with stiffness
inputs p (docs/theory/manifold.md).

The model is a fixed spring in parallel with antagonistic pairs of quadratic springs, one pair
per joint (or synergy) and stiffness input: a pair with pretension p_j acting on a deflection
delta gives the torque a (p_j + delta)^2 - a (p_j - delta)^2 = 4 a p_j delta, exactly linear in the
deflection with a stiffness linear in the pretension. So

    K_q(p) = K_q + diag(A_q (p - p_ref)),   K_sigma(p) = K_sigma + diag(A_sigma (p - p_ref))

with K_q, K_sigma the grasp's stiffnesses at p_ref. Each stiffness input has a range
[lower, upper] (the actuator's travel); a stiffness that would reach zero is refused where it
is evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ParameterError


@arguments()
@dataclass
class VariableStiffness:
    """Stiffness inputs p (n_p) and their action: ``joints`` (A_q, n_q x n_p) and ``synergies``
    (A_sigma, n_s x n_p) map p - p_ref to the diagonal of the joint and synergy stiffnesses;
    ``p_ref`` is the reference (default zeros), ``lower`` / ``upper`` the inputs' range."""

    joints: object = None
    synergies: object = None
    p_ref: object = None
    lower: object = None
    upper: object = None

    def bind(self, n_q: int, n_s: int | None, name: str) -> "VariableStiffness":
        """The same description with arrays checked against the hand's sizes (ParameterError
        naming the field and the shapes otherwise)."""
        A_q = self._matrix(self.joints, n_q, "joints (A_q)", name)
        A_s = self._matrix(self.synergies, n_s, "synergies (A_sigma)", name) if n_s else None
        if self.synergies is not None and not n_s:
            raise ParameterError(f"{name}: variable stiffness on synergies, but the grasp has no synergy matrix")
        n_p = next((a.shape[1] for a in (A_q, A_s) if a is not None), None)
        if n_p is None:
            raise ParameterError(f"{name}: a variable stiffness needs joints (A_q) or synergies (A_sigma)")
        for a, what in ((A_q, "joints (A_q)"), (A_s, "synergies (A_sigma)")):
            if a is not None and a.shape[1] != n_p:
                raise ParameterError(f"{name}: variable stiffness {what} has {a.shape[1]} columns, expected n_p = {n_p}")
        p_ref = self._vector(self.p_ref, n_p, 0.0, "p_ref", name)
        lower = self._vector(self.lower, n_p, -np.inf, "lower", name)
        upper = self._vector(self.upper, n_p, np.inf, "upper", name)
        if np.any(lower > p_ref) or np.any(upper < p_ref):
            raise ParameterError(f"{name}: variable stiffness p_ref {p_ref.tolist()} is outside its range "
                                 f"[{lower.tolist()}, {upper.tolist()}]")
        return VariableStiffness(A_q, A_s, p_ref, lower, upper)

    @property
    def n_p(self) -> int:
        """How many stiffness inputs."""
        return next(a.shape[1] for a in (self.joints, self.synergies) if a is not None)

    def torque_terms(self, deflection_q, deflection_sigma) -> dict:
        """P_q = (dK_q/dp)(q_r - q) and P_sigma = (dK_sigma/dp)(sigma_r - sigma) at these
        deflections: column j is A[:, j] times the deflection, entry by entry."""
        out = {}
        if self.joints is not None:
            out["P_q"] = self.joints * np.asarray(deflection_q, dtype=float).reshape(-1, 1)
        else:
            out["P_q"] = np.zeros((len(deflection_q), self.n_p))
        if deflection_sigma is not None:
            A = self.synergies if self.synergies is not None else np.zeros((len(deflection_sigma), self.n_p))
            out["P_sigma"] = A * np.asarray(deflection_sigma, dtype=float).reshape(-1, 1)
        return out

    @staticmethod
    def _matrix(a, rows, what, name):
        if a is None:
            return None
        a = checks.real_array(a, f"{name}: variable stiffness {what}", finite=False)
        if a.ndim != 2 or a.shape[0] != rows or not np.all(np.isfinite(a)):
            raise ParameterError(f"{name}: variable stiffness {what} must be a finite ({rows}, n_p) matrix, "
                                 f"got shape {a.shape}")
        return a

    @staticmethod
    def _vector(v, n, default, what, name):
        if v is None:
            return np.full(n, default)
        v = checks.real_array(v, f"{name}: variable stiffness {what}", finite=False).ravel()
        if v.shape != (n,) or np.any(np.isnan(v)):
            raise ParameterError(f"{name}: variable stiffness {what} needs {n} values (n_p), got shape {v.shape}")
        return v
