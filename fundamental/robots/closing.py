"""Closing a hand on an object: each finger moves along a direction in joint space until one of
its links touches the object, then stops; the others go on (docs/theory/quality.md).

The links are capsules: the segments between a finger's joint origins and its tip, with a
radius. A finger's contact is where its first link reaches the object (the distance found by
stepping, then bisection to ``tol``). The contacts become hard-finger contacts on the object's
surface with the z axis along the inward normal, and ``Closure.grasp()`` the grasp whose FGE
``canonical_form`` reads.

Hands: chains of screws that carry their link points (``robots.dh`` builds them), or a URDF hand
with the tip frames of its fingers (its kinematics are pinocchio's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import stiffness_matrix
from ..errors import ModelError, ParameterError
from . import kinematics as K
from .hands import Chain, ChainSet, Grasp, GraspContact

#: the most samples of the closing parameter per finger (each costs one distance per link)
MAX_STEPS = 10_000
#: the largest closing parameter: q moves by s_max times the direction, far beyond a joint's turn
MAX_S = 1e6
#: bisections refine a touch from a step of s_max / steps to tol; 200 halve any float interval to
#: adjacent floats, so the loop ends even when tol is below the spacing of floats near s
MAX_BISECTIONS = 200


@arguments()
@dataclass
class Finger:
    """A finger of the hand being closed: its name, its joints in q, and (URDF) its tip frame."""
    name: str
    joints: np.ndarray
    tip_frame: str | None = None


@dataclass
class FingerContact:
    """Where a finger touched: the closing parameter s, the link (0-based joint index on the
    finger), the contact point on the object's surface and the inward normal there."""
    finger: str
    s: float
    link: int
    point: np.ndarray
    normal: np.ndarray


@dataclass
class Closure:
    """A closed hand: the final posture q, the contacts made, the fingers that did not touch."""
    hand: object
    planar: bool
    obj: object
    q: np.ndarray
    contacts: list
    missed: list
    fingers: list

    def grasp(self, k_c=1000.0, k_q=1.0, synergies=None, k_sigma=1.0, squeeze=1.0, name="closed grasp") -> Grasp:
        """The grasp of the contacts made (hard fingers, the preload the internal force nearest to
        ``squeeze`` along each normal).

        Raises:
            ParameterError: an argument refused by ``grasp_arguments`` (named).
            ModelError: fewer than two contacts.
        """
        k_c, k_q, synergies, k_sigma, squeeze, name = grasp_arguments(self.hand, self.planar, k_c, k_q, synergies,
                                                                      k_sigma, squeeze, name)
        if len(self.contacts) < 2:
            raise ModelError(f"{name}: the hand closed with {len(self.contacts)} contact(s) "
                             f"({[c.finger for c in self.contacts]}); a grasp needs at least two")
        frames = [K.frame_with_z(-c.normal) for c in self.contacts]
        centre = self.obj.centre
        if isinstance(self.hand, ChainSet):
            chains = self.hand.at(self.q).chains
            contacts = [GraspContact(c.finger, c.link, tuple(c.point[:2] if self.planar else c.point),
                                     float(np.arctan2(c.normal[0], -c.normal[1])) if self.planar else R, "hard_finger",
                                     k_c) for c, R in zip(self.contacts, frames, strict=True)]
            g = Grasp(chains, contacts, object_position=tuple(centre[:2] if self.planar else centre),
                      planar=self.planar, joint_stiffness=k_q, synergies=synergies,
                      synergy_stiffness=k_sigma if synergies is not None else None, name=name)
        else:
            hand = self.hand.at(self.q)
            contacts = [GraspContact(_link_frame(hand, f, c.link), position=tuple(c.point), frame=R,
                                     model="hard_finger", stiffness=k_c)
                        for c, R, f in zip(self.contacts, frames, [self._finger(c.finger) for c in self.contacts],
                                           strict=True)]
            g = Grasp(None, contacts, object_position=tuple(centre), joint_stiffness=k_q, synergies=synergies,
                      synergy_stiffness=k_sigma if synergies is not None else None, name=name, hand=hand)
        g.squeeze(squeeze)
        g.object_shape = _shape(self.obj, self.planar)
        return g

    def _finger(self, name) -> Finger:
        return next(f for f in self.fingers if f.name == name)


GRASP_OPTIONS = ("k_c", "k_q", "synergies", "k_sigma", "squeeze", "name")
#: the largest preload squeeze taken (in force units): products with stiffnesses stay finite
MAX_SQUEEZE = 1e100


