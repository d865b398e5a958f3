"""Describing a grasp: serial chains rooted at the palm, contacts on their links against an
object, contact models and stiffnesses, joint stiffness, synergies and the preload; and the
numeric parameters of the FGE they define (``Grasp.parameters``).

Everything is given at the reference configuration, in the palm frame {a}: joint screws, the
pose of each contact frame (where hand and object contact frames coincide) and the object
frame. Planar grasps live in the x-y plane: points are (x, y), frames are angles, joints turn
about z.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .. import checks, models
from ..core.params import stiffness_matrix
from ..core.tolerance import numeric_rank
from ..errors import ModelError, ParameterError
from . import kinematics as K
from .contact_models import contact_model, selection


def rot_z(angle: float) -> np.ndarray:
    """The rotation by ``angle`` about z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _point(p, planar: bool, what: str) -> np.ndarray:
    """A point or direction: (x, y, z), or (x, y) in the plane; finite reals only."""
    q = checks.real_array(p, what, ndim=1)
    if planar and q.size == 2:
        return np.array([q[0], q[1], 0.0])
    if q.size != 3 or np.abs(q).max() > checks.MAX_LENGTH:
        raise ParameterError(f"{what}: expected {'(x, y) or ' if planar else ''}(x, y, z), each at most "
                             f"{checks.MAX_LENGTH:g} in magnitude, got {q.tolist()}")
    return q


def _direction(axis, planar: bool, what: str) -> np.ndarray:
    """A joint axis: a finite, non-zero direction."""
    w = _point(axis, planar, what)
    if not np.linalg.norm(w) > 0:
        raise ParameterError(f"{what}: a direction cannot be zero")
    return w


def frame_rotation(R, planar: bool, what: str) -> np.ndarray:
    """A contact or object frame as a rotation: None (identity), an angle about z, or a 3 x 3
    rotation matrix (checked orthonormal with det 1; ParameterError naming ``what`` otherwise)."""
    if R is None:
        return np.eye(3)
    if not isinstance(R, (list, tuple, np.ndarray)):  # an angle: a real number (True or "3" are not)
        return rot_z(checks.real_scalar(R, what))
    R = checks.real_array(R, what)
    if R.ndim == 0:
        return rot_z(float(R))
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ParameterError(f"{what}: a frame is a rotation matrix (3 x 3, orthonormal, det 1) or an angle")
    return R


@dataclass
class Joint:
    """A joint of a chain of screws: revolute about ``axis`` through ``point``, or prismatic along
    ``axis`` (palm frame, reference configuration)."""
    kind: str  # revolute | prismatic
    axis: tuple = (0.0, 0.0, 1.0)
    point: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in ("revolute", "prismatic"):
            raise ModelError(f"joint kind {self.kind!r} is not revolute or prismatic")
        # (x, y) in the plane: the hand's planar flag decides, when a screw is asked
        self.axis = tuple(_direction(self.axis, True, "joint axis")[:len(np.ravel(self.axis))])
        self.point = tuple(_point(self.point, True, "joint point")[:len(np.ravel(self.point))])

    def screw(self, planar: bool) -> np.ndarray:
        """The joint's unit twist in the palm frame."""
        if self.kind == "revolute":
            return K.revolute(_direction(self.axis, False, "joint axis"), _point(self.point, planar, "joint point"))
        return K.prismatic(_direction(self.axis, planar, "joint axis"))


def revolute(point, axis=(0.0, 0.0, 1.0)) -> Joint:
    """A revolute joint through ``point`` about ``axis`` (z by default: planar hands)."""
    return Joint("revolute", axis, point)


def prismatic(axis) -> Joint:
    """A prismatic joint along ``axis``."""
    return Joint("prismatic", axis)


