"""Closing a hand on an object along a direction in joint space (docs/theory/quality.md).

``contacts="links"`` (the default): the whole hand closes on its own geometry (a URDF hand's
collision shapes, a chain's capsules; ``robots.link_geometry``). A joint stops when a piece it
carries touches the object: the joints proximal to a touching link stop, the distal ones go on
until their own links touch, a joint limit or s_max. Each piece in touch is a contact (a
fingertip, a phalanx or the palm), found by conservative advancement: s steps by the pieces'
distances over a bound on their speed, so no step passes through the object.

``contacts="tips"`` (the closing of before, kept for comparison): each finger stops at its first
touch, its links capsules, found by fixed steps then bisection to ``tol``; a URDF joint stops
at its limit on the way (the others of the finger go on).

The contacts become hard-finger contacts on the object's surface with the z axis along the
inward normal, and ``Closure.grasp()`` the grasp whose FGE ``canonical_form`` reads.

Hands: chains of screws that carry their link points (``robots.dh`` builds them), or a URDF hand
with the tip frames of its fingers (its kinematics are pinocchio's).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import stiffness_matrix
from ..errors import AccuracyWarning, ModelError, ParameterError
from . import kinematics as K
from .hands import Chain, ChainSet, Grasp, GraspContact

#: the most samples of the closing parameter per finger (each costs one distance per link)
MAX_STEPS = 10_000
#: the largest closing parameter: q moves by s_max times the direction, far beyond a joint's turn
MAX_S = 1e6
#: bisections refine a touch from a step of s_max / steps to tol; 200 halve any float interval to
#: adjacent floats, so the loop ends even when tol is below the spacing of floats near s
MAX_BISECTIONS = 200
#: the most advancement steps of one closing on the links (each costs a distance per nearby piece)
MAX_ADVANCES = 20_000
#: the ways of closing: the whole hand on its links, or each finger to its first touch
CONTACTS = ("links", "tips")


@arguments()
@dataclass
class Finger:
    """A finger of the hand being closed: its name, its joints in q, and (URDF) its tip frame."""
    name: str
    joints: np.ndarray
    tip_frame: str | None = None


@dataclass
class FingerContact:
    """Where the hand touched: the finger ("palm" for the palm), the closing parameter s, the link
    (0-based joint index on the finger; None on the palm), the contact point on the object's
    surface, the object's outward unit normal there (the contact frame's z is its opposite, the
    inward normal), the kind ("fingertip", "phalanx" or "palm"), the contact model, the contact
    frame (z inward), and (links) the piece of geometry and the URDF frame it is attached to."""
    finger: str
    s: float
    link: int | None
    point: np.ndarray
    normal: np.ndarray
    kind: str = "fingertip"
    model: str = "hard_finger"
    frame: np.ndarray = None
    piece: str | None = None
    body: str | None = None

    def __post_init__(self):
        if self.frame is None:
            self.frame = K.frame_with_z(-np.asarray(self.normal, dtype=float))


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
    converged: bool = True  # False: MAX_ADVANCES ran out before every piece stopped (warned)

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
        frames = [c.frame for c in self.contacts]
        centre = self.obj.centre
        if isinstance(self.hand, ChainSet):
            chains = self.hand.at(self.q).chains
            contacts = [GraspContact(c.finger, c.link, tuple(c.point[:2] if self.planar else c.point),
                                     float(np.arctan2(c.normal[0], -c.normal[1])) if self.planar else R, c.model,
                                     k_c) for c, R in zip(self.contacts, frames, strict=True)]
            g = Grasp(chains, contacts, object_position=tuple(centre[:2] if self.planar else centre),
                      planar=self.planar, joint_stiffness=k_q, synergies=synergies,
                      synergy_stiffness=k_sigma if synergies is not None else None, name=name)
        else:
            hand = self.hand.at(self.q)
            contacts = [GraspContact(c.body or _link_frame(hand, f, c.link), position=tuple(c.point), frame=R,
                                     model=c.model, stiffness=k_c)
                        for c, R, f in zip(self.contacts, frames, [self._finger(c.finger) for c in self.contacts],
                                           strict=True)]
            g = Grasp(None, contacts, object_position=tuple(centre), joint_stiffness=k_q, synergies=synergies,
                      synergy_stiffness=k_sigma if synergies is not None else None, name=name, hand=hand)
        g.squeeze(squeeze)
        g.object_shape = _shape(self.obj, self.planar)
        g.contact_kinds = [c.kind for c in self.contacts]
        return g

    def _finger(self, name) -> Finger | None:
        return next((f for f in self.fingers if f.name == name), None)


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
def closing_arguments(hand, obj, direction, s_max=2.0, steps=80, link_radius=0.0, tips=None, tol=1e-9,
                      palm=None) -> tuple:
    """The arguments of ``close``, checked and in the form it uses: (hand as a ChainSet or a URDF
    hand, direction, s_max, steps, link_radius, tips, tol, palm). The planner checks them once,
    before its samples.

    Raises:
        ParameterError: naming the argument (``hand``, ``obj``, ``direction``, ``s_max``, ``steps``,
            ``link_radius``, ``tips``, ``tol``, ``palm``) and what it expected.
    """
    from .link_geometry import Palm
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
        if palm is not None:
            raise ParameterError("palm: only for a chain of screws (a URDF hand's palm is its collision geometry)")
    if palm is not None and not isinstance(palm, Palm):
        raise ParameterError(f"palm: expected a robots.link_geometry.Palm or None, got {type(palm).__name__}")
    return hand, d, s_max, steps, link_radius, tips, tol, palm


@arguments()
def close(hand, obj, direction, s_max: float = 2.0, steps: int = 80, link_radius: float = 0.0, tips=None,
          tol: float = 1e-9, contacts: str = "links", palm=None) -> Closure:
    """Close ``hand`` (a ChainSet, a list of Chains with their ``planar`` flag via ChainSet, or a URDF
    hand with ``tips``, the tip frames naming its fingers) on ``obj`` along ``direction`` (n_q: a
    synergy column or joint directions), q(s) = q_ref + s direction for s in [0, s_max].

    ``contacts="links"``: the whole hand closes on its own geometry (a URDF hand's collision
    shapes; capsules of ``link_radius`` on a chain); a joint stops when a link it carries touches,
    the distal joints go on; a URDF joint also stops at its limit; every touching piece is a
    contact (fingertip, phalanx or palm), to ``tol`` in s by conservative advancement (at most
    ``MAX_ADVANCES`` steps: past them, an AccuracyWarning and ``Closure.converged`` False).
    ``palm`` (a chain only: ``link_geometry.Palm``): a box that never moves, a contact where the
    object touches it at the start (within tol times the object's size); with ``palm.rest`` the
    object is first set down on it (moved along its top face's normal by their distance:
    ``Closure.obj`` is the object as set down). ``contacts="tips"``: each finger stops at its first touch, found by ``steps`` (at most
    ``MAX_STEPS``) samples of s, then at most ``MAX_BISECTIONS`` bisections to ``tol``; a URDF
    joint stops at its limit on the way.

    Raises:
        ParameterError: an argument refused by ``closing_arguments`` (named), or ``contacts``
            other than "links" and "tips".
        ModelError: a link already intersects the object at the start, no finger reaches it, or
            the hand has no link geometry.
    """
    contacts = checks.choice(contacts, "contacts", CONTACTS)
    hand, d, s_max, steps, link_radius, tips, tol, palm = closing_arguments(hand, obj, direction, s_max, steps,
                                                                            link_radius, tips, tol, palm)
    fingers = _fingers(hand, tips)
    if contacts == "links":
        return _close_links(hand, obj, fingers, d, s_max, link_radius, tol, palm)
    if palm is not None:
        raise ParameterError("palm: only when closing on the links (contacts='links')")
    q0 = hand.q_ref.copy()
    for f in fingers:
        dist, link, _ = _clearance(obj, _segments(hand, f, q0), link_radius)
        if dist < 0:
            raise ModelError(f"closing: the object already intersects link {link} of finger {f.name} at the start "
                             f"posture (by {-dist:.3g}); start from an open hand")
    q, found_contacts, missed = q0.copy(), [], []
    limits = _limits(hand)
    for f in fingers:
        found = _first_touch(hand, obj, f, q0, d, s_max, steps, link_radius, tol, limits)
        if found is None:
            q[f.joints] = _stopped(q0, s_max, d, *limits)[f.joints]
            missed.append(f.name)
            continue
        s, link, point, normal = found
        q[f.joints] = _stopped(q0, s, d, *limits)[f.joints]
        found_contacts.append(FingerContact(f.name, s, link, point, normal))
    if not found_contacts:
        raise ModelError(f"closing: no finger reaches the object within s <= {s_max} (the nearest stays "
                         f"{min(_clearance(obj, _segments(hand, f, q), link_radius)[0] for f in fingers):.3g} away)")
    return Closure(hand, hand.planar if isinstance(hand, ChainSet) else False, obj, q, found_contacts, missed, fingers)


# -- closing on the links: conservative advancement ----------------------------------------------
class _Advance:
    """The state of a whole-hand closing: the posture at s, the joints still moving, and per piece
    its last distance (at s_eval, the speed bound then) and, once it touches, its contact."""

    def __init__(self, hand, obj, fingers, d, s_max, radius, tol, palm=None):
        from . import link_geometry

        self.q0, self.d, self.s_max, self.tol = hand.q_ref.copy(), d, s_max, tol
        self.geo = link_geometry.for_hand(hand, fingers, radius, self.q0, d, s_max, palm)
        if palm is not None and palm.rest:
            obj = _set_down(obj, self.geo, len(self.geo.pieces) - 1, palm.up, tol * float(np.max(obj.size)))
        self.target = (obj.collision_shape(), obj.collision_placement())
        self.obj, self.size = obj, float(np.max(obj.size))
        self.moving = np.zeros(hand.n_q, bool)
        for f in fingers:
            self.moving[f.joints] = d[f.joints] != 0
        self.low, self.high = _limits(hand)
        self.q, self.s = self.q0.copy(), 0.0
        n = len(self.geo.pieces)
        self.d_eval, self.s_eval, self.v_eval = np.full(n, np.inf), np.zeros(n), np.zeros(n)
        self.near, self.touched = [None] * n, {}

    def speeds(self) -> np.ndarray:
        return self.geo.speeds(self.d, self.moving)

    def evaluate(self, k, speed):
        k = int(k)
        self.near[k] = self.geo.distance(k, self.target)
        self.d_eval[k], self.s_eval[k], self.v_eval[k] = self.near[k].distance, self.s, speed

    def gap(self, speed) -> float:
        """Touching: within tol of s at the piece's speed bound (or tol times the object's size, for
        a piece that does not move)."""
        return self.tol * max(speed, self.size)

    def start(self):
        """Every piece at s = 0: an overlap is refused, a piece already touching is a contact."""
        self.geo.place(self.q)
        v = self.speeds()
        for k, piece in enumerate(self.geo.pieces):
            self.evaluate(k, v[k])
            if self.d_eval[k] < -self.gap(v[k]):
                where = "the palm" if piece.finger is None else f"link {piece.link} of finger {piece.finger}"
                raise ModelError(f"closing: the object already intersects {where} ({piece.name}) at the start posture "
                                 f"(by {-self.d_eval[k]:.3g}); start from an open hand, the object clear of the palm")
        self.touch(range(len(v)), v)

    def touch(self, evaluated, v):
        """The evaluated pieces within their gap touch: the joints that carry them stop."""
        for k in evaluated:
            if k not in self.touched and self.d_eval[k] <= self.gap(v[k]):
                self.touched[k] = (self.s, self.near[k])
                self.moving[self.geo.pieces[k].joints] = False

    def step(self) -> bool:
        """One advancement; False when nothing moves any more (or s_max is reached)."""
        at_limit = self.moving & (((self.d > 0) & (self.q >= self.high)) | ((self.d < 0) & (self.q <= self.low)))
        self.moving[at_limit] = False
        v = self.speeds()
        live = np.array([k not in self.touched and v[k] > 0 for k in range(len(v))], bool)
        if not self.moving.any() or self.s >= self.s_max:
            return False  # a joint that carries no piece goes on to its limit or s_max
        # the distance of a piece not evaluated at s is at least its last one less its speed bound times the way since
        ahead = np.where(live, (self.d_eval - self.v_eval * (self.s - self.s_eval)) / np.where(live, v, 1.0), np.inf)
        stale = live & (self.s_eval < self.s) & (ahead <= 4 * max(ahead.min(), 0.0))
        for k in np.flatnonzero(stale):  # the nearest pieces again, at s (the far ones cannot touch soon)
            self.evaluate(k, v[k])
            ahead[k] = self.d_eval[k] / v[k]
        before = self.moving.copy()
        self.touch(np.flatnonzero(stale), v)
        if not np.array_equal(before, self.moving):
            return True  # a piece touched: its joints stopped; the speeds change
        dq = np.where(self.moving, self.d, 0.0)
        to_limit = np.where(dq > 0, (self.high - self.q) / np.where(dq > 0, dq, 1.0),
                            np.where(dq < 0, (self.low - self.q) / np.where(dq < 0, dq, 1.0), np.inf))
        ds = min(ahead.min(), to_limit.min(), self.s_max - self.s)
        if self.s + max(ds, 0.0) == self.s and live.any():  # tol below the spacing of floats near s: touching
            k = int(np.argmin(ahead))
            self.touched[k] = (self.s, self.near[k])
            self.moving[self.geo.pieces[k].joints] = False
            return True
        self.s = min(self.s + max(ds, 0.0), self.s_max)
        self.q = np.where(self.moving, _stopped(self.q0, self.s, self.d, self.low, self.high), self.q)
        self.geo.place(self.q)
        return True

    def contacts(self) -> list:
        """The touching pieces as contacts on the object's surface, with its normal there."""
        out = []
        for k, (s, near) in sorted(self.touched.items()):
            piece = self.geo.pieces[k]
            point, normal = _on_surface(self.obj, near, self.size)
            out.append(FingerContact(piece.finger or "palm", s, piece.link, point, normal, self.geo.kind(k, near),
                                     piece=piece.name, body=piece.frame))
        return out