@arguments()
def grasp_arguments(hand, planar, k_c=1000.0, k_q=1.0, synergies=None, k_sigma=1.0, squeeze=1.0,
                    name="closed grasp") -> tuple:
    """The arguments of ``Closure.grasp``, checked: the stiffnesses k_c (per hard-finger contact),
    k_q (the joints) and k_sigma (the synergies) a number, their diagonal or an SPD matrix; the
    synergies an (n_q, n_s) real matrix or None; squeeze a finite number; name text.

    Raises:
        ParameterError: naming the argument.
    """
    from .contact_models import selection
    from .urdf import UrdfHand

    if not isinstance(hand, (ChainSet, UrdfHand)):
        raise ParameterError(f"hand: expected a ChainSet or a UrdfHand, got {type(hand).__name__}")
    k_c = stiffness_matrix(k_c, selection("hard_finger", planar).shape[1], "k_c")
    k_q = stiffness_matrix(k_q, hand.n_q, "k_q")
    if synergies is not None:
        synergies = checks.real_array(synergies, "synergies", shape=(hand.n_q, None))
        if synergies.shape[1] < 1:
            raise ParameterError(f"synergies: expected shape ({hand.n_q}, n_s) with n_s >= 1, got {synergies.shape}")
    # checked on every path: unused without synergies, yet a value given must be a stiffness (of any size)
    n_s = synergies.shape[1] if synergies is not None else (np.shape(k_sigma)[0] if np.ndim(k_sigma) else 1)
    k_sigma = stiffness_matrix(k_sigma, n_s, "k_sigma")
    squeeze = checks.real_scalar(squeeze, "squeeze", low=-MAX_SQUEEZE, high=MAX_SQUEEZE)
    return k_c, k_q, synergies, k_sigma, squeeze, checks.text(name, "name")


def _shape(obj, planar):
    from .objects import Sphere

    if isinstance(obj, Sphere):
        return ("circle" if planar else "sphere", obj.radius)
    return (type(obj).__name__.lower(), obj.size)


def _link_frame(hand, finger: Finger, link: int) -> str:
    """The URDF frame of the body that the finger's ``link``-th joint moves."""
    model = hand.model
    fid = hand.frame_id(finger.tip_frame)
    joints = [j for j in model.supports[model.frames[fid].parentJoint] if j > 0]
    joint = joints[link]
    body = [f.name for f in model.frames if f.parentJoint == joint and f.type == hand.pin.FrameType.BODY]
    return body[0]


# -- the kinematics of the fingers' links ---------------------------------------------------------
def _fingers(hand, tips) -> list:
    if isinstance(hand, ChainSet):
        if any(c.points is None for c in hand.chains):
            raise ModelError("closing a hand needs its link points: build the fingers with robots.dh, or give "
                             "Chain(points=...) (each joint's origin, then the tip, at q = 0)")
        if any(c.parent is not None for c in hand.chains):
            raise ModelError("closing a tree of chains is not supported")
        return [Finger(c.name, np.arange(hand.offset[c.name], hand.offset[c.name] + len(c.joints)))
                for c in hand.chains]
    if not tips:
        raise ModelError("closing a URDF hand needs the tip frames of its fingers (tips=...)")
    out = []
    for tip in tips:
        fid = hand.frame_id(tip)
        joints = [j for j in hand.model.supports[hand.model.frames[fid].parentJoint] if j > 0]
        out.append(Finger(tip, np.array([hand.model.joints[j].idx_v for j in joints]), tip))
    return out


def _segments(hand, finger: Finger, q) -> np.ndarray:
    """The finger's link points at posture q: each joint's origin, then the tip (palm frame)."""
    if isinstance(hand, ChainSet):
        chain = next(c for c in hand.chains if c.name == finger.name)
        g, pts = np.eye(4), []
        for joint, qk, p in zip(chain.joints, q[finger.joints], chain.points[:-1], strict=True):
            pts.append((g @ np.append(p, 1.0))[:3])
            g = g @ K.exp_twist(joint.screw(hand.planar), qk)
        pts.append((g @ np.append(chain.points[-1], 1.0))[:3])
        return np.array(pts)
    pin = hand.pin
    pin.framesForwardKinematics(hand.model, hand.data, q)
    model, fid = hand.model, hand.frame_id(finger.tip_frame)
    joints = [j for j in model.supports[model.frames[fid].parentJoint] if j > 0]
    return np.array([hand.data.oMi[j].translation.copy() for j in joints] + [hand.data.oMf[fid].translation.copy()])


def _clearance(obj, pts, radius) -> tuple[float, int, float]:
    """(smallest signed distance, link index, t along it) of a finger's capsules."""
    best = (np.inf, -1, 0.0)
    for k in range(len(pts) - 1):
        if np.linalg.norm(pts[k + 1] - pts[k]) < 1e-12:
            continue  # two joints at one point (an abduction and a flexion): no link between them
        d, t = obj.capsule_distance(pts[k], pts[k + 1], radius)
        if d < best[0]:
            best = (d, k, t)
    return best


