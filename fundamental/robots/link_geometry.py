"""A hand's links as convex pieces with one distance interface, for closing (docs/theory/quality.md):
a URDF hand's own collision geometry (pinocchio's ``GeometryModel``, coal's shapes), or the
capsules of a chain of screws (the segments between its link points, with a radius), with an
optional palm (``Palm``: a box fixed in the palm frame; a URDF hand's palm is its own geometry).

The interface (``LinkGeometry``): ``place(q)`` puts every piece at posture q; ``distance(k, target)``
is piece k's signed distance to the object, the nearest points on both and coal's normal (from
the piece towards the object); ``speeds(d, moving)`` bounds the speed of any point of piece k
per unit of the closing parameter s, when q moves by d on the joints ``moving`` (``speeds``:
every piece's).

The bound: a revolute joint j moves a point p at |d_j| |p - o_j| per unit s at most, o_j on its
axis. Along the chain from j out to the piece's body n, |p - o_j| <= sum_m |o_{m+1} - o_m| +
|c - o_n| + R (c, R: the centre and radius of a ball about the piece), and each term is the
same at every posture: o_{m+1} is fixed in body m, and a revolute joint does not move the points
of its axis. A prismatic joint m lets o_{m+1} slide by at most |q_m - q_{m,ref}|, added to the
levers inside it, and moves the piece at |d_m| itself. Conservative advancement steps s by the
distance over that bound, which cannot pass through the object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

#: the kinds of contact a piece makes: the distal end of a finger, a link along it, the palm
KINDS = ("fingertip", "phalanx", "palm")


@dataclass
class Piece:
    """A convex piece of a link: its name, its finger (None: the palm, which the closing does not
    move), its link (0-based joint index on the finger), the URDF frame it is attached to, the
    joints that move it (indices in q, root out), whether each is revolute, each one's lever (see
    the module), and whether it ends its finger (``tip``)."""
    name: str
    finger: str | None
    link: int | None
    frame: str | None
    joints: np.ndarray
    revolute: np.ndarray
    levers: np.ndarray
    tip: bool


@dataclass
class Palm:
    """A chain hand's palm: a box of half extents ``half`` (m, its own axes) at the placement
    ``pose`` (4 x 4, palm frame). It never moves (no joint carries it), so, as a URDF palm, it is a
    contact only where the object touches it at the start; ``rest``: the closing first sets the
    object down on it (``robots.closing``: moved along the box's +z axis, its top face's normal,
    by its distance, so it rests on the top face); otherwise the object must be placed on it,
    within the closing's tolerance, to be held by it."""
    half: np.ndarray
    pose: np.ndarray
    rest: bool = True

    def __post_init__(self):
        from .. import checks

        self.half = checks.real_array(self.half, "palm half extents (m)", shape=(3,))
        for v in self.half:
            checks.real_scalar(v, "palm half extents (m)", low=0.0, high=checks.MAX_LENGTH, low_open=True)
        self.pose = checks.placement(self.pose, "palm pose")
        self.rest = checks.flag(self.rest, "palm rest")

    @property
    def up(self) -> np.ndarray:
        """The top face's outward normal (the box's +z axis, palm frame)."""
        return self.pose[:3, 2].copy()

    def coal(self):
        """(coal's Box, its Transform3s)."""
        import coal

        return coal.Box(*(2 * self.half)), coal.Transform3s(np.array(self.pose[:3, :3]), np.array(self.pose[:3, 3]))


@dataclass
class Proximity:
    """A piece and the object: signed distance (negative: overlap), nearest points on the piece
    and on the object, and coal's unit normal from the piece towards the object."""
    distance: float
    on_link: np.ndarray
    on_object: np.ndarray
    normal: np.ndarray


class LinkGeometry:
    """The distance interface (see the module); subclasses place their pieces."""

    pieces: list

    def speeds(self, d: np.ndarray, moving: np.ndarray) -> np.ndarray:
        """Per piece, a bound on the speed of any of its points per unit s (see the module)."""
        if getattr(self, "_gains", None) is None:  # one row per piece: its levers (1 for a prismatic joint)
            self._gains = np.zeros((len(self.pieces), len(d)))
            for k, piece in enumerate(self.pieces):
                self._gains[k, piece.joints] = np.where(piece.revolute, piece.levers, 1.0)
        return self._gains @ np.where(moving, np.abs(d), 0.0)

    def distance(self, k: int, target) -> Proximity:
        """Piece k (placed by ``place``) and ``target``, the object's coal shape and placement."""
        import coal

        shape, placement = self._shape(k)
        result = coal.DistanceResult()
        d = coal.distance(shape, placement, target[0], target[1], self._request, result)
        return Proximity(float(d), np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2()),
                         np.array(result.normal))

    def kind(self, k: int, near: Proximity) -> str:
        """The kind of a contact piece k makes at ``near`` (``KINDS``)."""
        piece = self.pieces[k]
        return "palm" if piece.finger is None else "fingertip" if piece.tip else "phalanx"


