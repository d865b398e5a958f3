"""Mapping a human hand's synergies to a robot hand through a virtual sphere (Gioioso, Salvietti,
Malvezzi, Prattichizzo, IEEE T-RO 2013; SynGrasp's mapping), docs/theory/quality.md.

A hand's fingertips p_i define a virtual sphere: centre o (their mean), radius r (their mean
distance from o). A motion of the fingertips moves the sphere as a rigid body and changes its
size, in the least-squares sense:

    p_i' = v + w x (p_i - o) + rho (p_i - o) / r,    (v, w, rho) = A^+ [p_i'],

A the 3 n x 7 matrix of that model. The human synergy sigma moves the human fingertips by
J_h S_h sigma, hence the sphere by A_h^+ J_h S_h sigma. The robot's fingertips reproduce that
motion on its own sphere, with the translation and the size change scaled by the ratio of the
radii k = r_r / r_h (the rotation is not scaled), and its joints follow by least squares:

    S_r = J_r^+ A_r diag(k R, R, k) A_h^+ J_h S_h.

R turns the human palm frame's vectors into the robot's: the two hands' palm frames point their
axes differently (the paradigmatic hand's fingers run along y with the palm facing -z, the
Allegro's along z with the palm facing +x), and a motion that curls the human fingers toward
the palm is a rotation about the human x axis but about the Allegro's -y axis. With R = I
across such frames the human closing maps to a sideways sweep of the robot's fingers.

When J_r has full row rank (the robot's fingertips can move independently) the robot's sphere
then moves exactly as the scaled, turned human one; at a posture where J_r loses rank (the
Allegro flat: its fingertips cannot move toward the palm independently) only in least squares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ParameterError
from .hands import Grasp, GraspContact


@dataclass
class VirtualSphere:
    """A virtual sphere: centre, radius, and the fingertips that define it."""
    centre: np.ndarray
    radius: float
    tips: np.ndarray

    def model(self) -> np.ndarray:
        """A (3 n x 7): the fingertip velocities of the sphere's motion (v, w, rho)."""
        rows = []
        for p in self.tips:
            d = p - self.centre
            hat = np.array([[0, d[2], -d[1]], [-d[2], 0, d[0]], [d[1], -d[0], 0]])  # w x d = hat @ w
            rows.append(np.hstack([np.eye(3), hat, (d / self.radius)[:, None]]))
        return np.vstack(rows)

    def motion(self, tip_velocities) -> np.ndarray:
        """(v, w, rho): the sphere motion nearest to the fingertip velocities (least squares), given
        as n x 3 (a row per fingertip) or stacked (3 n)."""
        n = len(self.tips)
        v = checks.real_array(tip_velocities, "tip_velocities", ndim=(1, 2))
        if v.shape not in ((n, 3), (3 * n,)):
            raise ParameterError(f"tip_velocities: expected shape ({n}, 3) or ({3 * n},), got {v.shape}")
        return np.linalg.lstsq(self.model(), v.ravel(), rcond=None)[0]


@arguments()
def fingertips(hand, tips=None) -> tuple[np.ndarray, np.ndarray]:
    """(fingertip points n x 3, their Jacobian 3 n x n_q) of a hand at its reference: the chains'
    last link points (chains of screws), or the URDF frames ``tips``."""
    from .hands import ChainSet

    hand, tips = _hand(hand, tips, "hand", "tips")
    if isinstance(hand, ChainSet):
        from . import kinematics as K

        points, contacts = [], []
        for c in hand.chains:
            if c.points is None:
                raise ParameterError(f"chain {c.name}: fingertips need the chain's link points (robots.dh builds them)")
            _, g = K.spatial_jacobian([j.screw(hand.planar) for j in c.joints], c.q_ref)
            p = (g @ np.append(c.points[-1], 1.0))[:3]
            points.append(p)
            contacts.append(GraspContact(c.name, len(c.joints) - 1, tuple(p), np.eye(3), "hard_finger"))
        chains = hand.chains
    else:
        points = [hand.frame_pose(t)[:3, 3] for t in tips]
        contacts = [GraspContact(t, frame=np.eye(3), model="hard_finger") for t in tips]
        chains = None
    # contact frames aligned with the palm: the hand Jacobian's rows are the fingertips' velocities
    g = Grasp(chains, contacts, object_position=tuple(np.mean(points, axis=0)), hand=hand)
    return np.array(points), g.jacobian()