@dataclass
class Chain:
    """A serial chain rooted at the palm (or, with ``parent``, on a link of another chain: a
    tree); ``q_ref`` is the reference configuration."""

    name: str
    joints: list
    q_ref: tuple = None
    parent: tuple = None  # (chain name, link index) the chain is rooted on; None: the palm
    points: tuple = None  # at q = 0, palm frame: each joint's origin, then the tip (drawing, contact detection)

    def __post_init__(self):
        self.name = checks.text(self.name, "chain name")
        if not isinstance(self.joints, (list, tuple)) or not all(isinstance(j, Joint) for j in self.joints):
            raise ParameterError(f"joints of chain {self.name}: expected a list of Joints, got {self.joints!r}")
        self.joints = list(self.joints)
        n = len(self.joints)
        q = np.zeros(n) if self.q_ref is None else checks.real_array(self.q_ref, f"q_ref of chain {self.name}", finite=False)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise ParameterError(f"q_ref of chain {self.name}: q_ref needs {n} finite values, got {np.ravel(q).tolist()}")
        self.q_ref = q
        if self.parent is not None:
            if not isinstance(self.parent, (list, tuple)) or len(self.parent) != 2:
                raise ParameterError(f"parent of chain {self.name}: expected (chain name, link index), got {self.parent!r}")
            self.parent = (checks.text(self.parent[0], f"parent of chain {self.name}"),
                           checks.count(self.parent[1], f"parent of chain {self.name}: link index", least=0))
        if self.points is not None:
            pts = checks.real_array(self.points, f"points of chain {self.name}", shape=(n + 1, 3))
            self.points = tuple(map(tuple, pts))


@dataclass
class GraspContact:
    """A contact of link ``link`` (0-based joint index) of chain ``chain`` with the object.

    ``position`` and ``frame`` place the contact frame in the palm frame at the reference;
    the contact transmits the components of ``model`` with stiffness ``stiffness`` (a number
    or a c_i x c_i SPD matrix); ``preload`` is the force the hand exerts there (c_i values,
    in the contact frame).
    """

    chain: str
    link: int = None  # joint index on a chain of screws; unused for URDF frames
    position: tuple = None  # palm frame, at the reference; None: the URDF frame origin
    frame: object = None
    model: str = "hard_finger"
    stiffness: object = 1.0
    preload: tuple = None

    def __post_init__(self):
        # a contact on a URDF hand names a frame: the hand checks it (with the known frames)
        checks.text(self.chain, "contact chain")
        if self.link is not None:
            self.link = checks.count(self.link, f"link of contact on {self.chain}", least=0)
        if self.position is not None:
            self.position = tuple(checks.real_array(self.position, f"position of contact on {self.chain}", ndim=1))
        if self.preload is not None:
            self.preload = tuple(checks.real_array(self.preload, f"preload of contact on {self.chain}", ndim=1,
                                              finite=False))
        frame_rotation(self.frame, False, f"contact frame of {self.chain}")  # a rotation or an angle, or None
        contact_model(self.model)  # the grasp checks that it exists in its plane
        k = checks.real_array(self.stiffness, f"stiffness of contact on {self.chain}", ndim=(0, 1, 2))
        if np.abs(k).max(initial=0.0) > checks.MAX_MAGNITUDE or (k.ndim == 0 and not k > 0):
            raise ParameterError(f"stiffness of contact on {self.chain}: expected a positive number, a diagonal or an "
                                 f"SPD matrix of entries at most {checks.MAX_MAGNITUDE:g}, got {self.stiffness!r:.60}")


PALM = "palm"  # the chain name of a contact on the palm itself (no joint moves it)
LOADS = ("object", "world")


