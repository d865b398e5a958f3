"""Humanoids from URDF through pinocchio: the numeric parameters of the FLME (docs/theory/flme.md).

Conventions (pinocchio's free flyer, kept so that every number can be checked against it):

* the base displacement u is the free-flyer tangent (linear, angular) in the base frame; the
  joint displacement q is the rest of the tangent;
* contact forces f are what the robot exerts on the environment, expressed in the world
  (LOCAL_WORLD_ALIGNED: at the contact point, world axes); a point contact has 3 components, a
  soft finger 4 (force, then the moment about the normal), a surface contact 6 (force, then
  moment about the contact point);
* G_b is the transpose of the base columns of the contact Jacobian: G_b f is the wrench the
  contact forces exert on the base, in the base frame; J is the joint columns;
* with F(q) = J_c(q)^T f_0 + g(q) (contact forces held fixed in the world, g pinocchio's
  generalized gravity), [U_b Q_b; U Q] = dF/d(u, q) at the reference: the geometric and the
  gravity terms together, so that base equilibrium reads G_b f + Q_b q + U_b u = w_e and joint
  equilibrium J^T f + U u + Q q = tau;
* at the reference G_b f_0 = w_g + w_e0 (w_g = -g_base(q): the gravity wrench on the base) and
  tau_0 = J^T f_0 + g_joints(q).

The dF columns come from pinocchio's Jacobian time variation along each tangent direction
(dJ/dt is linear in the velocity), so no finite difference is used here; the tests check them
against finite differences on the configuration manifold.
"""

from __future__ import annotations

import dataclasses
import functools
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import checks
from ..analysis.forces import reference_forces
from ..analysis.forces.constraints import unit
from ..core.dense import numeric_canonical_form
from ..core.params import stiffness_matrix
from ..core.tolerance import TINY
from ..errors import ModelError, ParameterError
from ..models import humanoid
from .contact_models import ModelFields
from .kinematics import hat3
from .urdf import FrameLookup, example_robot_path

# Defaults, documented in the README: a stiff floor, position-controlled joints.
CONTACT_STIFFNESS = 1e6       # N/m per force component (and N m/rad per moment component)
JOINT_STIFFNESS = 5e3         # N m/rad per joint
MU = 0.5

HUMANOIDS = {
    "talos": dict(
        urdf="talos_data/robots/talos_reduced.urdf", srdf="talos_data/srdf/talos.srdf",
        posture="half_sitting",
        # sole frames and the sole's half length (x) and half width (y), from TALOS's foot
        feet=("left_sole_link", "right_sole_link"), foot=(0.10, 0.065),
        hands=("gripper_left_base_link", "gripper_right_base_link"),
        knees=("leg_left_4_link", "leg_right_4_link"), torso="torso_2_link"),
}


