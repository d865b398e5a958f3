"""Manipulability ellipsoids from the canonical form (docs/theory/design.md).

Kinematic: the object displacements u = R_u x reached by unit inputs ||x|| <= 1 (the command,
w_e = 0). Force: the object wrenches the hand applies per unit input when the object is held
still, -M[w_e, command] with inputs (u, command). Both are restricted to the controllable part
(the range of the map): principal semi-axes are the non-zero singular values with their left
singular vectors, the volume that of the ellipsoid in that subspace.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gamma, pi

import numpy as np

from .. import checks
from ..canonical import canonical_form
from ..checks import arguments
from ..core.tolerance import split


@dataclass
class Ellipsoid:
    """A manipulability ellipsoid: principal directions, semi-axes and the map it images."""
    kind: str  # kinematic | force
    axes: np.ndarray  # columns: principal directions (n_w x r)
    semi_axes: np.ndarray  # lengths (r,)
    map: np.ndarray  # the map whose image of the unit ball it is

    @property
    def dimension(self) -> int:
        """The dimension of the subspace it spans (the map's numerical rank)."""
        return len(self.semi_axes)

    @property
    def volume(self) -> float:
        """Volume in its r-dimensional subspace (the unit r-ball times the semi-axes)."""
        r = self.dimension
        return float(pi ** (r / 2) / gamma(r / 2 + 1) * np.prod(self.semi_axes)) if r else 0.0

    def __str__(self):
        return (f"{self.kind} ellipsoid: dimension {self.dimension}, semi-axes "
                f"{np.array2string(self.semi_axes, precision=4)}, volume {self.volume:.4g}")


@arguments()
def ellipsoid_of(a: np.ndarray, kind: str) -> Ellipsoid:
    """The image of the unit ball under ``a``, restricted to its range (numerical rank)."""
    a = checks.real_array(a, "a", ndim=2)
    kind = checks.text(kind, "kind")
    r, U, s, _ = split(a)
    return Ellipsoid(kind, U[:, :r], s[:r], a)


@arguments()
def ellipsoids(system, params: dict) -> dict:
    """Kinematic and force manipulability ellipsoids of a grasp with its default command.

    Returns:
        ``{"kinematic": Ellipsoid, "force": Ellipsoid}``.
    """
    command = system.default_inputs[-1]
    kin = canonical_form(system).evaluate(params).map("u", command)
    held = canonical_form(system, ("u", command)).evaluate(params)
    force = -held.map("w_e", command)
    return {"kinematic": ellipsoid_of(kin, "kinematic"), "force": ellipsoid_of(force, "force")}