class ChainSet:
    """Serial chains given by screws: the kinematics a Grasp asks of a hand."""

    def __init__(self, chains: list, planar: bool):
        if not isinstance(chains, (list, tuple)) or not all(isinstance(c, Chain) for c in chains):
            raise ParameterError(f"chains: expected a list of Chains, got {chains!r}"[:200])
        chains = list(chains)
        planar = checks.flag(planar, "planar")
        names = [c.name for c in chains]
        if len(set(names)) != len(names):
            raise ModelError(f"chain names repeat: {names}")
        self.chains, self.planar = chains, planar
        for c in chains:
            if c.parent is not None:
                parent = next((d for d in chains if d.name == c.parent[0]), None)
                if parent is None or not 0 <= c.parent[1] < len(parent.joints):
                    raise ModelError(f"chain {c.name}: parent {c.parent} is not a link of a chain in {names}")
        self.offset, at = {}, 0
        for c in chains:
            self.offset[c.name] = at
            at += len(c.joints)
        self.n_q = at

    @property
    def q_ref(self) -> np.ndarray:
        """The chains' reference configurations, stacked."""
        return np.concatenate([c.q_ref for c in self.chains]) if self.chains else np.zeros(0)

    def validate(self, i: int, ct: GraspContact):
        """Check that contact ``i`` sits on an existing link with a position (ModelError / ParameterError)."""
        if ct.chain == PALM:
            if ct.position is None:
                raise ParameterError(f"contact {i}: a position is required on the palm")
            return
        if ct.chain not in self.offset:
            raise ModelError(f"contact {i}: no chain named {ct.chain!r}; chains are {list(self.offset)}")
        n = len(next(c for c in self.chains if c.name == ct.chain).joints)
        if ct.link is None or not 0 <= ct.link < n:
            raise ModelError(f"contact {i}: chain {ct.chain} has links 0..{n - 1}, got link {ct.link}")
        if ct.position is None:
            raise ParameterError(f"contact {i}: a position is required on a chain of screws")

    def support(self, q, ct: GraspContact) -> tuple[np.ndarray, np.ndarray]:
        """Joint indices from the palm to the contact's link, and their spatial columns."""
        idx, screws = self.path(ct)
        cols, _ = K.spatial_jacobian(screws, np.asarray(q)[idx])
        return idx, cols

    def _path(self, name: str, link: int, seen=()) -> tuple[np.ndarray, list]:
        """Joint indices and screws from the palm to ``link`` of chain ``name`` (through parents)."""
        if name in seen:
            raise ModelError(f"chains {list(seen)} form a cycle through their parents")
        chain = next(c for c in self.chains if c.name == name)
        o = self.offset[name]
        idx, screws = np.arange(o, o + link + 1), [j.screw(self.planar) for j in chain.joints[:link + 1]]
        if chain.parent is None:
            return idx, screws
        p_idx, p_screws = self._path(chain.parent[0], chain.parent[1], seen + (name,))
        return np.concatenate([p_idx, idx]), p_screws + screws

    def position(self, ct: GraspContact):
        """The contact point (given: chains of screws carry no frame geometry of their own)."""
        return ct.position

    def path(self, ct: GraspContact) -> tuple[np.ndarray, list]:
        """Joint indices and screws from the palm to the contact's link (none on the palm)."""
        return (np.zeros(0, dtype=int), []) if ct.chain == PALM else self._path(ct.chain, ct.link)

    def link_pose(self, ct: GraspContact, q) -> np.ndarray:
        """exp(xi_1 q_1) ... exp(xi_k q_k): the motion of the contact's link from q = 0 to q."""
        idx, screws = self.path(ct)
        return K.spatial_jacobian(screws, np.asarray(q, dtype=float)[idx])[1]

    def at(self, q) -> "ChainSet":
        """The same chains with reference configuration ``q``."""
        import dataclasses

        q = checks.real_array(q, "q", shape=(self.n_q,))
        return ChainSet([dataclasses.replace(c, q_ref=q[self.offset[c.name]:self.offset[c.name] + len(c.joints)])
                         for c in self.chains], self.planar)