@dataclass(frozen=True)
class HumanoidContact(ModelFields):
    """A contact of the robot with the fixed environment.

    ``kind``: a contact model of ``robots.contact_models`` that transmits the whole force:
    "point" (= hard_finger, 3-D force), "soft_finger" (force and the moment about the normal:
    4-D) or "surface" (= complete, 6-D wrench). ``offset``: the contact point in
    the frame. ``normal``: the environment's surface normal, pointing into the robot, in the
    world. ``half_size``: the sole's half length and width (surface contacts: the CoP bounds).
    ``torsion``: soft-finger torsion coefficient (the moment about n at most torsion times the normal force, in magnitude).
    """
    frame: str
    kind: str = "point"
    offset: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    mu: float = MU
    stiffness: float = CONTACT_STIFFNESS
    f_min: float = 0.0
    f_max: float | None = None
    half_size: tuple | None = None
    torsion: float | None = None
    name: str = ""

    @functools.cached_property
    def selection(self) -> np.ndarray:
        """Rows of the 6-D (force, moment) wrench at the point that this contact transmits
        (cached: stances and optimizer loops ask for it often)."""
        moments = self.model.moments
        if moments == "none":
            return np.eye(3, 6)
        if moments == "normal":
            return np.vstack([np.eye(3, 6), np.concatenate([np.zeros(3), unit(self.normal)])])
        return np.eye(6)

    @property
    def label(self) -> str:
        """The name given, or the frame's."""
        return self.name or self.frame

    def __post_init__(self):
        # sequences as tuples, so that a contact given lists still hashes (contacts are checked once)
        for name in ("offset", "normal", "half_size"):
            v = getattr(self, name)
            if isinstance(v, (list, np.ndarray)):  # as given: a boolean stays one, for check() to refuse
                object.__setattr__(self, name, _tuples(v.tolist() if isinstance(v, np.ndarray) else v))
        # checked where it is made, by every path (feet, hands, knees, torso, contact_set, a
        # replace()): a contact with mu = -1 no longer waits for a stance to be refused
        self.check()

    def check(self):
        """Validate every field; raise ModelError / ParameterError naming the contact and field
        (construction calls it: a contact that exists is valid; the force optimizers call it again
        on what they are handed)."""
        where = f"contact {self.label!r}"
        allowed = ("point", "hard_finger", "soft_finger", "surface", "complete")
        if not isinstance(self.frame, str) or not isinstance(self.name, str) or not self.frame.strip():
            raise ParameterError(f"{where}: frame and name must be text (a frame is not empty), got {self.frame!r}, "
                                 f"{self.name!r}")
        if self.kind not in allowed:
            raise ModelError(f"{where}: kind must be one of {list(allowed)} (point = hard_finger, "
                             f"surface = complete: a contact on a humanoid transmits the whole force), "
                             f"got {self.kind!r}")
        if self.model.moments == "normal" and self.torsion is None:
            raise ParameterError(f"{where}: a soft finger needs a torsion coefficient (m), e.g. torsion=0.01")
        n = checks.real_array(self.normal, f"{where}: normal", finite=False)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
            raise ParameterError(f"{where}: normal must be a finite non-zero 3-vector, got {self.normal}")
        offset = checks.real_array(self.offset, f"{where}: offset", finite=False)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ParameterError(f"{where}: offset must be a finite 3-vector, got {self.offset}")
        mu, k, f_min = (_real(getattr(self, f), f"{where}: {f}") for f in ("mu", "stiffness", "f_min"))
        if not mu > 0:
            raise ParameterError(f"{where}: friction coefficient mu must be positive and finite, got {self.mu}")
        if not k > 0:
            raise ParameterError(f"{where}: stiffness must be positive and finite, got {self.stiffness}")
        if f_min < 0:
            raise ParameterError(f"{where}: f_min must be >= 0 and finite, got {self.f_min}")
        if self.f_max is not None and not _real(self.f_max, f"{where}: f_max", finite=False) >= f_min:
            raise ParameterError(f"{where}: f_min = {self.f_min} > f_max = {self.f_max} (or f_max is NaN)")
        if self.torsion is not None and not _real(self.torsion, f"{where}: torsion") > 0:
            raise ParameterError(f"{where}: torsion coefficient must be positive, got {self.torsion}")
        if self.half_size is not None:
            half = checks.real_array(self.half_size, f"{where}: half_size", finite=False)
            if half.shape != (2,) or not np.all(np.isfinite(half)) or not np.all(half > 0):
                raise ParameterError(f"{where}: half_size must be two positive lengths, got {self.half_size}")


def _tuples(v):
    """Nested lists as nested tuples, entries untouched (hashable, and nothing converted)."""
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


def _readable(path, what: str):
    """A URDF or SRDF path to read: a readable file (ModelError, as a file that does not parse)."""
    try:
        return checks.reading_file(path, what)
    except ParameterError as e:
        raise ModelError(f"{e} (the robot does not load)") from None