def _request():
    import coal

    return coal.DistanceRequest()


def _lever_sums(origins: np.ndarray, slack: np.ndarray, reach: float) -> np.ndarray:
    """Per joint j of a chain (origins o_j root out, slack added to the link after each joint),
    sum_{m >= j} (|o_{m+1} - o_m| + slack_{m+1}) + reach: the invariant bound of the module."""
    gaps = np.linalg.norm(np.diff(origins, axis=0), axis=1) + slack[1:] if len(origins) > 1 else np.zeros(0)
    tail = np.concatenate([np.cumsum(gaps[::-1])[::-1], [0.0]])
    return tail + reach


class UrdfGeometry(LinkGeometry):
    """A URDF hand's collision geometry (every piece of its ``<collision>`` elements)."""

    def __init__(self, hand, fingers, q0, d, s_max):
        pin = hand.pin
        self.hand, self.pin = hand, pin
        self.model = hand.model
        self.geom = _collision_model(hand)
        if not self.geom.ngeoms:
            raise ModelError("closing on the links: this URDF has no <collision> geometry; give its links collision "
                             "shapes, or close on the fingertips (contacts='tips')")
        self.data = self.model.createData()
        self.gdata = self.geom.createData()
        self._request = _request()
        self.pieces = self._pieces(fingers, q0, d, s_max)

    def _pieces(self, fingers, q0, d, s_max) -> list:
        model = self.model
        self.place(q0)
        on_finger = {}
        for f in fingers:
            tip = model.frames[self.hand.frame_id(f.tip_frame)]
            for k, j in enumerate(j for j in model.supports[tip.parentJoint] if j > 0):
                on_finger.setdefault(j, (f, k))
        tip_frames = {self.hand.frame_id(f.tip_frame) for f in fingers}
        has_tip_shape = {g.parentFrame for g in self.geom.geometryObjects} & tip_frames
        pieces = []
        for i, g in enumerate(self.geom.geometryObjects):
            chain = [j for j in model.supports[g.parentJoint] if j > 0]
            idx = np.array([model.joints[j].idx_v for j in chain], dtype=int)
            revolute = np.array(["Prismatic" not in model.joints[j].shortname()
                                 and not model.joints[j].shortname().startswith("JointModelP") for j in chain], bool)
            f, link = on_finger.get(g.parentJoint, (None, None))
            tip = f is not None and (g.parentFrame in tip_frames or (
                not (has_tip_shape & {self.hand.frame_id(f.tip_frame)})
                and g.parentJoint == model.frames[self.hand.frame_id(f.tip_frame)].parentJoint))
            g.geometry.computeLocalAABB()
            centre = self.gdata.oMg[i].act(np.array(g.geometry.aabb_center))
            origins = np.array([self.data.oMi[j].translation for j in chain]).reshape(-1, 3)
            slack = np.where(revolute, 0.0, np.abs(q0[idx]) + s_max * np.abs(d[idx]))
            reach = (float(np.linalg.norm(centre - origins[-1])) if len(chain) else 0.0) + float(g.geometry.aabb_radius)
            pieces.append(Piece(g.name, None if f is None else f.name, link, model.frames[g.parentFrame].name, idx,
                                revolute, _lever_sums(origins, slack, reach), tip))
        return pieces

    def place(self, q):
        """Every piece at posture q (pinocchio's kinematics, then the geometry placements)."""
        self.pin.forwardKinematics(self.model, self.data, q)
        self.pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)

    def _shape(self, k):
        return self.geom.geometryObjects[k].geometry, self.gdata.oMg[k]


def _collision_model(hand):
    """The hand's collision GeometryModel, read once per loaded URDF (``at`` copies share it)."""
    cached = getattr(hand, "_collision", None)
    if cached is not None:
        return cached
    pin = hand.pin
    try:
        if hand.xml is not None:
            geom = pin.buildGeomFromUrdfString(hand.model, hand.xml, pin.COLLISION)
        else:
            dirs = [str(p) for p in hand.path.parents][:4]  # package:// roots: the URDF's folders upwards
            geom = pin.buildGeomFromUrdf(hand.model, str(hand.path), pin.COLLISION, package_dirs=dirs)
    except Exception as e:  # pinocchio raises plain ValueError/RuntimeError (a mesh it cannot find)
        raise ModelError(f"closing on the links: the URDF's collision geometry does not load: {e}") from None
    hand._collision = geom
    return geom


