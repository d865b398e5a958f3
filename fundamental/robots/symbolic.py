"""Rigid-body kinematics as CasADi expressions: poses, twists, the tangent perturbations that
give Jacobians by algorithmic differentiation, and URDF forward kinematics through
adam-robotics (its CasADi backend).

What adam gives: the pose of every URDF link and the centre of mass as functions of the base
pose H (4 x 4) and the joint positions, in the joint order we pass (pinocchio's). What is
written here by hand, because no library gives it in the form the FGE needs: the products of
exponentials of chains of screws (Rodrigues' formula), and the first-order tangent
perturbation H (I + hat(delta)) of a pose, from which every Jacobian and preload term of
``robots.posture`` is a CasADi derivative at delta = 0.
"""

from __future__ import annotations

import difflib
import xml.etree.ElementTree as ET

import casadi as ca
import numpy as np

from .. import checks
from ..errors import FundamentalError, ModelError
from .urdf import MAX_URDF_BYTES


def hat(w):
    """The skew matrix of a 3-vector (w x . as a product)."""
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def twist_hat(xi):
    """The 4 x 4 matrix of a twist (v, w)."""
    return ca.vertcat(ca.horzcat(hat(xi[3:6]), xi[0:3]), ca.DM.zeros(1, 4))


def adjoint(g):
    """Ad_g of a CasADi pose (twists of frame b to frame a for g = g_ab; ``kinematics.adjoint``
    on numbers)."""
    R, p = g[:3, :3], g[:3, 3]
    return ca.vertcat(ca.horzcat(R, hat(p) @ R), ca.horzcat(ca.DM.zeros(3, 3), R))


def inverse(g):
    """g^-1 of a CasADi pose (``kinematics.inverse`` on numbers)."""
    R, p = g[:3, :3], g[:3, 3]
    return ca.vertcat(ca.horzcat(R.T, -R.T @ p), ca.DM([[0, 0, 0, 1]]))


def perturbed(H, delta):
    """H (I + hat(delta)): the pose moved by the body twist delta, exact to first order (every
    derivative taken here is of first order in each perturbation)."""
    return H @ (ca.DM.eye(4) + twist_hat(delta))


def angular_jacobian(R, delta):
    """Columns w_k with hat(w_k) = (dR/d delta_k) R^T: the angular velocity (world axes) per
    tangent direction."""
    dR = [ca.jacobian(R[i, :].T, delta) for i in range(3)]  # dR[i][j, k] = d R_ij / d delta_k
    rows = [(2, 1), (0, 2), (1, 0)]  # w = vee(Rdot R^T)
    return ca.vertcat(*[sum(dR[i][j, :] * R[k, j] for j in range(3)) for i, k in rows])


def quaternion_pose(x):
    """The pose of 7 values (x, y, z, then the quaternion x y z w, pinocchio's order); the
    quaternion is normalized, so that a rounded one still gives a rotation."""
    p, q = x[0:3], x[3:7] / ca.norm_2(x[3:7])
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    R = ca.vertcat(
        ca.horzcat(1 - 2 * (qy ** 2 + qz ** 2), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)),
        ca.horzcat(2 * (qx * qy + qz * qw), 1 - 2 * (qx ** 2 + qz ** 2), 2 * (qy * qz - qx * qw)),
        ca.horzcat(2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx ** 2 + qy ** 2)))
    return ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))


def planar_pose(x):
    """The pose of (x, y, angle) in the plane z = 0."""
    c, s = ca.cos(x[2]), ca.sin(x[2])
    return ca.vertcat(ca.horzcat(c, -s, 0, x[0]), ca.horzcat(s, c, 0, x[1]), ca.DM([[0, 0, 1, 0], [0, 0, 0, 1]]))


def exp_screw(xi: np.ndarray, theta):
    """exp(hat(xi) theta) for a revolute twist with a unit axis w, or a prismatic one (w = 0)."""
    v, w = np.asarray(xi[:3], dtype=float), np.asarray(xi[3:], dtype=float)
    if np.linalg.norm(w) < 1e-12:
        return ca.vertcat(ca.horzcat(ca.DM.eye(3), ca.DM(v) * theta), ca.DM([[0, 0, 0, 1]]))
    W = ca.DM(np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]))
    R = ca.DM.eye(3) + ca.sin(theta) * W + (1 - ca.cos(theta)) * (W @ W)
    p = (ca.DM.eye(3) - R) @ ca.DM(np.cross(w, v)) + ca.DM(np.outer(w, w) @ v) * theta
    return ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))


