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

from .. import checks
from ..checks import arguments
from ..errors import ParameterError
from .hands import Chain, Joint

CONVENTIONS = ("standard", "modified")


@arguments()
def rot_x(a: float) -> np.ndarray:
    """The homogeneous rotation by ``a`` about x."""
    a = checks.real_scalar(a, "a")
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


@arguments()
def rot_z(a: float) -> np.ndarray:
    """The homogeneous rotation by ``a`` about z."""
    a = checks.real_scalar(a, "a")
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


@arguments()
def trans(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    """The homogeneous translation by (x, y, z)."""
    g = np.eye(4)
    g[:3, 3] = checks.point([x, y, z], "translation (x, y, z)")
    return g


@arguments()
def dh_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """One standard DH step: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    return rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)


#: the most joints a finger's DH table holds (a row per joint)
MAX_JOINTS = 1000


def _table(rows, label: str) -> np.ndarray:
    """A DH table: one row (alpha, a, theta, d) of finite reals per joint, 1 to MAX_JOINTS rows."""
    t = checks.real_array(rows, label, shape=(None, 4))
    checks.count(t.shape[0], f"{label}: the number of joints", least=1, most=MAX_JOINTS)
    if np.abs(t).max() > checks.MAX_LENGTH:
        raise ParameterError(f"{label}: entries of at most {checks.MAX_LENGTH:g} in magnitude, got {np.abs(t).max():g}")
    return t


def _parent(parent, finger: str):
    if parent is None:
        return None
    if not isinstance(parent, (list, tuple)) or len(parent) != 2:
        raise ParameterError(f"parent of finger {finger}: expected (chain name, link index) or None, got {parent!r}")
    return (checks.text(parent[0], f"parent of finger {finger}: chain name"),
            checks.count(parent[1], f"parent of finger {finger}: link index", least=0, most=MAX_JOINTS - 1))


@arguments()
def dh(name: str, rows, base=None, convention: str = "standard", joints=None, q_ref=None, tip=None,
       parent=None) -> Chain:
    """A finger from its Denavit-Hartenberg table: ``rows`` (n x 4) of (alpha, a, theta, d), as
    SynGrasp writes them; ``base`` the 4 x 4 pose of its base frame in the palm frame; ``joints`` a
    string of R (revolute) and P (prismatic), all revolute by default; ``tip`` the fingertip in the
    last frame (modified convention; the standard one ends at the last frame's origin).

    Raises:
        ParameterError: a malformed table, base, joint string or tip (named, with the shapes).
    """
    name = checks.text(name, "name")
    table = _table(rows, f"rows of finger {name}")
    n = table.shape[0]
    convention = checks.choice(convention, "convention", CONVENTIONS)
    kinds = "R" * n if joints is None else joints
    if not isinstance(kinds, str) or len(kinds) != n or set(kinds) - {"R", "P"}:
        raise ParameterError(f"joints of finger {name}: a string of {n} letters R or P, got {kinds!r}")
    T = np.eye(4) if base is None else checks.placement(base, f"base of finger {name}")
    if q_ref is not None:
        q_ref = checks.real_array(q_ref, f"q_ref of finger {name}", shape=(n,))
    parent = _parent(parent, name)
    axes = []
    for (alpha, a, theta, d) in table:
        if convention == "standard":
            axes.append(T.copy())  # the joint moves about the z axis of the frame before its step
            T = T @ dh_transform(alpha, a, theta, d)
        else:
            T = T @ rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)
            axes.append(T.copy())
    end = T @ np.append(np.zeros(3) if tip is None else checks.point(tip, f"tip of finger {name}"), 1.0)
    chain_joints, link_points = [], []
    for frame, kind in zip(axes, kinds, strict=True):
        z, o = frame[:3, 2], frame[:3, 3]
        chain_joints.append(Joint("revolute", tuple(z), tuple(o)) if kind == "R" else Joint("prismatic", tuple(z)))
        link_points.append(tuple(o))
    return Chain(name, chain_joints, q_ref=q_ref, parent=parent, points=tuple(link_points + [tuple(end[:3])]))


@arguments()
def forward(rows, base=None, q=None, convention: str = "standard") -> np.ndarray:
    """The last frame of a DH table at joint values q (revolute joints), by the DH products
    themselves: the reference the screws are checked against."""
    table = _table(rows, "rows")
    convention = checks.choice(convention, "convention", CONVENTIONS)
    T = np.eye(4) if base is None else checks.placement(base, "base")
    q = np.zeros(len(table)) if q is None else checks.real_array(q, "q", shape=(len(table),))
    for (alpha, a, theta, d), qi in zip(table, q, strict=True):
        if convention == "standard":
            T = T @ dh_transform(alpha, a, theta + qi, d)
        else:
            T = T @ rot_x(alpha) @ trans(x=a) @ rot_z(theta + qi) @ trans(z=d)
    return T