def _real(value, what: str, finite: bool = True) -> float:
    """A real number (not a boolean, text or array); finite unless ``finite`` is off."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise ParameterError(f"{what} must be a real number, got {value!r}")
    if finite and not np.isfinite(value):
        raise ParameterError(f"{what} must be finite, got {value!r}")
    if np.isfinite(value) and abs(value) > checks.MAX_MAGNITUDE:  # its products would overflow
        raise ParameterError(f"{what} must be at most {checks.MAX_MAGNITUDE:g} in magnitude, got {value!r}")
    return float(value)


def foot_corners(frame: str, half_size=(0.10, 0.065), **kw) -> list:
    """The four corners of a rectangular sole as point contacts."""
    a, b = half_size
    return [HumanoidContact(frame, "point", (sx * a, sy * b, 0.0), name=f"{frame}[{i}]", **kw)
            for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, -1), (-1, 1)))]


def _cross_rows(a, b) -> np.ndarray:
    """Row-wise cross products (np.cross costs ~50 us a call)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


class Humanoid(FrameLookup):
    """A floating-base robot from a URDF (free flyer) in a reference posture.

    ``robot``: a name in HUMANOIDS (its URDF and SRDF ship with example-robot-data), or ``urdf``
    (and optionally ``srdf``) paths. ``posture``: a full configuration (7 + n_q values, base
    position and quaternion x y z w first), a joint vector (n_q values, base at the SRDF's
    reference base pose), or the name of an SRDF reference configuration.
    """

    def __init__(self, robot: str | None = "talos", urdf=None, srdf=None, posture=None):
        import pinocchio as pin

        self.pin = pin
        self.info = {}
        if urdf is None:
            if srdf is not None:  # the robot's own SRDF is loaded: a given one would be ignored
                raise ModelError(f"srdf: given with robot={robot!r}, whose SRDF is the one loaded; pass urdf= too")
            if not isinstance(robot, str) or robot not in HUMANOIDS:
                raise ModelError(f"robot: unknown humanoid {robot!r}; known: {sorted(HUMANOIDS)} (or pass urdf=)")
            self.info = HUMANOIDS[robot]
            urdf, srdf = example_robot_path(self.info["urdf"]), example_robot_path(self.info["srdf"])
            posture = self.info["posture"] if posture is None else posture
        else:
            urdf = _readable(urdf, "urdf")
            srdf = None if srdf is None else _readable(srdf, "srdf")
        self.urdf_path = urdf
        self.name = robot if self.info else Path(str(urdf)).stem  # the robot's name (a generated evaluator's)
        try:
            self.model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            if srdf is not None:
                pin.loadReferenceConfigurations(self.model, str(srdf), False)
        except Exception as e:  # pinocchio raises plain RuntimeError/ValueError on a bad file
            raise ModelError(f"the URDF {urdf} does not load: {e}") from None
        self.n_q = self.model.nv - 6
        self.q = self._posture(posture)
        self.mass = pin.computeTotalMass(self.model)
        # a copy that carries one operational frame per distinct contact point, for stances
        self.work_model = self.model.copy()
        self.work_data = self.work_model.createData()
        self._contact_frames = {}
        self._valid = set()

    def validate(self, c: "HumanoidContact"):
        """Check a contact once: its fields, and that its frame exists on this robot."""
        if c not in self._valid:
            c.check()
            self.frame_id(c.frame)
            self._valid.add(c)

    def contact_frame(self, c: "HumanoidContact") -> int:
        """The operational frame at a contact's point (added once, shared by every stance)."""
        key = (c.frame, tuple(float(x) for x in c.offset))
        if key not in self._contact_frames:
            pin, model = self.pin, self.work_model
            fid = self.frame_id(c.frame)
            parent = model.frames[fid]
            placement = parent.placement * pin.SE3(np.eye(3), np.asarray(c.offset, dtype=float))
            name = f"fundamental_contact_{len(self._contact_frames)}"
            self._contact_frames[key] = model.addFrame(
                pin.Frame(name, parent.parentJoint, fid, placement, pin.FrameType.OP_FRAME))
            self.work_data = model.createData()  # data sized for the new frame
        return self._contact_frames[key]

    def forget_contact_frames(self, keep: int):
        """Drop the contact frames added after the first ``keep`` (a failed stance's), rebuilding
        the work model from the robot's with the frames that stay."""
        if len(self._contact_frames) == keep:
            return
        kept = list(self._contact_frames)[:keep]
        self.work_model = self.model.copy()
        self._contact_frames = {}
        for frame, offset in kept:
            self.contact_frame(HumanoidContact(frame, offset=offset))
        self.work_data = self.work_model.createData()

    def _posture(self, posture) -> np.ndarray:
        model = self.model
        refs = {e.key(): np.array(e.data()) for e in model.referenceConfigurations}
        if posture is None:
            q = self.pin.neutral(model)
            if refs:
                raise ParameterError(f"no posture given; reference postures of this robot: {sorted(refs)}")
            return q
        if isinstance(posture, str):
            if posture not in refs:
                raise ParameterError(f"posture {posture!r} is not a reference configuration; known: {sorted(refs)}")
            return np.array(refs[posture], dtype=float)
        p = checks.real_array(posture, "posture", ndim=1, finite=False)
        if not np.all(np.isfinite(p)):
            raise ParameterError("posture: non-finite value")
        if p.shape == (model.nq,):
            quat = p[3:7]
            if abs(np.linalg.norm(quat) - 1) > 1e-6:
                raise ParameterError(f"posture: base quaternion {quat.tolist()} is not unit")
            return p
        if p.shape == (self.n_q,):
            base = np.array(next(iter(refs.values())), dtype=float)[:7] if refs else self.pin.neutral(model)[:7]
            return np.concatenate([base, p])
        raise ParameterError(f"posture: expected {model.nq} values (base pose + joints) or {self.n_q} joint "
                             f"values for this robot, got {p.size}")

    # -- standard contact sets ------------------------------------------------------------------
    def _documented(self, what: str, kw: dict, fixed=()):
        """Refuse a standard contact set this robot does not document, and keywords a
        HumanoidContact does not take (or that the set fixes), by name."""
        if not self.info:
            raise ModelError(f"{what}(): this robot has no documented {what} frames; build HumanoidContact()s by hand")
        known = [f.name for f in dataclasses.fields(HumanoidContact) if f.name not in ("frame", *fixed)]
        for key in kw:
            checks.choice(key, f"{what}(): keyword", known)

    def feet(self, model="corners", **kw) -> list:
        """Both soles: 4 corner points each, or one 6-D surface contact each."""
        if model not in ("corners", "surface"):
            raise ModelError(f"feet model must be 'corners' or 'surface', got {model!r}")
        self._documented("feet", kw, ("kind", "half_size", "offset", "name") if model == "corners" else
                         ("kind", "half_size"))
        if model == "corners":
            return [c for f in self.info["feet"] for c in foot_corners(f, self.info["foot"], **kw)]
        if model == "surface":
            return [HumanoidContact(f, "surface", half_size=self.info["foot"], torsion=kw.pop("torsion", 0.05), **kw)
                    for f in self.info["feet"]]
        raise ModelError(f"feet model must be 'corners' or 'surface', got {model!r}")

    def hands(self, normal=(-1.0, 0.0, 0.0), kind="point", **kw) -> list:
        """Both grippers as point (or soft-finger) contacts; by default pushing forward (+x)."""
        self._documented("hands", kw, ("kind", "normal"))
        return [HumanoidContact(f, kind, normal=normal, **kw) for f in self.info["hands"]]

    def knees(self, normal=(-1.0, 0.0, 0.0), **kw) -> list:
        """Both knees (the knee joints' origins) against a support in front of them."""
        self._documented("knees", kw, ("kind", "normal", "name"))
        return [HumanoidContact(f, "point", normal=normal, name=f"knee {f}", **kw) for f in self.info["knees"]]

    def torso(self, offset=(-0.15, 0.0, 0.1), normal=(1.0, 0.0, 0.0), **kw) -> HumanoidContact:
        """The torso's back against a wall behind it."""
        self._documented("torso", kw, ("kind", "offset", "normal", "name"))
        return HumanoidContact(self.info["torso"], "point", offset=offset, normal=normal, name="torso (back)", **kw)

    CONTACT_SETS = ("feet", "soles", "hands", "knees", "torso")

    def contact_set(self, names) -> list:
        """Named standard contacts: feet (sole corners), soles (6-D), hands, knees, torso."""
        make = {"feet": lambda: self.feet("corners"), "soles": lambda: self.feet("surface"),
                "hands": self.hands, "knees": self.knees, "torso": lambda: [self.torso()]}
        if isinstance(names, str) or not isinstance(names, (list, tuple)):
            raise ModelError(f"contacts: expected a list of names from {list(self.CONTACT_SETS)}, got {names!r}")
        unknown = [n for n in names if not isinstance(n, str) or n not in make]
        if unknown or not names:
            raise ModelError(f"contacts: unknown {unknown or 'empty set'}; choose from {list(self.CONTACT_SETS)}")
        return [c for n in names for c in make[n]()]

    def stance(self, contacts, f0=None, w_e0=None, joint_stiffness=None) -> "Stance":
        """A ``Stance`` of this robot on ``contacts`` (see ``Stance`` for the reference forces and stiffness)."""
        return Stance(self, contacts, f0=f0, w_e0=w_e0, joint_stiffness=joint_stiffness)