@arguments()
def closing_arguments(hand, obj, direction, s_max=2.0, steps=80, link_radius=0.0, tips=None, tol=1e-9) -> tuple:
    """The arguments of ``close``, checked and in the form it uses: (hand as a ChainSet or a URDF
    hand, direction, s_max, steps, link_radius, tips, tol). The planner checks them once, before
    its samples.

    Raises:
        ParameterError: naming the argument (``hand``, ``obj``, ``direction``, ``s_max``, ``steps``,
            ``link_radius``, ``tips``, ``tol``) and what it expected.
    """
    from .objects import Primitive
    from .urdf import UrdfHand

    if isinstance(hand, (list, tuple)) and hand and all(isinstance(c, Chain) for c in hand):
        hand = ChainSet(list(hand), planar=False)
    if not isinstance(hand, (ChainSet, UrdfHand)):
        raise ParameterError(f"hand: expected a ChainSet, a non-empty list of Chains or a UrdfHand, "
                             f"got {type(hand).__name__}")
    if not isinstance(obj, Primitive):
        raise ParameterError(f"obj: expected a Sphere, a Cylinder or a Box (robots.objects), got {type(obj).__name__}")
    d = checks.real_array(direction, "direction", shape=(hand.n_q,))
    if not np.any(d):
        raise ParameterError("direction: all zero; the hand would not move")
    s_max = checks.positive(s_max, "s_max", high=MAX_S)
    steps = checks.count(steps, "steps", least=2, most=MAX_STEPS)
    link_radius = checks.real_scalar(link_radius, "link_radius", low=0.0, high=checks.MAX_LENGTH)
    tol = checks.positive(tol, "tol", high=s_max)
    if isinstance(hand, ChainSet):
        if tips is not None:
            raise ParameterError("tips: only for a URDF hand (a chain of screws ends at its last link point)")
    else:
        tips = hand.frames(tips, "tips")
    return hand, d, s_max, steps, link_radius, tips, tol


@arguments()
def close(hand, obj, direction, s_max: float = 2.0, steps: int = 80, link_radius: float = 0.0, tips=None,
          tol: float = 1e-9) -> Closure:
    """Close ``hand`` (a ChainSet, a list of Chains with their ``planar`` flag via ChainSet, or a URDF
    hand with ``tips``) on ``obj`` along ``direction`` (n_q: a synergy column or joint directions),
    q(s) = q_ref + s direction for s in [0, s_max]; each finger stops at its first touch.

    ``steps`` (at most ``MAX_STEPS``) samples of s locate each finger's first touch, then at most
    ``MAX_BISECTIONS`` bisections refine it to ``tol``.

    Raises:
        ParameterError: an argument refused by ``closing_arguments`` (named).
        ModelError: a link already intersects the object at the start, no finger reaches it, or
            the hand has no link geometry.
    """
    hand, d, s_max, steps, link_radius, tips, tol = closing_arguments(hand, obj, direction, s_max, steps,
                                                                      link_radius, tips, tol)
    fingers = _fingers(hand, tips)
    q0 = hand.q_ref.copy()
    for f in fingers:
        dist, link, _ = _clearance(obj, _segments(hand, f, q0), link_radius)
        if dist < 0:
            raise ModelError(f"closing: the object already intersects link {link} of finger {f.name} at the start "
                             f"posture (by {-dist:.3g}); start from an open hand")
    q, contacts, missed = q0.copy(), [], []
    for f in fingers:
        found = _first_touch(hand, obj, f, q0, d, s_max, steps, link_radius, tol)
        if found is None:
            q[f.joints] = q0[f.joints] + s_max * d[f.joints]
            missed.append(f.name)
            continue
        s, link, point, normal = found
        q[f.joints] = q0[f.joints] + s * d[f.joints]
        contacts.append(FingerContact(f.name, s, link, point, normal))
    if not contacts:
        raise ModelError(f"closing: no finger reaches the object within s <= {s_max} (the nearest stays "
                         f"{min(_clearance(obj, _segments(hand, f, q), link_radius)[0] for f in fingers):.3g} away)")
    return Closure(hand, hand.planar if isinstance(hand, ChainSet) else False, obj, q, contacts, missed, fingers)


def _first_touch(hand, obj, finger, q0, d, s_max, steps, radius, tol):
    """(s, link, surface point, outward normal) of the finger's first touch, or None."""
    def at(s):
        q = q0.copy()
        q[finger.joints] = q0[finger.joints] + s * d[finger.joints]
        return _clearance(obj, _segments(hand, finger, q), radius), q

    lo = 0.0
    for s in np.linspace(0.0, s_max, steps + 1)[1:]:
        (dist, _, _), _ = at(s)
        if dist <= 0:
            hi = s
            for _ in range(MAX_BISECTIONS):  # bisection on the first sign change
                mid = (lo + hi) / 2
                if hi - lo <= tol or not lo < mid < hi:
                    break
                if at(mid)[0][0] <= 0:
                    hi = mid
                else:
                    lo = mid
            (dist, link, t), q = at(hi)
            pts = _segments(hand, finger, q)
            axis = pts[link] + t * (pts[link + 1] - pts[link])
            point = obj.surface_point(axis)
            return hi, link, point, obj.normal(axis)
        lo = s
    return None
