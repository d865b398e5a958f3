"""URDF robots through pinocchio: the kinematics a Grasp asks of a hand.

``UrdfHand`` loads a URDF (a path, an XML string, or a robot shipped by example-robot-data)
and answers, for a contact on a named frame, which joints carry it (from the root out) and
their spatial Jacobian columns (pinocchio's WORLD Jacobian: twists (v, w) at the palm origin,
the convention of ``robots.kinematics``). Second-order terms are not taken from
pinocchio's kinematic Hessian: Q follows from the Lie brackets of these columns.
"""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np

from .. import checks
from ..errors import ModelError, ParameterError


def example_robot_path(relative: str) -> Path:
    """A file of the example-robot-data distribution (its URDFs ship as package data)."""
    import importlib.metadata as md

    try:
        root = md.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots")
    except md.PackageNotFoundError:
        raise ModelError("example-robot-data is not installed (pip install example-robot-data)") from None
    path = Path(str(root)) / relative
    if not path.exists():
        raise ModelError(f"example-robot-data has no {relative}")
    return path


#: a URDF of a hand is tens of kilobytes; one of more than this is not a hand's
MAX_URDF_BYTES = 1 << 26
HANDS = {"allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
          "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf"}


class FrameLookup:
    """Frames of a pinocchio model by name, with the closest names when one does not exist."""

    model = None

    @property
    def frame_names(self) -> list:
        """Every frame of the model, by name."""
        return [f.name for f in self.model.frames]

    def frame_id(self, name: str) -> int:
        """The frame's index; ModelError naming the closest frames and listing the known ones when
        it does not exist (a name that is not text included: pinocchio would raise its own error)."""
        if not isinstance(name, str) or not self.model.existFrame(name):
            close = difflib.get_close_matches(name, self.frame_names, n=4) if isinstance(name, str) else []
            raise ModelError(f"no frame {name!r} in this robot; closest: {close}; known: {self.frame_names}")
        return self.model.getFrameId(name)

    def frames(self, names, what: str, least: int = 1) -> list:
        """``names`` checked as a list of at least ``least`` distinct frames of this robot.

        Raises:
            ParameterError: not a list of text, too short, or a repeated name (``what`` named).
            ModelError: a frame the robot does not have (with the known ones).
        """
        if isinstance(names, str) or not isinstance(names, (list, tuple)) or len(names) < least:
            raise ParameterError(f"{what}: expected a list of at least {least} frame names of this robot, "
                                 f"got {names!r}")
        for k, name in enumerate(names):
            checks.text(name, f"{what}[{k}]")
            self.frame_id(name)
        if len(set(names)) != len(names):
            raise ParameterError(f"{what}: a frame repeats in {list(names)}")
        return list(names)