@dataclass
class Grasp:
    """A grasp: a hand (chains of screws, or a URDF hand), its contacts with the object, the
    object pose, and the joint, synergy and contact stiffnesses; ``parameters()`` gives the
    numbers of the FGE that ``system()`` builds.

    Example:
        >>> import fundamental as F
        >>> g = F.examples.load("precision-grasp")
        >>> g.system().title
        'FGE [elastic] elastic joints, with preload, planar'
    """
    chains: list
    contacts: list
    object_position: tuple = (0.0, 0.0, 0.0)
    object_frame: object = None
    planar: bool = False
    joint_stiffness: object = None  # number, vector or matrix; None: rigid joints
    synergies: object = None  # n_q x n_s
    synergy_stiffness: object = None  # number, vector or matrix; None: hard synergies
    synergy_derivative: object = None  # n_s x n_q x n_s: dS/dsigma_j, for a configuration-dependent S
    tendon_routing: object = None  # R (n_s x n_q): adaptive synergies, with joint springs E
    joint_springs: object = None  # E: number, vector or matrix
    name: str = "grasp"
    hand: object = field(default=None, repr=False)  # kinematics: ChainSet (from chains) or a URDF hand
    load: str = "object"  # the reference load -G f_0 turns with the object ("object") or is fixed ("world")
    variable_stiffness: object = None  # a vsa.VariableStiffness: K_q(p), K_sigma(p)

    def __post_init__(self):
        self.name = checks.text(self.name, "name")
        self.planar = checks.flag(self.planar, "planar")
        if not isinstance(self.contacts, (list, tuple)) or not all(isinstance(c, GraspContact) for c in self.contacts):
            raise ParameterError(f"contacts: expected a list of GraspContacts, got {self.contacts!r}"[:200])
        self.contacts = list(self.contacts)
        if self.hand is None:
            self.hand = ChainSet(self.chains or [], self.planar)
        elif not hasattr(self.hand, "support"):
            raise ParameterError(f"hand: expected a ChainSet or a UrdfHand, got {type(self.hand).__name__}")
        self.n_q = self.hand.n_q
        for i, ct in enumerate(self.contacts):
            self.hand.validate(i, ct)
        self.B = [selection(ct.model, self.planar) for ct in self.contacts]
        self.n_c = sum(b.shape[1] for b in self.B)
        self.object_pose()  # the object's position and frame, checked now
        if self.synergies is not None:
            S = checks.real_array(self.synergies, "synergies (the synergy matrix S)", ndim=(0, 1, 2, 3))
            if S.ndim != 2 or S.shape[0] != self.n_q or S.shape[1] < 1:
                raise ParameterError(f"synergies (the synergy matrix S): expected shape ({self.n_q}, n_s), got {S.shape}")
            self.synergies = S
        if self.tendon_routing is not None:
            self.tendon_routing = self._routing()
        for what in ("synergy_stiffness", "synergy_derivative"):
            if getattr(self, what) is not None and self.synergies is None:
                raise ModelError(f"{what}: given without a synergy matrix (synergies)")
        if self.synergy_derivative is not None:
            self._synergy_derivative()
        if not isinstance(self.load, str) or self.load not in LOADS:
            raise ModelError(f"{self.name}: load {self.load!r} is not one of {LOADS} (the frame the reference load "
                             f"is fixed in)")
        self._check_stiffness()
        if self.variable_stiffness is not None:
            if not hasattr(self.variable_stiffness, "bind"):
                raise ParameterError(f"variable_stiffness: expected a robots.vsa.VariableStiffness, got "
                                     f"{type(self.variable_stiffness).__name__}")
            if self.joint_stiffness is None and self.synergy_stiffness is None:
                raise ModelError(f"{self.name}: a variable stiffness needs elastic joints or elastic synergies")
            n_s = np.asarray(self.synergies).shape[1] if self.synergy_stiffness is not None else None
            self.variable_stiffness = self.variable_stiffness.bind(self.n_q, n_s, self.name)

    def _check_stiffness(self):
        """Every stiffness is validated when the grasp is built, not when its numbers are asked."""
        for i, (ct, B) in enumerate(zip(self.contacts, self.B, strict=True)):
            self._stiffness(ct.stiffness, B.shape[1], f"contact {i} stiffness")
        if self.joint_stiffness is not None:
            self._stiffness(self.joint_stiffness, self.n_q, "joint_stiffness")
        if self.joint_springs is not None:
            self._stiffness(self.joint_springs, self.n_q, "joint_springs (E)")
        if self.synergy_stiffness is not None:
            self._stiffness(self.synergy_stiffness, np.asarray(self.synergies).shape[1], "synergy_stiffness")

    # -- model ------------------------------------------------------------------------
    @property
    def levels(self) -> list:
        """The actuation levels this grasp's description implies (``models.grasp``)."""
        if self.tendon_routing is not None:
            return ["adaptive_synergy"]
        out = []
        if self.joint_stiffness is not None:
            out.append("elastic_joints")
        if self.synergies is not None:
            out.append("synergy")
            if self.synergy_stiffness is not None:
                out.append("elastic_synergy")
        if self.variable_stiffness is not None:
            out.append("variable_stiffness")
        return out

    @property
    def has_preload(self) -> bool:
        """Whether any contact carries a preload force."""
        return any(ct.preload is not None for ct in self.contacts)

    def system(self, preload: bool | None = None):
        """The symbolic FGE this grasp instantiates."""
        preload = self.has_preload if preload is None else preload
        return models.grasp(self.levels, preload=preload, n_w=3 if self.planar else 6,
                            world_load=self.load == "world")

    # -- kinematics -------------------------------------------------------------------
    @property
    def q_ref(self) -> np.ndarray:
        """The hand's reference configuration."""
        return self.hand.q_ref

    def object_pose(self, u=None) -> np.ndarray:
        """g_{a o}: the object frame in the palm frame, moved by the body twist ``u`` when given."""
        g = K.pose(frame_rotation(self.object_frame, self.planar, "object_frame"),
                   _point(self.object_position, self.planar, "object_position"))
        if u is not None:
            g = g @ K.exp_twist(self._twist(u))
        return g

    def _twist(self, u) -> np.ndarray:
        u = checks.real_array(u, "u", shape=(3 if self.planar else 6,))
        return K.PLANAR @ u if self.planar else u

    def _object_contact_frames(self, u=None) -> list:
        """g_{a c_o,i}: at the reference the given contact frames; they move with the object."""
        g_ao0 = self.object_pose()
        g_ao = self.object_pose(u)
        out = []
        for ct in self.contacts:
            g_ac0 = K.pose(frame_rotation(ct.frame, self.planar, "contact frame"),
                           _point(self.hand.position(ct), self.planar, "contact position"))
            out.append(g_ao @ K.inverse(g_ao0) @ g_ac0)
        return out

    def _link_jacobian(self, q, ct: GraspContact) -> np.ndarray:
        """Spatial Jacobian (6 x n_q) of the link a contact sits on."""
        Js = np.zeros((6, self.n_q))
        idx, cols = self.hand.support(q, ct)
        Js[:, idx] = cols
        return Js

    def squeeze(self, squeeze: float = 1.0):
        """Set the preload to the internal force (G f = 0) nearest to ``squeeze`` along each
        contact frame's normal axis (z; y in the plane)."""
        squeeze = checks.real_scalar(squeeze, "squeeze", low=-checks.MAX_LENGTH, high=checks.MAX_LENGTH)
        G = self.grasp_matrix()
        axis = 1 if self.planar else 2
        target = np.concatenate([squeeze * (np.argmax(B, axis=0) == axis) for B in self.B])
        internal = target - np.linalg.pinv(G) @ (G @ target)
        at = 0
        for ct, B in zip(self.contacts, self.B, strict=True):
            ct.preload = tuple(internal[at:at + B.shape[1]])
            at += B.shape[1]

    def inward_normals(self) -> list:
        """Per contact: the inward surface normal in its contact frame's coordinates (3-vector):
        towards the centre of a circle or sphere object (``object_shape``), else the frame's normal
        axis (z; y in the plane: ``contact_models``)."""
        shape = getattr(self, "object_shape", None)
        centre = self.object_pose()[:3, 3]
        out = []
        for frame in self._object_contact_frames():
            n = frame[:3, :3].T @ (centre - frame[:3, 3]) if shape and shape[0] in ("circle", "sphere") else \
                np.eye(3)[1 if self.planar else 2]
            out.append(n / np.linalg.norm(n))
        return out

    def jacobian(self, q=None, u=None) -> np.ndarray:
        """J(q, u) = B^T Ad_{g_{c_o a}(u)} J^s(q), stacked over the contacts (n_c x n_q)."""
        q = self.q_ref if q is None else checks.real_array(q, "q", shape=(self.n_q,))
        frames = self._object_contact_frames(u)
        return np.vstack([B.T @ K.adjoint(K.inverse(g)) @ self._link_jacobian(q, ct)
                          for B, g, ct in zip(self.B, frames, self.contacts, strict=True)])

    def grasp_matrix(self) -> np.ndarray:
        """G (n_w x n_c): contact forces in the contact frames to the object wrench."""
        g_ao = self.object_pose()
        blocks = []
        for B, g in zip(self.B, self._object_contact_frames(), strict=True):
            g_co = K.inverse(g) @ g_ao  # object frame seen from the contact frame
            Gi = K.adjoint(g_co).T @ B
            blocks.append(K.PLANAR.T @ Gi if self.planar else Gi)
        return np.hstack(blocks)

    def preload_forces(self) -> np.ndarray:
        """The reference contact forces f_0 (hand on object, contact frames), stacked; zeros where none."""
        parts = []
        for i, (ct, B) in enumerate(zip(self.contacts, self.B, strict=True)):
            f = np.zeros(B.shape[1]) if ct.preload is None else \
                checks.real_array(ct.preload, f"contact {i}: preload", ndim=1, finite=False)
            if f.shape != (B.shape[1],) or not np.all(np.isfinite(f)):
                raise ParameterError(f"contact {i}: preload needs {B.shape[1]} finite values ({ct.model}), "
                                     f"got {np.ravel(ct.preload).tolist()}")
            parts.append(f)
        return np.concatenate(parts) if parts else np.zeros(0)

    def preload_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """Q = d(J^T f)/dq and U = d(J^T f)/du at fixed preload f, from the screws (no
        finite differences): d xi'_k/dq_j = [xi'_j, xi'_k], and the contact wrench moving with
        the object contact frame, dW = -Ad^T_{g_{c a}} Z(B f) Ad_{g_{c o}} u."""
        f = self.preload_forces()
        g_ao = self.object_pose()
        Q = np.zeros((self.n_q, self.n_q))
        U = np.zeros((self.n_q, 6))
        at = 0
        for B, g_ac, ct in zip(self.B, self._object_contact_frames(), self.contacts, strict=True):
            w_c = B @ f[at:at + B.shape[1]]
            at += B.shape[1]
            g_ca = K.inverse(g_ac)
            W = K.adjoint(g_ca).T @ w_c  # the contact wrench as a wrench in the palm frame
            idx, cols = self.hand.support(self.q_ref, ct)  # from the palm out: ancestors first
            Q[np.ix_(idx, idx)] += K.jacobian_derivative_transpose(cols, W)
            Js = np.zeros((6, self.n_q))
            Js[:, idx] = cols
            U += -Js.T @ K.adjoint(g_ca).T @ K.coad(w_c) @ K.adjoint(g_ca @ g_ao)
        return Q, (U @ K.PLANAR if self.planar else U)

    # -- parameters -------------------------------------------------------------------
    def _routing(self) -> np.ndarray:
        R = checks.real_array(self.tendon_routing, "tendon_routing (R)", ndim=(0, 1, 2, 3))
        if R.ndim != 2 or R.shape[1] != self.n_q or R.shape[0] < 1:
            raise ParameterError(f"tendon_routing (R): expected shape (n_s, {self.n_q}), got {R.shape}")
        return R

    def _stiffness(self, value, n: int, what: str) -> np.ndarray:
        return stiffness_matrix(value, n, f"{self.name}: {what}")

    def parameters(self, preload: bool | None = None) -> dict:
        """The ``params`` dict of ``self.system()``: G, J, K_c and, per level, K_q, S, K_sigma,
        and with preload Q, U (and Sigma = 0: the synergy matrix is constant)."""
        preload = self.has_preload if preload is None else preload
        p = {"G": self.grasp_matrix(), "J": self.jacobian(),
             "K_c": scipy.linalg.block_diag(*[self._stiffness(ct.stiffness, B.shape[1], f"contact {i} stiffness")
                                             for i, (ct, B) in enumerate(zip(self.contacts, self.B, strict=True))])}
        if self.tendon_routing is not None:
            p["R"] = self._routing()  # checked again: a field may have been set since
            p["E"] = self._stiffness(self.joint_springs, self.n_q, "joint_springs (E)")
        if self.joint_stiffness is not None:
            p["K_q"] = self._stiffness(self.joint_stiffness, self.n_q, "joint_stiffness")
        if self.synergies is not None:
            S = self.synergies
            p["S"] = S
            if self.synergy_stiffness is not None:
                p["K_sigma"] = self._stiffness(self.synergy_stiffness, S.shape[1], "synergy_stiffness")
        if preload:
            p["Q"], p["U"] = self.preload_terms()
            if self.synergies is not None and self.tendon_routing is None:
                p["Sigma"] = self.synergy_preload_term(p["J"].T @ self.preload_forces())
            if self.load == "world":
                p["W"] = self.load_term(p["G"])
        if self.variable_stiffness is not None:
            p.update(self._stiffness_terms(p))
        self._warn_rank(p["G"], p["J"])
        return p

    def reference_load(self, G=None) -> np.ndarray:
        """w_0 = -G f_0: the external wrench the preload balances at the reference (object frame)."""
        return -(self.grasp_matrix() if G is None else G) @ self.preload_forces()

    def load_term(self, G=None) -> np.ndarray:
        """W = d(w_0)/du for a reference load fixed in the world and applied at the object frame's
        origin: seen from the object turned by theta it is exp(-hat(theta)) w_0, so the force and
        the moment gain hat(f_0) theta and hat(m_0) theta (none from the translation)."""
        w0 = self.reference_load(G)
        w = K.PLANAR @ w0 if self.planar else w0
        W = np.zeros((6, 6))
        W[:3, 3:], W[3:, 3:] = K.hat3(w[:3]), K.hat3(w[3:])
        return K.PLANAR.T @ W @ K.PLANAR if self.planar else W

    def _stiffness_terms(self, p: dict) -> dict:
        """P_q, P_sigma: the torque of a change in the stiffness inputs, at the reference
        deflections q_r - q = K_q^-1 tau_0 and sigma_r - sigma = K_sigma^-1 S^T tau_0."""
        tau0 = p["J"].T @ self.preload_forces()
        dq = np.linalg.solve(p["K_q"], tau0) if "K_q" in p else np.zeros(self.n_q)
        ds = np.linalg.solve(p["K_sigma"], p["S"].T @ tau0) if "K_sigma" in p else None
        terms = self.variable_stiffness.torque_terms(dq, ds)
        return {k: v for k, v in terms.items() if k != "P_q" or "K_q" in p}

    def synergy_preload_term(self, tau: np.ndarray) -> np.ndarray:
        """Sigma = d(S^T tau)/dsigma at fixed tau (the reference torques J^T f): column j is
        (dS/dsigma_j)^T tau; zero for a constant synergy matrix."""
        n_s = np.asarray(self.synergies).shape[1]
        if self.synergy_derivative is None:
            return np.zeros((n_s, n_s))
        dS = self._synergy_derivative()  # checked again: a field may have been set since
        return np.column_stack([dS[j].T @ tau for j in range(n_s)])

    def _synergy_derivative(self) -> np.ndarray:
        n_s = np.asarray(self.synergies).shape[1]
        dS = checks.real_array(self.synergy_derivative, "synergy_derivative", finite=False)
        if dS.shape != (n_s, self.n_q, n_s) or not np.all(np.isfinite(dS)):
            raise ParameterError(f"synergy_derivative: expected {n_s} finite matrices dS/dsigma_j of shape "
                                 f"({self.n_q}, {n_s}), i.e. an array ({n_s}, {self.n_q}, {n_s}); got {dS.shape}")
        return dS

    def _warn_rank(self, G, J):
        """A grasp whose G or J loses rank still has parameters, but the user should know
        which contacts are involved before a canonical form fails or degenerates."""
        import warnings

        if numeric_rank(G) < G.shape[0]:
            warnings.warn(f"{self.name}: G has rank {numeric_rank(G)} < {G.shape[0]}: the contacts "
                          f"{self._contact_labels()} cannot balance every external wrench", stacklevel=3)
        r, full = numeric_rank(J), min(J.shape)
        if r < full:
            # contacts whose own block is rank deficient are where the chain is singular
            involved = [lab for i, lab in enumerate(self._contact_labels())
                        if numeric_rank(J[self._rows(i)]) < min(J[self._rows(i)].shape)]
            warnings.warn(f"{self.name}: J has rank {r} < {full} (a singular hand configuration); contacts "
                          f"involved: {involved or self._contact_labels()}", stacklevel=3)

    def _rows(self, i: int) -> slice:
        at = sum(B.shape[1] for B in self.B[:i])
        return slice(at, at + self.B[i].shape[1])

    def _contact_labels(self) -> list:
        return [f"{i} ({ct.chain} link {ct.link})" for i, ct in enumerate(self.contacts)]