def _set_down(obj, geo, k, up, gap):
    """The object moved along ``up`` until piece k (the palm) is within ``gap`` of it: by their
    signed distance, again while the nearest feature changes (an object over the box's edge)."""
    import dataclasses

    for _ in range(8):
        dist = geo.distance(k, (obj.collision_shape(), obj.collision_placement())).distance
        if abs(dist) <= gap / 2:
            return obj
        pose = obj.pose.copy()
        pose[:3, 3] = pose[:3, 3] - dist * up
        obj = dataclasses.replace(obj, pose=pose)
    return obj


def _close_links(hand, obj, fingers, d, s_max, radius, tol, palm=None) -> Closure:
    run = _Advance(hand, obj, fingers, d, s_max, radius, tol, palm)
    run.start()
    converged = False
    for _ in range(MAX_ADVANCES):
        if not run.step():
            converged = True
            break
    if not converged:
        warnings.warn(f"closing: {MAX_ADVANCES} advancement steps ran out at s = {run.s:.6g} before every link "
                      f"stopped; the contacts found so far are returned (Closure.converged is False)",
                      AccuracyWarning, stacklevel=3)
    contacts = run.contacts()
    if not contacts:
        raise ModelError(f"closing: no finger reaches the object within s <= {s_max} (its nearest link stays "
                         f"{np.min(run.d_eval):.3g} away when the hand stops)")
    reached = {c.finger for c in contacts}
    missed = [f.name for f in fingers if f.name not in reached]
    return Closure(hand, hand.planar if isinstance(hand, ChainSet) else False, run.obj, run.q, contacts, missed, fingers,
                   converged)


