"""Rigid-body kinematics: SE(3), twists and wrenches, adjoints, the Lie bracket, products of
exponentials and the derivatives of their Jacobians (from which the preload terms come).

Conventions (docs/theory/fge.md): twists are (v, w) and wrenches (f, m), six-vectors. A pose is a 4x4
homogeneous matrix g_ab (frame b seen from frame a). Joint screws are given in the palm frame
{a} at the reference configuration, so the spatial Jacobian of a serial chain is the product
of exponentials' columns xi'_k = Ad_{exp(xi_1 q_1) ... exp(xi_{k-1} q_{k-1})} xi_k.
The object moves by a body twist u (local exponential coordinates at the reference). Contact
forces are the forces the hand exerts on the object, fixed in the object contact frames.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .. import checks
from ..errors import ParameterError


def hat3(w) -> np.ndarray:
    """The skew matrix of w: its product with x is the cross product w x x."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def twist_hat(xi) -> np.ndarray:
    """The 4 x 4 matrix of a twist (v, w)."""
    out = np.zeros((4, 4))
    out[:3, :3] = hat3(xi[3:])
    out[:3, 3] = xi[:3]
    return out


def exp_twist(xi, theta: float = 1.0) -> np.ndarray:
    """exp(hat(xi) theta): the rigid motion of twist xi for time theta."""
    return expm(twist_hat(np.asarray(xi, dtype=float) * theta))


def pose(R=None, p=None) -> np.ndarray:
    """The homogeneous matrix of rotation R (3 x 3) and translation p (3), as given (not checked
    a rotation: ``robots.hands.frame_rotation`` checks the user's frames)."""
    g = np.eye(4)
    if R is not None:
        g[:3, :3] = checks.real_array(R, "R", shape=(3, 3))
    if p is not None:
        g[:3, 3] = checks.real_array(p, "p", shape=(3,))
    return g


def inverse(g) -> np.ndarray:
    """g^-1 of a rigid motion."""
    R, p = g[:3, :3], g[:3, 3]
    return pose(R.T, -R.T @ p)


def adjoint(g) -> np.ndarray:
    """Ad_g: twists of frame b to twists of frame a, for g = g_ab."""
    R, p = g[:3, :3], g[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = hat3(p) @ R
    out[3:, 3:] = R
    return out


def ad(xi) -> np.ndarray:
    """ad_xi: the Lie bracket [xi, .] on twists."""
    out = np.zeros((6, 6))
    out[:3, :3] = hat3(xi[3:])
    out[:3, 3:] = hat3(xi[:3])
    out[3:, 3:] = hat3(xi[3:])
    return out


def coad(w) -> np.ndarray:
    """Z(w) with ad_eta^T w = Z(w) eta for every twist eta (w = (f, m) a wrench)."""
    out = np.zeros((6, 6))
    out[:3, 3:] = hat3(w[:3])
    out[3:, :3] = hat3(w[:3])
    out[3:, 3:] = hat3(w[3:])
    return out


def _unit(v, name: str) -> np.ndarray:
    """A direction (3 finite reals, not zero) as a unit vector."""
    v = checks.real_array(v, name, shape=(3,))
    norm = np.linalg.norm(v)
    if not 0 < norm < np.inf:
        raise ParameterError(f"{name}: a direction is a finite non-zero 3-vector, got {v.tolist()}")
    return v / norm


def revolute(axis, point) -> np.ndarray:
    """The unit twist of a revolute joint about ``axis`` through ``point`` (palm frame).

    Raises:
        ParameterError: an axis that is not a finite non-zero 3-vector, a point that is not 3
            finite reals.
    """
    w = _unit(axis, "axis")
    return np.concatenate([-np.cross(w, checks.real_array(point, "point", shape=(3,))), w])


def prismatic(axis) -> np.ndarray:
    """The unit twist of a prismatic joint along ``axis`` (a finite non-zero 3-vector)."""
    return np.concatenate([_unit(axis, "axis"), np.zeros(3)])


def spatial_jacobian(screws: list, q) -> tuple[np.ndarray, np.ndarray]:
    """Columns xi'_k of the product of exponentials at q, and the chain's end transform."""
    g = np.eye(4)
    cols = []
    for xi, qk in zip(screws, q, strict=True):
        cols.append(adjoint(g) @ xi)
        g = g @ exp_twist(xi, qk)
    return (np.array(cols).T if cols else np.zeros((6, 0))), g


def jacobian_derivative_transpose(columns: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """d(J^T W)/dq at fixed spatial wrench W for a chain with spatial columns xi'_k:
    d xi'_k / d q_j = ad_{xi'_j} xi'_k for j < k, so the (k, j) entry is (ad_{xi'_j} xi'_k)^T W."""
    n = columns.shape[1]
    out = np.zeros((n, n))
    for k in range(n):
        for j in range(k):
            out[k, j] = (ad(columns[:, j]) @ columns[:, k]) @ wrench
    return out


def frame_with_z(n) -> np.ndarray:
    """A rotation whose z axis is the unit vector along n (x completes it deterministically): a
    contact frame from its normal (a finite non-zero 3-vector)."""
    z = _unit(n, "n")
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


PLANAR = np.eye(6)[:, [0, 1, 5]]  # (v_x, v_y, w_z) -> a planar twist in space