def product_of_exponentials(screws: list, q):
    """exp(xi_1 q_1) ... exp(xi_n q_n) (4 x 4) for CasADi joint values q."""
    g = ca.DM.eye(4)
    for k, xi in enumerate(screws):
        g = g @ exp_screw(xi, q[k])
    return g


def readable_urdf(path) -> tuple[str, list]:
    """The URDF's XML with the defaults of the URDF specification written out where adam needs
    them (an ``<origin>`` on every ``<inertial>`` and ``<joint>``, an ``<axis>`` on every moving
    joint) and without ``<transmission>`` elements (actuators, not kinematics); and the elements
    that were filled in. A joint whose parent or child link does not exist is refused by name,
    and so is a path that is not a readable regular file (a FIFO would block the parser)."""
    try:
        path = checks.reading_file(path, "urdf", max_bytes=MAX_URDF_BYTES)
    except FundamentalError as e:
        raise ModelError(f"{e} (the URDF is not readable)") from None
    try:
        root = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError) as e:
        raise ModelError(f"the URDF {path} is not readable XML: {e}") from None
    for transmission in root.findall("transmission"):
        root.remove(transmission)
    links = {link.get("name") for link in root.findall("link")}
    filled = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None and inertial.find("origin") is None:
            ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
            filled.append(f"link {link.get('name')}: inertial origin")
    for joint in root.findall("joint"):
        name = joint.get("name")
        for end in ("parent", "child"):
            e = joint.find(end)
            if e is None or e.get("link") not in links:
                close = difflib.get_close_matches(str(e.get("link") if e is not None else ""), sorted(links), n=3)
                raise ModelError(f"the URDF {path}: joint {name!r} has no {end} link among the URDF's links "
                                 f"(got {None if e is None else e.get('link')!r}; closest: {close})")
        if joint.find("origin") is None:
            ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
            filled.append(f"joint {name}: origin")
        if joint.get("type") in ("revolute", "continuous", "prismatic") and joint.find("axis") is None:
            ET.SubElement(joint, "axis", xyz="1 0 0")
            filled.append(f"joint {name}: axis")
    return ET.tostring(root, encoding="unicode"), filled


class UrdfKinematics:
    """A URDF's forward kinematics in CasADi (adam-robotics), joints in the order given."""

    def __init__(self, path, joints: list):
        from adam.casadi import KinDynComputations

        xml, self.filled = readable_urdf(path)
        try:
            self.kd = KinDynComputations(xml, list(joints))
        except Exception as e:  # adam raises what its parser meets: name the file and the cause
            raise ModelError(f"adam-robotics cannot read the URDF {path}: {type(e).__name__}: {e}") from None
        self._fk = {}
        self.mass = float(self.kd.get_total_mass())

    def pose(self, frame: str, H, s):
        """The 4 x 4 pose of URDF link ``frame`` in the root's frame (ModelError, with the
        closest names, for a link the URDF lacks)."""
        if not isinstance(frame, str) or not frame:
            raise ModelError(f"no link {frame!r} in this URDF for the CasADi kinematics; known: {self.link_names()}")
        if frame not in self._fk:
            try:
                self._fk[frame] = self.kd.forward_kinematics_fun(frame)
            except Exception:
                close = difflib.get_close_matches(frame, self.link_names(), n=4)
                raise ModelError(f"no link {frame!r} in this URDF for the CasADi kinematics; closest: {close}; "
                                 f"known: {self.link_names()}") from None
        return self._fk[frame](H, s)

    def link_names(self) -> list:
        """Every link of the URDF, by name."""
        return list(self.kd.rbdalgos.model.links)

    def com(self, H, s):
        """The centre of mass (3-vector) in the root's frame."""
        return self.kd.CoM_position_fun()(H, s)
