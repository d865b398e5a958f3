"""Force sets f = a + B z with equalities C z = d (docs/theory/forces.md).

* the rigid-body set: every f that balances the base, G_b f = w_g + w_e0 (z = f);
* the compliance-aware set: f = f_0 + E y, E an orthonormal basis of range R_f, what the
  joints can actually produce from the reference.

A stance is anything with the fields of ``robots.humanoid.Stance`` that these use (n_c, G_b,
w_g, w_e0, f0, canonical).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import checks
from ...checks import arguments
from ...core.tolerance import null_basis, range_basis
from ...errors import ParameterError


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
        """The number of decision variables z."""
        return self.B.shape[1]

    def f(self, z) -> np.ndarray:
        """The forces a + B z."""
        return self.a + self.B @ z


@arguments()
def rigid_set(stance, w=None) -> ForceSet:
    """Every f with G_b f = w (default: the reference load w_g + w_e0)."""
    n = stance.n_c
    w = stance.w_g + stance.w_e0 if w is None else np.asarray(w, dtype=float)
    return ForceSet("rigid", np.zeros(n), np.eye(n), stance.G_b.copy(), w)


@arguments()
def compliant_set(stance, R_f=None, joints="elastic", geometric=True) -> ForceSet:
    """F = f_0 + E y: the forces the joint references can produce from the reference that
    still balance the reference load (G_b E = 0).

    Without geometric terms range R_f lies in ker G_b already. With them, a joint motion also
    moves the base and the CoM, and R_f holds force changes that balance a displaced load; those
    are dropped, so that both sets are compared at the same load and the compliance-aware set
    is a subset of the rigid-body one.
    """
    if R_f is None:
        R_f = stance.canonical(joints, geometric, com=False).map("f", "q_r" if joints == "elastic" else "q")
    E = range_basis(R_f)
    # judged against G_b's largest row: G_b E of round-off (range R_f in ker G_b) is no constraint
    E = E @ null_basis(stance.G_b @ E, scale=float(np.linalg.norm(stance.G_b, axis=1).max(initial=0.0)))
    if E.shape[1]:
        E = range_basis(E)
    return ForceSet("compliant", stance.f0.copy(), E, np.zeros((0, E.shape[1])), np.zeros(0), E=E, R_f=R_f)


@arguments(types={"fs": "ForceSet"})
def with_columns(fs: ForceSet, columns: np.ndarray, equal_rows=None, equal_to=None) -> ForceSet:
    """Add decision variables: f = a + B z + columns p (e.g. a push magnitude); ``equal_rows``
    (k x (n_z + p)) and ``equal_to`` (k) add equalities on the new z."""
    columns = checks.real_array(columns, "columns (n_f rows, as the force set's a)", shape=(fs.a.shape[0], None))
    B = np.hstack([fs.B, columns])
    C = np.hstack([fs.C, np.zeros((fs.C.shape[0], columns.shape[1]))])
    d = fs.d
    if (equal_rows is None) != (equal_to is None):
        raise ParameterError("equal_rows, equal_to: give both (the rows and their values) or neither")
    if equal_rows is not None:
        rows = checks.real_array(equal_rows, "equal_rows (k x n_z, n_z the set's and the new columns)",
                                 shape=(None, B.shape[1]))
        to = checks.real_array(equal_to, "equal_to (one value per row of equal_rows)", shape=(rows.shape[0],))
        C, d = np.vstack([C, rows]), np.concatenate([d, to])
    return ForceSet(fs.name, fs.a, B, C, d, fs.E, fs.R_f)
