"""Fingers described by Denavit-Hartenberg parameters, turned into chains of screws (``Chain``).

Standard (distal) convention: the frame of link i is T_i = T_{i-1} Rz(theta_i + q_i) Tz(d_i)
Tx(a_i) Rx(alpha_i), T_0 the finger's base in the palm frame; joint i turns about the z axis of
T_{i-1} through its origin (a prismatic joint slides along it, d_i + q_i). The fingertip is the
origin of T_n.

Modified (proximal, Craig) convention: T_i = T_{i-1} Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i +
q_i) Tz(d_i); row i holds (alpha_{i-1}, a_{i-1}, theta_i, d_i) and joint i turns about the z axis
of T_i. The fingertip is ``tip`` (a point in the last frame; its origin by default).

The screws are those of q = 0 (the offsets theta_i, d_i included); ``q_ref`` is the finger's
reference posture. The chain keeps its link points (joint origins, then the tip) for drawing and
for contact detection.
"""

from __future__ import annotations

import numpy as np

from ..core.params import real_array
from ..errors import ParameterError
from .hands import Chain, Joint

CONVENTIONS = ("standard", "modified")


def rot_x(a: float) -> np.ndarray:
    """The homogeneous rotation by ``a`` about x."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def rot_z(a: float) -> np.ndarray:
    """The homogeneous rotation by ``a`` about z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


def trans(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    """The homogeneous translation by (x, y, z)."""
    g = np.eye(4)
    g[:3, 3] = (x, y, z)
    return g


def dh_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """One standard DH step: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    return rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)


def _table(rows, name: str) -> np.ndarray:
    t = real_array(rows, f"finger {name}: DH table")
    if t.ndim != 2 or t.shape[1] != 4 or t.shape[0] == 0 or not np.all(np.isfinite(t)):
        raise ParameterError(f"finger {name}: a DH table is one finite row (alpha, a, theta, d) per joint, "
                             f"got shape {t.shape}")
    return t


def dh(name: str, rows, base=None, convention: str = "standard", joints=None, q_ref=None, tip=None,
       parent=None) -> Chain:
    """A finger from its Denavit-Hartenberg table: ``rows`` (n x 4) of (alpha, a, theta, d), as
    SynGrasp writes them; ``base`` the 4 x 4 pose of its base frame in the palm frame; ``joints`` a
    string of R (revolute) and P (prismatic), all revolute by default; ``tip`` the fingertip in the
    last frame (modified convention; the standard one ends at the last frame's origin).

    Raises:
        ParameterError: a malformed table, base, joint string or tip (named, with the shapes).
    """
    table = _table(rows, name)
    n = table.shape[0]
    if convention not in CONVENTIONS:
        raise ParameterError(f"finger {name}: DH convention {convention!r} is not one of {CONVENTIONS}")
    kinds = joints or "R" * n
    if len(kinds) != n or set(kinds) - {"R", "P"}:
        raise ParameterError(f"finger {name}: joints is a string of {n} letters R or P, got {kinds!r}")
    T = np.eye(4) if base is None else real_array(base, f"finger {name}: base")
    if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3),
                                                                                   atol=1e-9) \
            or np.linalg.det(T[:3, :3]) < 0:
        raise ParameterError(f"finger {name}: base must be a 4 x 4 rigid transformation (a rotation, det +1: "
                             f"a reflection would mirror the finger)")
    axes = []
    for (alpha, a, theta, d) in table:
        if convention == "standard":
            axes.append(T.copy())  # the joint moves about the z axis of the frame before its step
            T = T @ dh_transform(alpha, a, theta, d)
        else:
            T = T @ rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)
            axes.append(T.copy())
    end = T @ np.append(np.zeros(3) if tip is None else _tip(tip, name), 1.0)
    chain_joints, link_points = [], []
    for frame, kind in zip(axes, kinds, strict=True):
        z, o = frame[:3, 2], frame[:3, 3]
        chain_joints.append(Joint("revolute", tuple(z), tuple(o)) if kind == "R" else Joint("prismatic", tuple(z)))
        link_points.append(tuple(o))
    return Chain(name, chain_joints, q_ref=q_ref, parent=parent, points=tuple(link_points + [tuple(end[:3])]))


def _tip(tip, name):
    p = real_array(tip, f"finger {name}: tip").ravel()
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError(f"finger {name}: tip is a point (x, y, z) in the last frame, got shape {p.shape}")
    return p


def forward(rows, base=None, q=None, convention: str = "standard") -> np.ndarray:
    """The last frame of a DH table at joint values q (revolute joints), by the DH products
    themselves: the reference the screws are checked against."""
    table = _table(rows, "forward")
    T = np.eye(4) if base is None else np.asarray(base, dtype=float)
    q = np.zeros(len(table)) if q is None else np.asarray(q, dtype=float)
    for (alpha, a, theta, d), qi in zip(table, q, strict=True):
        if convention == "standard":
            T = T @ dh_transform(alpha, a, theta + qi, d)
        else:
            T = T @ rot_x(alpha) @ trans(x=a) @ rot_z(theta + qi) @ trans(z=d)
    return T