@dataclass
class Stance:
    """A humanoid, its contacts and a reference equilibrium: the numbers of the FLME.

    ``f0``: reference contact forces (n_c); by default the minimum-norm forces inside exact
    friction cones that balance gravity (``fundamental.forces``). ``w_e0``: a constant
    external wrench on the base (base frame) at the reference. ``joint_stiffness``: a scalar,
    a vector (n_q) or a matrix; default JOINT_STIFFNESS on every joint.
    """
    robot: Humanoid
    contacts: list
    f0: np.ndarray | None = None
    w_e0: np.ndarray | None = None
    joint_stiffness: object = None
    frames: list = field(init=False)

    def __post_init__(self):
        # everything the user gave is checked before the robot's shared model is touched
        self._check_contacts()
        self.w_e0 = self._vector("w_e0", self.w_e0, 6)
        self.K_q = self._joint_stiffness(self.joint_stiffness)
        if self.f0 is not None:
            self.f0 = self._vector("f0", self.f0, self.n_c)
        frames = len(self.robot._contact_frames)
        try:
            self._kinematics()
            if self.f0 is None:
                self.f0 = reference_forces(self)
            self._statics()
        except BaseException:
            self.robot.forget_contact_frames(frames)  # a failed stance leaves the robot as it was
            raise

    # -- validation -----------------------------------------------------------------------------
    def _check_contacts(self):
        if not isinstance(self.robot, Humanoid):
            raise ParameterError(f"robot: expected a Humanoid, got {type(self.robot).__name__} {self.robot!r:.60}")
        if isinstance(self.contacts, (str, bytes)) or not isinstance(self.contacts, (list, tuple)) \
                or not all(isinstance(c, HumanoidContact) for c in self.contacts):
            raise ParameterError(f"contacts: expected a list of HumanoidContacts (Humanoid.contact_set, feet, ...), "
                                 f"got {type(self.contacts).__name__} {self.contacts!r:.60}")
        if not self.contacts:
            raise ModelError("a stance needs at least one contact")
        labels = [c.label for c in self.contacts]
        dup = sorted({x for x in labels if labels.count(x) > 1})
        if dup:
            raise ModelError(f"contacts {dup} appear twice; give them distinct names")
        for c in self.contacts:
            self.robot.validate(c)

    def _vector(self, name, v, n):
        if v is None:
            return np.zeros(n)
        a = checks.real_array(v, name, finite=False)
        if a.shape != (n,):
            raise ParameterError(f"{name}: expected shape ({n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"{name}: non-finite value")
        return a

    def _joint_stiffness(self, k):
        return stiffness_matrix(JOINT_STIFFNESS if k is None else k, self.robot.n_q, "joint_stiffness")

    # -- kinematics and statics -----------------------------------------------------------------
    @property
    def model(self):
        """The robot's model with every contact frame added so far (shared by its stances)."""
        return self.robot.work_model

    @property
    def data(self):
        """The robot's pinocchio data for ``model``."""
        # always the robot's current work data: a later stance may add frames and replace it
        return self.robot.work_data

    @property
    def n_c(self) -> int:
        """Force components over all contacts."""
        return sum(c.dim for c in self.contacts)

    def slices(self) -> list:
        """Where each contact's components sit in f."""
        out, k = [], 0
        for c in self.contacts:
            out.append(slice(k, k + c.dim))
            k += c.dim
        return out

    def _kinematics(self):
        """One operational frame per contact point (shared through the robot); the contact
        Jacobian, gravity and the CoM Jacobian at the reference."""
        robot, pin = self.robot, self.robot.pin
        self.frames = [robot.contact_frame(c) for c in self.contacts]
        q = robot.q
        self.J_c = self.contact_jacobian(q)
        self.G_b, self.J = self.J_c[:, :6].T.copy(), self.J_c[:, 6:].copy()
        self.points = np.array([self.data.oMf[f].translation for f in self.frames])
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        self.w_g, self.g_q = -g[:6], g[6:]
        Jg = pin.jacobianCenterOfMass(self.model, self.data, q)
        self.J_gb, self.J_g = Jg[:, :6].copy(), Jg[:, 6:].copy()
        self.com = self.data.com[0].copy()
        base = self.data.oMi[1]  # the free flyer
        self.base_rotation, self.base_position = base.rotation.copy(), base.translation.copy()
        # the tangent directions that move each contact (its parent joint's supporting joints)
        self.support = np.zeros((len(self.frames), self.model.nv))
        for i, f in enumerate(self.frames):
            for j in self.model.supports[self.model.frames[f].parentJoint]:
                if j > 0:
                    jm = self.model.joints[j]
                    self.support[i, jm.idx_v:jm.idx_v + jm.nv] = 1.0

    def contact_jacobian(self, q) -> np.ndarray:
        """J_c(q): the contact points' Jacobians (world axes), rows selected per contact model."""
        pin, model, data = self.robot.pin, self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.vstack([c.selection @ pin.getFrameJacobian(model, data, f, lwa)
                          for f, c in zip(self.frames, self.contacts, strict=True)])

    def static_force(self, q) -> np.ndarray:
        """F(q) = J_c(q)^T f_0 + g(q): what the joints and the base must balance."""
        return self.contact_jacobian(q).T @ self.f0 + self.robot.pin.computeGeneralizedGravity(
            self.model, self.data, q)

    def _statics(self):
        """dF/d(u, q) with the contact forces fixed in the world.

        In pinocchio's WORLD convention a joint's Jacobian column is the same for every body it
        carries, so J_c^T f_0 = sum_i support_i * J_w^T W_i with W_i the contact's wrench moved
        to the world origin, (F_i, M_i + p_i x F_i). Its derivative along tangent direction k is
        support_i * (dJ_w(e_k)^T W_i + J_w^T (0, pdot_ik x F_i)): one Jacobian time variation
        per direction (dJ/dt is linear in the velocity) and no per-frame calls.
        """
        pin, model, data, q = self.robot.pin, self.model, self.data, self.robot.q
        nv = model.nv
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J_w = data.J.copy()
        wrench = np.array([c.selection.T @ self.f0[s] for c, s in zip(self.contacts, self.slices(), strict=True)])
        F = wrench[:, :3]
        W_O = np.hstack([F, wrench[:, 3:] + _cross_rows(self.points, F)])     # (contacts, 6)
        dJ = np.empty((nv, 6, nv))
        v = np.zeros(nv)
        for k in range(nv):
            v[:] = 0.0
            v[k] = 1.0
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
            dJ[k] = data.dJ
        dF = np.einsum("kaj,ia,ij->jk", dJ, W_O, self.support)
        for i in range(len(self.frames)):  # the moment arm moves with the point: d(p x F) = pdot x F
            Jm = J_w * self.support[i]
            pdot = Jm[:3] - hat3(self.points[i]) @ Jm[3:]
            dF -= Jm[3:].T @ (hat3(F[i]) @ pdot)  # pdot x F = -F x pdot
        dF += pin.computeGeneralizedGravityDerivatives(model, data, q)
        self.dF = dF
        self.U_b, self.Q_b, self.U, self.Q = dF[:6, :6], dF[:6, 6:], dF[6:, :6], dF[6:, 6:]
        self.tau0 = self.J.T @ self.f0 + self.g_q

    def derivative_error(self, eps=1e-6) -> float:
        """Worst relative gap between dF and central finite differences of F on the
        configuration manifold (pinocchio.integrate): a check a user can run on any stance."""
        pin, model, q = self.robot.pin, self.model, self.robot.q
        fd = np.empty_like(self.dF)
        for k in range(model.nv):
            v = np.zeros(model.nv)
            v[k] = eps
            fd[:, k] = (self.static_force(pin.integrate(model, q, v)) -
                        self.static_force(pin.integrate(model, q, -v))) / (2 * eps)
        return float(np.abs(self.dF - fd).max() / max(np.abs(fd).max(), TINY))

    # -- the FLME -------------------------------------------------------------------------------
    def stiffness(self) -> np.ndarray:
        """K_c: the contacts' stiffnesses on the diagonal."""
        return np.diag(np.concatenate([np.full(c.dim, c.stiffness) for c in self.contacts]))

    def params(self, joints="elastic", geometric=True, com=True) -> dict:
        """The ``params`` of ``system(joints, geometric, com)``."""
        p = {"G_b": self.G_b, "J": self.J, "K_c": self.stiffness()}
        if joints == "elastic":
            p["K_q"] = self.K_q
        if geometric:
            p.update(Q=self.Q, U=self.U, Q_b=self.Q_b, U_b=self.U_b)
        if com:
            p.update(J_g=self.J_g, J_gb=self.J_gb)
        return p

    def system(self, joints="elastic", geometric=True, com=True):
        """The FLME these parameters instantiate (``models.humanoid``)."""
        return humanoid(joints=joints, geometric=geometric, com=com)

    def canonical(self, joints="elastic", geometric=True, com=True):
        """The numeric canonical form (dense solve) at this stance."""
        system = self.system(joints, geometric, com)
        return numeric_canonical_form(system, self.params(joints, geometric, com))

    def residuals(self) -> dict:
        """Equilibrium at the reference, checked against pinocchio's RNEA with external forces."""
        pin, model, data, q = self.robot.pin, self.model, self.data, self.robot.q
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        pin.framesForwardKinematics(model, data, q)
        for f, c, s in zip(self.frames, self.contacts, self.slices(), strict=True):
            fr = model.frames[f]
            lam = -self.f0[s]  # the environment's force on the robot, world axes at the point
            wrench = c.selection.T @ lam
            # world-aligned wrench at the contact point -> the parent joint's local frame
            M = pin.SE3(np.eye(3), data.oMf[f].translation)
            local = data.oMi[fr.parentJoint].actInv(M.act(pin.Force(wrench)))
            fext[fr.parentJoint] += local
        rnea = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv), fext)
        return {"base": np.abs(self.G_b @ self.f0 - self.w_g - self.w_e0).max(),
                "base (rnea)": np.abs(rnea[:6] - self.w_e0).max(),
                "joints (rnea)": np.abs(rnea[6:] - self.tau0).max()}


__all__ = ["HumanoidContact", "Humanoid", "Stance", "foot_corners", "HUMANOIDS"]