class CapsuleGeometry(LinkGeometry):
    """A chain-of-screws hand's links as capsules: link k of a finger is the segment from its
    k-th link point to the next, of ``radius``."""

    def __init__(self, hand, fingers, radius, q0, d, s_max, palm: Palm | None = None):
        import coal

        self.hand, self.radius, self._request = hand, radius, _request()
        self._coal = coal
        self.pieces, self._ends = [], []
        for chain, f in zip(hand.chains, fingers, strict=True):
            self.pieces += self._chain_pieces(chain, f, q0, d, s_max)
        self.palm = palm
        if palm is not None:  # the last piece: no joint moves it (its speed bound is 0)
            self._palm_shape = palm.coal()
            none = np.zeros(0, dtype=int)
            self.pieces.append(Piece("palm", None, None, None, none, np.zeros(0, bool), np.zeros(0), False))
        self.place(q0)

    def _chain_pieces(self, chain, f, q0, d, s_max) -> list:
        axes = np.array([np.append(j.point, 0.0)[:3] if len(j.point) == 2 else j.point for j in chain.joints], float)
        pts = np.asarray(chain.points, float)
        revolute = np.array([j.kind == "revolute" for j in chain.joints], bool)
        slack = np.where(revolute, 0.0, np.abs(q0[f.joints]) + s_max * np.abs(d[f.joints]))
        out = []
        for k in range(len(chain.joints)):
            if np.linalg.norm(pts[k + 1] - pts[k]) < 1e-12:
                continue  # two joints at one point (an abduction and a flexion): no link between them
            # the segment's far end is in body k, its near end in body k - 1: each point's bound, the larger
            far = _lever_sums(axes[:k + 1], slack[:k + 1], float(np.linalg.norm(pts[k + 1] - axes[k])))
            near = np.append(_lever_sums(axes[:k], slack[:k], float(np.linalg.norm(pts[k] - axes[k - 1]))), 0.0) \
                if k else np.zeros(1)
            out.append(Piece(f"{chain.name} link {k}", f.name, k, None, f.joints[:k + 1], revolute[:k + 1],
                             np.maximum(far, near), k == len(chain.joints) - 1))
        return out

    def place(self, q):
        """Every capsule's ends at posture q (the chain's screws, as ``hands.Chain`` moves its points)."""
        ends = {}
        for chain in self.hand.chains:
            g, pts = np.eye(4), []
            off = self.hand.offset[chain.name]
            for i, (joint, p) in enumerate(zip(chain.joints, chain.points[:-1], strict=True)):
                pts.append((g @ np.append(p, 1.0))[:3])
                g = g @ _unit_screw_exp(joint.screw(self.hand.planar), q[off + i])
            pts.append((g @ np.append(chain.points[-1], 1.0))[:3])
            ends[chain.name] = pts
        self._ends = [(ends[p.finger][p.link], ends[p.finger][p.link + 1]) for p in self.pieces
                      if p.finger is not None]

    def _shape(self, k):
        if self.pieces[k].finger is None:
            return self._palm_shape
        a, b = self._ends[k]
        axis = b - a
        length = float(np.linalg.norm(axis))
        return self._coal.Capsule(self.radius, length), self._coal.Transform3s(_z_to(axis / length), (a + b) / 2)

    def kind(self, k: int, near: Proximity) -> str:
        """A capsule's contact is its finger's tip when it is the last link's, at its distal end cap."""
        piece = self.pieces[k]
        if piece.finger is None:
            return "palm"
        if not piece.tip:
            return "phalanx"
        a, b = self._ends[k]
        axis_point = near.on_link - self.radius * near.normal  # the capsule's axis, below its surface point
        t = (axis_point - a) @ (b - a) / ((b - a) @ (b - a))
        return "fingertip" if t > 1 - 1e-6 else "phalanx"


def _unit_screw_exp(xi, theta: float) -> np.ndarray:
    """exp(hat(xi) theta) in closed form for a unit screw xi = (v, w): Rodrigues' rotation and
    (I - R)(w x v) + w w^T v theta for |w| = 1, a translation v theta for w = 0 (a matrix
    exponential per joint and step was most of a chain's closing time)."""
    v, w = np.asarray(xi[:3], float), np.asarray(xi[3:], float)
    g = np.eye(4)
    if not np.any(w):
        g[:3, 3] = v * theta
        return g
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    R = np.eye(3) + np.sin(theta) * W + (1 - np.cos(theta)) * W @ W
    g[:3, :3] = R
    g[:3, 3] = (np.eye(3) - R) @ np.cross(w, v) + w * (w @ v) * theta
    return g


def _z_to(u: np.ndarray) -> np.ndarray:
    """A rotation taking z to the unit vector u (coal's capsule lies along its z axis)."""
    from . import kinematics as K

    return K.frame_with_z(u)


def for_hand(hand, fingers, radius, q0, d, s_max, palm: Palm | None = None) -> LinkGeometry:
    """The pieces of ``hand``: its URDF collision geometry, or capsules of ``radius`` on a chain
    (and its ``palm``, if given)."""
    from .hands import ChainSet

    if isinstance(hand, ChainSet):
        return CapsuleGeometry(hand, fingers, radius, q0, d, s_max, palm)
    return UrdfGeometry(hand, fingers, q0, d, s_max)