def _hand(hand, tips, what: str, tips_what: str):
    """A hand and its tip frames, checked: a ChainSet (no tips) or a URDF hand with at least three."""
    from .hands import ChainSet
    from .urdf import UrdfHand

    if isinstance(hand, ChainSet):
        if tips is not None:
            raise ParameterError(f"{tips_what}: only for a URDF hand (a chain's fingertip is its last link point)")
        return hand, None
    if isinstance(hand, UrdfHand):
        return hand, hand.frames(tips, tips_what, least=3)
    raise ParameterError(f"{what}: expected a ChainSet or a UrdfHand, got {type(hand).__name__}")


@arguments()
def virtual_sphere(points) -> VirtualSphere:
    """The virtual sphere of fingertip points (at least three, not all at one point)."""
    p = checks.real_array(points, "points", shape=(None, 3))
    if p.shape[0] < 3:
        raise ParameterError(f"points: at least three fingertips (n x 3) make a virtual sphere, got shape {p.shape}")
    if np.abs(p).max() > checks.MAX_LENGTH:
        raise ParameterError(f"points: coordinates of at most {checks.MAX_LENGTH:g} in magnitude")
    o = p.mean(axis=0)
    r = float(np.linalg.norm(p - o, axis=1).mean())
    if not r > 1e-12 * float(np.abs(p).max()):  # coincident to round-off: no radius to scale by
        raise ParameterError(f"points: the fingertips coincide (mean distance {r:.3g} from their centre): "
                             f"no virtual sphere")
    return VirtualSphere(o, r, p)


@dataclass
class SynergyMapping:
    """The robot synergy matrix S_r and what it came from: the two virtual spheres, the scale k,
    the human and robot fingertip Jacobians and the rotation R between the palm frames."""
    S_robot: np.ndarray
    human: VirtualSphere
    robot: VirtualSphere
    scale: float
    J_human: np.ndarray
    J_robot: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def human_motion(self, S_human) -> np.ndarray:
        """The human sphere's motion per synergy (7 x n_s)."""
        S = checks.real_array(S_human, "S_human", shape=(self.J_human.shape[1], None))
        return np.linalg.lstsq(self.human.model(), self.J_human @ S, rcond=None)[0]

    def robot_motion(self) -> np.ndarray:
        """The robot sphere's motion per mapped synergy (7 x n_s)."""
        return np.linalg.lstsq(self.robot.model(), self.J_robot @ self.S_robot, rcond=None)[0]


def _sphere_map(scale: float, R) -> np.ndarray:
    """diag(k R, R, k): a human sphere motion (v, w, rho) as the robot's, the translation and the
    growth scaled by k, the translation and the rotation turned by R."""
    M = np.zeros((7, 7))
    M[:3, :3], M[3:6, 3:6], M[6, 6] = scale * R, R, scale
    return M


@arguments()
def map_synergies(human, S_human, robot, human_tips=None, robot_tips=None, rotation=None) -> SynergyMapping:
    """Map the human hand's synergies S_human (n_qh x n_s) to the robot hand through their
    virtual spheres (``human``/``robot``: ChainSets, or URDF hands with their tip frames), at each
    hand's reference posture. ``rotation``: R (3 x 3), the robot palm frame's coordinates of the
    human palm frame's axes (default I: the two frames point alike)."""
    human, human_tips = _hand(human, human_tips, "human", "human_tips")
    robot, robot_tips = _hand(robot, robot_tips, "robot", "robot_tips")
    S_h = checks.real_array(S_human, "S_human", shape=(human.n_q, None))
    if S_h.shape[1] < 1:
        raise ParameterError(f"S_human: expected shape ({human.n_q}, n_s) with n_s >= 1, got {S_h.shape}")
    R = np.eye(3) if rotation is None else checks.rotation(rotation, "rotation")
    ph, Jh = fingertips(human, human_tips)
    pr, Jr = fingertips(robot, robot_tips)
    sh, sr = virtual_sphere(ph), virtual_sphere(pr)
    k = sr.radius / sh.radius
    motion = np.linalg.lstsq(sh.model(), Jh @ S_h, rcond=None)[0]
    S_r = np.linalg.lstsq(Jr, sr.model() @ _sphere_map(k, R) @ motion, rcond=None)[0]
    return SynergyMapping(S_r, sh, sr, k, Jh, Jr, R)
