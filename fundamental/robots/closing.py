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

from ..core.params import real_array
from ..errors import ModelError, ParameterError
from . import kinematics as K
from .hands import Chain, ChainSet, Grasp, GraspContact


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
        ``squeeze`` along each normal). ModelError with fewer than two contacts."""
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


def close(hand, obj, direction, s_max: float = 2.0, steps: int = 80, link_radius: float = 0.0, tips=None,
          tol: float = 1e-9) -> Closure:
    """Close ``hand`` (a ChainSet, a list of Chains with their ``planar`` flag via ChainSet, or a URDF
    hand with ``tips``) on ``obj`` along ``direction`` (n_q: a synergy column or joint directions),
    q(s) = q_ref + s direction for s in [0, s_max]; each finger stops at its first touch.

    Raises:
        ParameterError: a direction of the wrong size or not finite, bad steps or radius.
        ModelError: a link already intersects the object at the start, no finger reaches it, or
            the hand has no link geometry.
    """
    if isinstance(hand, (list, tuple)) and all(isinstance(c, Chain) for c in hand):
        hand = ChainSet(list(hand), planar=False)
    d = real_array(direction, "closing direction").ravel()
    if d.shape != (hand.n_q,) or not np.all(np.isfinite(d)) or not np.any(d):
        raise ParameterError(f"closing direction: {hand.n_q} finite values, not all zero, got shape {d.shape}")
    if not (s_max > 0 and steps >= 2 and link_radius >= 0 and tol > 0):
        raise ParameterError(f"closing: s_max > 0, steps >= 2, link_radius >= 0, tol > 0; got {s_max}, {steps}, "
                             f"{link_radius}, {tol}")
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
            while hi - lo > tol:  # bisection on the first sign change
                mid = (lo + hi) / 2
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