class UrdfHand(FrameLookup):
    """A hand from a URDF; joints are revolute or prismatic, q_ref its reference posture."""

    def __init__(self, urdf=None, xml: str | None = None, robot: str | None = None, q_ref=None):
        """Load the hand from exactly one of ``urdf`` (a path), ``xml`` (the URDF text) or
        ``robot`` (a name of ``HANDS``), at reference posture ``q_ref`` (zeros by default).

        Raises:
            ModelError: none or several sources, an unknown robot (with the known ones), a path
                that is not a readable file, a URDF that does not load or has joints other than
                revolute and prismatic.
            ParameterError: xml that is not text, a q_ref that is not n_q finite reals of at most
                ``checks.MAX_MAGNITUDE``.
        """
        import pinocchio as pin

        self.pin = pin
        if q_ref is not None:  # checked before the URDF is read: its length is checked once it is
            checks.bounded_array(q_ref, "q_ref", ndim=1)
        given = [k for k, v in (("urdf", urdf), ("xml", xml), ("robot", robot)) if v is not None]
        if len(given) != 1:
            raise ModelError(f"urdf, xml, robot: give exactly one source of the hand, got {given or 'none'}")
        if robot is not None and (not isinstance(robot, str) or robot not in HANDS):
            raise ModelError(f"robot: unknown robot {robot!r}; known: {sorted(HANDS)}")
        if xml is not None:
            checks.text(xml, "xml", max_len=MAX_URDF_BYTES)
        if urdf is not None:
            try:
                urdf = checks.reading_file(urdf, "urdf", max_bytes=MAX_URDF_BYTES)
            except ParameterError as e:  # a model that cannot be read, as one that cannot be parsed
                raise ModelError(f"{e} (the URDF does not load)") from None
        try:
            if robot is not None:
                urdf = example_robot_path(HANDS[robot])
            self.model = pin.buildModelFromXML(xml) if xml is not None else pin.buildModelFromUrdf(str(urdf))
        except ModelError:
            raise
        except Exception as e:  # pinocchio raises plain ValueError/RuntimeError on a bad URDF
            raise ModelError(f"the URDF {'string' if xml is not None else urdf} does not load: {e}") from None
        if self.model.nq != self.model.nv:
            raise ModelError("only revolute and prismatic joints are supported (nq != nv in this URDF)")
        self.data = self.model.createData()
        self._check_lengths()
        self._check_axes()
        self.n_q = self.model.nv
        self.path = None if xml is not None else Path(str(urdf))
        self.xml = xml  # the collision geometry of an XML hand is read from the same text
        self._set_reference(np.zeros(self.n_q) if q_ref is None else q_ref)

    def _check_lengths(self):
        """Every joint and frame placement finite and within ``checks.MAX_LENGTH`` (a joint origin
        of 1e200 m loaded, and its squares overflow in every kinematic product)."""
        placements = [(self.model.names[j], self.model.jointPlacements[j]) for j in range(1, self.model.njoints)]
        placements += [(f.name, f.placement) for f in self.model.frames]
        for name, m in placements:
            t = np.asarray(m.translation)
            if not (np.all(np.isfinite(t)) and np.abs(t).max(initial=0.0) <= checks.MAX_LENGTH):
                raise ModelError(f"{name!r}: its origin {t.tolist()} in this URDF is not finite or beyond "
                                 f"{checks.MAX_LENGTH:g} m")

    def _check_axes(self):
        """Every joint moves something: urdfdom takes an axis of (0, 0, 0), and pinocchio builds a
        joint whose Jacobian column is zero at every posture (a hand with a dead joint)."""
        pin = self.pin
        # 6 x n_v; pinocchio hands a one-joint robot's single column back as a 1-D array
        J = np.reshape(pin.computeJointJacobians(self.model, self.data, pin.neutral(self.model)), (6, -1))
        for j in range(1, self.model.njoints):
            v = self.model.joints[j].idx_v
            if not np.linalg.norm(J[:, v]) > 1e-12:
                raise ModelError(f"joint {self.model.names[j]!r} has a zero axis in this URDF (it moves nothing)")

    def _q(self, q, what: str) -> np.ndarray:
        """A posture of this hand: n_q finite reals of at most ``MAX_MAGNITUDE`` (booleans, text and
        other shapes refused)."""
        return checks.bounded_array(q, what, shape=(self.n_q,))

    def _set_reference(self, q_ref):
        q = self._q(q_ref, "q_ref")
        self.q_ref = q
        self.pin.framesForwardKinematics(self.model, self.data, q)
        # frame poses at the reference (``support`` moves ``data`` to other postures)
        self._reference_poses = [f.homogeneous.copy() for f in self.data.oMf]
        self._joint_points = [m.translation.copy() for m in self.data.oMi]

    def at(self, q) -> "UrdfHand":
        """The same hand with reference posture ``q`` (the model is shared, not reloaded)."""
        import copy

        new = copy.copy(self)
        new.data = self.model.createData()
        new._set_reference(q)
        return new

    @property
    def joint_names(self) -> list:
        """The joints in the order of q (pinocchio's)."""
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    def link_pose(self, ct, q) -> np.ndarray:
        """g_{a link}(q): the pose of the contact's frame at posture q."""
        fid = self.frame_id(ct.chain)  # data holds no state another method reads (see _set_reference)
        self.pin.framesForwardKinematics(self.model, self.data, self._q(q, "q"))
        return self.data.oMf[fid].homogeneous.copy()

    def validate(self, i: int, ct):
        """Check that contact ``i`` names an existing frame."""
        self.frame_id(ct.chain)

    def support(self, q, ct) -> tuple[np.ndarray, np.ndarray]:
        """Joint indices from the root to the contact's frame, and their WORLD Jacobian columns at q."""
        pin, model = self.pin, self.model
        fid = self.frame_id(ct.chain)
        joint = model.frames[fid].parentJoint
        joints = [j for j in model.supports[joint] if j > 0]  # from the root out
        idx = np.array([model.joints[j].idx_v for j in joints], dtype=int)
        J = np.reshape(pin.computeFrameJacobian(model, self.data, self._q(q, "q"), fid, pin.ReferenceFrame.WORLD),
                       (6, -1))
        return idx, J[:, idx]

    def position(self, ct):
        """The contact point: given, or the frame's origin at the reference posture."""
        if ct.position is not None:
            return ct.position
        return self.frame_pose(ct.chain)[:3, 3]

    def chain_points(self, ct) -> np.ndarray:
        """Joint positions from the root to the contact's frame, at the reference (for figures)."""
        fid = self.frame_id(ct.chain)
        joints = [j for j in self.model.supports[self.model.frames[fid].parentJoint] if j > 0]
        return np.array([self._joint_points[j] for j in joints] + [self.frame_pose(ct.chain)[:3, 3]])

    def frame_pose(self, name: str) -> np.ndarray:
        """g_{a frame} at the reference posture."""
        return self._reference_poses[self.frame_id(name)].copy()
