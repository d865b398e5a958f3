"""Manipulability ellipsoids from the canonical form (MATH.md 7).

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

from .algebra import numeric_rank
from .canonical import canonical_form
from .plotting import pyplot


@dataclass
class Ellipsoid:
    kind: str  # kinematic | force
    axes: np.ndarray  # columns: principal directions (n_w x r)
    semi_axes: np.ndarray  # lengths (r,)
    map: np.ndarray  # the map whose image of the unit ball it is

    @property
    def dimension(self) -> int:
        return len(self.semi_axes)

    @property
    def volume(self) -> float:
        """Volume in its r-dimensional subspace (the unit r-ball times the semi-axes)."""
        r = self.dimension
        return float(pi ** (r / 2) / gamma(r / 2 + 1) * np.prod(self.semi_axes)) if r else 0.0

    def __str__(self):
        return (f"{self.kind} ellipsoid: dimension {self.dimension}, semi-axes "
                f"{np.array2string(self.semi_axes, precision=4)}, volume {self.volume:.4g}")


def ellipsoid_of(a: np.ndarray, kind: str) -> Ellipsoid:
    U, s, _ = np.linalg.svd(a)
    r = numeric_rank(a)
    return Ellipsoid(kind, U[:, :r], s[:r], a)


def ellipsoids(system, params: dict) -> dict:
    """Kinematic and force manipulability ellipsoids of a grasp with its default command."""
    command = system.default_inputs[-1]
    kin = canonical_form(system).evaluate(params).map("u", command)
    held = canonical_form(system, ("u", command)).evaluate(params)
    force = -held.map("w_e", command)
    return {"kinematic": ellipsoid_of(kin, "kinematic"), "force": ellipsoid_of(force, "force")}


def _plot3d(ellipsoids_by_design: dict, path):
    """Spatial grasps: 3-D projections of each 6-D ellipsoid on the translations and on the
    rotations (the images of the unit sphere under the projected maps)."""
    plt = pyplot()

    a, b = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    sphere = np.stack([np.cos(a) * np.sin(b), np.sin(a) * np.sin(b), np.cos(b)])
    fig = plt.figure(figsize=(10, 9))
    for row, kind in enumerate(("kinematic", "force")):
        for col, (rows, title) in enumerate((([0, 1, 2], "translations" if kind == "kinematic" else "forces"),
                                            ([3, 4, 5], "rotations" if kind == "kinematic" else "moments"))):
            ax = fig.add_subplot(2, 2, 2 * row + col + 1, projection="3d")
            for k, (name, ells) in enumerate(ellipsoids_by_design.items()):
                U, s, _ = np.linalg.svd(ells[kind].map[rows, :], full_matrices=False)
                shape = np.diag(np.concatenate([s, np.zeros(3 - len(s))])[:3])
                basis = np.hstack([U, np.zeros((3, 3 - U.shape[1]))])[:, :3]
                pts = np.einsum("ij,jkl->ikl", basis @ shape, sphere)
                ax.plot_wireframe(pts[0], pts[1], pts[2], color=f"C{k}", lw=0.4, label=name)
            ax.set_title(f"{kind}: {title}")
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot(ellipsoids_by_design: dict, path, planar: bool):
    """Side-by-side ellipses, one colour per design: planar grasps as 2-D ellipses (the
    (u_x, u_y) and (u_x, alpha) projections), spatial ones as 3-D ellipsoid projections."""
    if not planar:
        return _plot3d(ellipsoids_by_design, path)
    plt = pyplot()

    planes = [(0, 1), (0, 2)]
    labels = {"kinematic": {0: "u_x", 1: "u_y", 2: "alpha"}, "force": {0: "f_x", 1: "f_y", 2: "m_z"}}
    kinds = ("kinematic", "force")
    fig, axes = plt.subplots(len(kinds), len(planes), figsize=(4.5 * len(planes), 4 * len(kinds)))
    t = np.linspace(0, 2 * np.pi, 200)
    circle = np.vstack([np.cos(t), np.sin(t)])
    for row, kind in enumerate(kinds):
        for col, (i, j) in enumerate(planes):
            ax = axes[row, col]
            for k, (name, ells) in enumerate(ellipsoids_by_design.items()):
                a = ells[kind].map[[i, j], :]
                # the projection of {A x : |x| <= 1} onto two coordinates is {a x}: its boundary
                U, s, _ = np.linalg.svd(a, full_matrices=False)
                pts = U @ np.diag(s) @ circle[: len(s)] if len(s) == 2 else np.outer(U[:, 0], s[0] * np.cos(t))
                ax.plot(pts[0], pts[1], color=f"C{k}", label=name)
            ax.set_xlabel(labels[kind][i])
            ax.set_ylabel(labels[kind][j])
            ax.set_title(f"{kind}")
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