def _on_surface(obj, near, size) -> tuple[np.ndarray, np.ndarray]:
    """The contact point and the outward normal from the object's own geometry: at a point just
    outside, along coal's normal from the object's nearest point (an edge's or a corner's normal
    is the direction to the link, as coal finds it)."""
    n = near.normal
    outside = near.on_object - 1e-6 * size * n if np.all(np.isfinite(n)) and np.linalg.norm(n) > 0.5 else near.on_link
    normal = obj.normal(outside)
    return outside - obj.distance(outside) * normal, normal


def _limits(hand) -> tuple[np.ndarray, np.ndarray]:
    """The joints' limits: a URDF's (none where it gives none), none on a chain of screws."""
    if isinstance(hand, ChainSet):
        return np.full(hand.n_q, -np.inf), np.full(hand.n_q, np.inf)
    low, high = np.array(hand.model.lowerPositionLimit, float), np.array(hand.model.upperPositionLimit, float)
    bad = ~np.isfinite(low) | ~np.isfinite(high) | (low >= high)  # a URDF without limits gives 0, 0 or huge ones
    return np.where(bad, -np.inf, low), np.where(bad, np.inf, high)


def _stopped(q0, s, d, low, high) -> np.ndarray:
    """q0 + s d with each joint stopped at the limit it moves toward (one that starts beyond it
    stays where it starts)."""
    q = q0 + s * d
    return np.where(d > 0, np.minimum(q, np.maximum(high, q0)), np.maximum(q, np.minimum(low, q0)))


def _first_touch(hand, obj, finger, q0, d, s_max, steps, radius, tol, limits):
    """(s, link, surface point, outward normal) of the finger's first touch, or None; a joint at
    its limit (``limits``: low, high) stops there while the others go on."""
    def at(s):
        q = q0.copy()
        q[finger.joints] = _stopped(q0, s, d, *limits)[finger.joints]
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
