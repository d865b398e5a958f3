"""Grasp synthesis a user runs (``fundamental grasp-plan``): a named hand, a named object of given
size and pose, the planner's ranked grasps (``studies.grasp_planner``), the contact forces of the
best ones, and the human hand's synergies mapped to the Allegro hand and measured against the
human hand on the same object (docs/theory/quality.md).

The hands start open and close along a direction in joint space, each finger stopping at its
first touch (``robots.closing``, reached only through ``plan_grasps`` here):

* ``paradigmatic``: SynGrasp's human hand at Santello's mean posture opened by 1.5 along its
  first synergy S_1; it closes along -S_1.
* ``allegro``: the Allegro right hand, flat; it closes the three fingers' flexion joints and half
  the thumb's (``allegro_synergies`` gives its two synergies).
* ``three-fingered``: ``sample_hands.three_fingered_chains``, straight up; it closes the flexion
  joints of the three fingers inward (the spreads stay), on an object centred between them.
* ``modular``: ``sample_hands.modular_chains`` (three fingers in a row along x, straight up,
  curling toward +y) on a palm (``robots.link_geometry.Palm``: a 1 cm plate under the finger
  bases, spanning their row and reaching forward, +y, under the curl); the object is set down on
  the palm in front of the fingers and they curl over it: a power grasp, the palm opposing them.

``synergies=k`` closes along the hand's first k synergies: the closing direction projected on
their span, S_k S_k^+ d, and the grasp actuated by them (its forces are those the synergies can
change).

The human-to-robot comparison (``compare_human``) starts the Allegro from a pre-grasp instead
(``allegro_pregrasp``: the fingers flexed by ``PREGRASP_FLEXION``, the thumb turned into
opposition, ``PREGRASP_THUMB``): flat, its fingertip Jacobian has rank 5 of 12 (the fingertips
cannot move toward the palm independently) and the mapping holds only in least squares; at the
pre-grasp it has full rank 12 and the robot's virtual sphere moves exactly as the scaled human
one. The two palm frames point their axes differently (``HandSetup.frame``); the mapping turns
the human motion into the robot's frame (``robots.mapping.map_synergies``' rotation), and the
robot's object is the human's scaled by k and placed, and turned, as the human's is relative to
the human's virtual sphere.
"""

from __future__ import annotations

import csv
import io
import warnings
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..analysis import quality as Q
from ..errors import ParameterError

OBJECTS = ("sphere", "cylinder", "box")
#: what --size gives, per object
SIZE_NAMES = {"sphere": ("radius",), "cylinder": ("radius", "height"), "box": ("x side", "y side", "z side")}
#: the grasps a report draws: the few best
FIGURES = 3
#: the human hand's mapped synergies the comparison closes the robot along, unless told
COMPARE_SYNERGIES = 2
#: the Allegro pre-grasp of the comparison: the flexion (rad) of the three fingers' joints 1-3,
#: and the thumb's joints 12-15 (12: into opposition, 13: toward the palm)
PREGRASP_FLEXION = 0.6
PREGRASP_THUMB = (1.4, 0.5, 0.2, 0.2)


@dataclass
class HandSetup:
    """A hand ready to close: the open hand, its closing direction (n_q), its synergies (n_q x n_s
    or None), the nominal object centre (palm frame, m), the default object sizes (m), the
    options ``robots.closing.close`` takes for it and its hand frame: a rotation whose columns are,
    in the palm frame, the axis across the fingers (index to little), the axis along them (wrist
    to fingertips) and the back of the hand (their cross product: away from the grasped object).
    ``centres``: an object kind's own nominal centre where ``centre`` does not suit it (or its
    whole nominal placement, 4 x 4: a cylinder lying down)."""
    name: str
    hand: object
    direction: np.ndarray
    synergies: np.ndarray | None
    centre: np.ndarray
    sizes: dict
    close_options: dict = field(default_factory=dict)
    frame: np.ndarray = field(default_factory=lambda: np.eye(3))
    centres: dict = field(default_factory=dict)


def _paradigmatic() -> HandSetup:
    from . import examples

    g = examples.load("paradigmatic-hand", synergies=15)
    S = g.synergies
    # the first synergy opens the hand as it grows: open by 1.5, close back along -S_1; fingers
    # along +y (index at -x, little at +x), the palm facing -z: its hand frame is the palm frame
    return HandSetup("paradigmatic", g.hand.at(g.q_ref + 1.5 * S[:, 0]), -S[:, 0], S,
                     np.asarray(g.object_position, dtype=float),
                     {"sphere": (0.022,), "cylinder": (0.02, 0.08), "box": (0.035, 0.035, 0.035)},
                     {"s_max": 3.0, "link_radius": 0.004, "steps": 30, "tol": 1e-5}, np.eye(3))


#: the Allegro's hand frame in its palm frame: fingers along +z, index at +y and ring at -y (the
#: across axis is -y), the palm facing +x (the back of the hand is -x)
ALLEGRO_FRAME = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _allegro(q=None, name: str = "allegro") -> HandSetup:
    from ..robots.urdf import UrdfHand
    from .examples import ALLEGRO_TIPS, allegro_closing_direction, allegro_synergies

    with warnings.catch_warnings():  # example-robot-data's URDF warnings: not the user's concern
        warnings.simplefilter("ignore")
        hand = UrdfHand(robot="allegro_right_hand", q_ref=q)
    d = allegro_closing_direction(hand)
    # the box: benchmarks/closing.py's, long along the fingers and nearer the palm than the sphere,
    # so the three fingers wrap it with phalanges and fingertips (a cube of 6 cm at the sphere's
    # centre is touched by one fingertip only)
    return HandSetup(name, hand, d, allegro_synergies(hand), np.array([0.06, 0.0, 0.08]),
                     {"sphere": (0.04,), "cylinder": (0.04, 0.2), "box": (0.06, 0.06, 0.2)},
                     {"s_max": 1.6, "link_radius": 0.012, "tips": list(ALLEGRO_TIPS), "steps": 30, "tol": 1e-5},
                     ALLEGRO_FRAME.copy(), {"box": np.array([0.07, 0.0, 0.07])})


def allegro_pregrasp() -> HandSetup:
    """The Allegro hand at the comparison's pre-grasp: the index, middle and ring fingers' joints
    1-3 at ``PREGRASP_FLEXION``, the thumb's joints 12-15 at ``PREGRASP_THUMB`` (turned to face
    the fingers); its closing options and frame as the flat hand's."""
    from ..robots.urdf import UrdfHand
    from .examples import _allegro_joint

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        flat = UrdfHand(robot="allegro_right_hand")
    q = np.zeros(flat.n_q)
    for finger in (0, 4, 8):
        for k in (1, 2, 3):
            q[_allegro_joint(flat, finger + k)] = PREGRASP_FLEXION
    for j, v in zip((12, 13, 14, 15), PREGRASP_THUMB, strict=True):
        q[_allegro_joint(flat, j)] = v
    return _allegro(q, "allegro pre-grasp")


def _three_fingered() -> HandSetup:
    from ..robots.hands import ChainSet
    from .sample_hands import three_fingered_chains

    # fingers on a circle of 5 cm, 10 cm long, pointing up (+z); their flexions turn them inward:
    # the object on the axis at 7 cm, within the fingertips' reach, clear of the straight fingers.
    # Its hand frame (the comparison's only): across the fingers x, along them z, their cross product -y
    d = np.array([1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0])
    return HandSetup("three-fingered", ChainSet(three_fingered_chains(), False), d, None,
                     np.array([0.0, 0.0, 0.07]),
                     {"sphere": (0.035,), "cylinder": (0.03, 0.12), "box": (0.05, 0.05, 0.05)},
                     {"s_max": 2.0, "link_radius": 0.008, "steps": 30, "tol": 1e-5},
                     np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]))


#: the modular hand's palm: its thickness, its margin beyond the outer finger bases (x), how far
#: it reaches behind them (-y) and in front of them (+y, where the fingers curl); m
MODULAR_PALM = {"thickness": 0.01, "margin": 0.02, "behind": 0.02, "front": 0.1}


def modular_palm(chains) -> object:
    """The modular hand's palm (``MODULAR_PALM``): a box under the chains' common base plane (the
    finger bases' z), as wide as their row plus the margin, from behind them to the front."""
    from ..robots.hands import Chain
    from ..robots.link_geometry import Palm

    if not isinstance(chains, (list, tuple)) or not chains or not all(isinstance(c, Chain) for c in chains):
        raise ParameterError(f"chains: expected a non-empty list of Chain (sample_hands.modular_chains() gives one), "
                             f"got {type(chains).__name__}")
    bases = np.array([c.joints[0].point for c in chains], float)
    lo, hi = bases.min(axis=0), bases.max(axis=0)
    t, m = MODULAR_PALM["thickness"], MODULAR_PALM["margin"]
    y0, y1 = lo[1] - MODULAR_PALM["behind"], hi[1] + MODULAR_PALM["front"]
    g = np.eye(4)
    g[:3, 3] = ((lo[0] + hi[0]) / 2, (y0 + y1) / 2, lo[2] - t / 2)
    return Palm(np.array([(hi[0] - lo[0]) / 2 + m, (y1 - y0) / 2, t / 2]), g, rest=True)


def _modular() -> HandSetup:
    from ..robots.hands import ChainSet
    from .sample_hands import modular_chains

    # three fingers of three 3 cm modules, 4 cm apart, every joint flexing: the object on the palm
    # 5 cm in front of the finger row (clear of the straight fingers' 8 mm capsules), set down on it
    # by the closing; the cylinder lies along the row and the box is as long as it (standing, a
    # 5 cm cube or the cylinder is touched by one or two fingers only: epsilon 0).
    # Hand frame: across the fingers x, along them z, their cross product -y
    chains = modular_chains()
    lying = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.05], [-1.0, 0.0, 0.0, 0.03], [0.0, 0.0, 0.0, 1.0]])
    return HandSetup("modular", ChainSet(chains, False), np.ones(9), None, np.array([0.0, 0.05, 0.035]),
                     {"sphere": (0.035,), "cylinder": (0.03, 0.12), "box": (0.1, 0.05, 0.05)},
                     {"s_max": 2.0, "link_radius": 0.008, "steps": 30, "tol": 1e-5, "palm": modular_palm(chains)},
                     np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
                     {"cylinder": lying, "box": np.array([0.0, 0.05, 0.025])})


HANDS = {"paradigmatic": _paradigmatic, "allegro": _allegro, "three-fingered": _three_fingered, "modular": _modular}


def _checked_setup(setup, name: str = "setup") -> HandSetup:
    if not isinstance(setup, HandSetup):
        raise ParameterError(f"{name}: expected a HandSetup (hand_setup() builds one), got {type(setup).__name__}")
    return setup


def hand_setup(name: str) -> HandSetup:
    """The named hand (``HANDS``), open, with its closing direction and defaults."""
    return HANDS[checks.choice(name, "hand", HANDS)]()


def rotation(r) -> np.ndarray:
    """The rotation matrix of a rotation vector r (axis times angle, rad): Rodrigues' formula."""
    r = checks.point(r, "r")
    a = float(np.linalg.norm(r))
    if a == 0.0:
        return np.eye(3)
    k = r / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def object_pose(setup: HandSetup, pose=None, name: str = "pose", kind: str | None = None) -> np.ndarray:
    """The object's 4 x 4 placement in the palm frame: ``pose`` as x,y,z (m) or x,y,z,rx,ry,rz
    (a rotation vector in rad, at most pi long), or a 4 x 4 rigid transform; default the hand's
    nominal centre (for the object ``kind``: ``HandSetup.centres``), unturned."""
    setup = _checked_setup(setup)
    if kind is not None:
        kind = checks.choice(kind, "kind", OBJECTS)
    if pose is None:
        c = np.asarray(setup.centres.get(kind, setup.centre), dtype=float)
        if c.shape == (4, 4):
            return c.copy()
        g = np.eye(4)
        g[:3, 3] = c
        return g
    p = checks.real_array(pose, name, ndim=(1, 2))
    if p.shape == (6,):
        r = checks.point(p[3:], f"{name} rotation (rad)")
        if np.linalg.norm(r) > np.pi:
            raise ParameterError(f"{name}: a rotation vector of at most pi rad, got {np.linalg.norm(r):.6g} rad")
        g = np.eye(4)
        g[:3, :3], g[:3, 3] = rotation(r), checks.point(p[:3], f"{name} position (m)")
        return g
    if p.shape not in ((3,), (4, 4)):
        raise ParameterError(f"{name}: expected x,y,z or x,y,z,rx,ry,rz (3 or 6 numbers) or a 4 x 4 rigid "
                             f"transform, got shape {p.shape}")
    return checks.placement(p, name)


def make_object(setup: HandSetup, kind: str, size=None, pose=None, names=("kind", "size", "pose")):
    """The object ``kind`` (``OBJECTS``) of ``size`` (``SIZE_NAMES``: m; default the hand's) at
    ``pose`` (``object_pose``). ``names``: how the errors call the three arguments."""
    from ..robots.objects import Box, Cylinder, Sphere

    setup = _checked_setup(setup)
    if not (isinstance(names, (tuple, list)) and len(names) == 3 and all(isinstance(n, str) for n in names)):
        raise ParameterError(f"names: the three arguments' names (object, size, pose), got {type(names).__name__}")
    kind = checks.choice(kind, names[0], OBJECTS)
    want = SIZE_NAMES[kind]
    s = np.asarray(setup.sizes[kind] if size is None else checks.real_array(size, names[1], ndim=1), dtype=float)
    if s.shape != (len(want),):
        raise ParameterError(f"{names[1]}: a {kind} takes {len(want)} value(s) ({', '.join(want)}), got shape {s.shape}")
    for v, what in zip(s, want, strict=True):
        checks.real_scalar(v, f"{names[1]} {what} (m)", low=0.0, high=checks.MAX_LENGTH, low_open=True)
    g = object_pose(setup, pose, names[2], kind)
    if kind == "sphere":
        return Sphere(pose=g, radius=float(s[0]))
    if kind == "cylinder":
        return Cylinder(pose=g, radius=float(s[0]), height=float(s[1]))
    return Box(pose=g, size=s)


def synergy_basis(setup: HandSetup, k: int, name: str = "k"):
    """The hand's first k synergies (n_q x k; None for k = 0)."""
    setup = _checked_setup(setup)
    most = 0 if setup.synergies is None else setup.synergies.shape[1]
    k = checks.count(k, name, least=0, most=checks.MAX_COUNT)
    if k > most:
        raise ParameterError(f"{name}: the {setup.name} hand has {most} synergies"
                             f"{'' if most else ' (close it by joints: 0)'}, asked for {k}")
    return setup.synergies[:, :k] if k else None


def closing_direction(setup: HandSetup, S) -> np.ndarray:
    """The hand's closing direction, or its projection S S^+ d on the span of the synergies S."""
    setup = _checked_setup(setup)
    if S is None:
        return setup.direction
    S = checks.real_array(S, "S", shape=(setup.hand.n_q, None))
    d = S @ np.linalg.lstsq(S, setup.direction, rcond=None)[0]
    if not np.abs(d).max() > 1e-9 * np.abs(setup.direction).max():
        raise ParameterError(f"synergies: the {setup.name} hand's closing motion has no component along its first "
                             f"{S.shape[1]} synergies")
    return d


@dataclass
class Plan:
    """A plan: the hand, the object, the index, mu, the synergies used and the ranked candidates
    (``grasp_planner.Candidate``: best first, the rejected last with their reason)."""
    setup: HandSetup
    obj: object
    index: str
    mu: float
    synergies: np.ndarray | None
    candidates: list

    @property
    def accepted(self) -> list:
        """The candidates with a finite index, best first."""
        return [c for c in self.candidates if np.isfinite(c.quality)]


def _plan(setup, obj, direction, S, samples, seed, index, mu, progress, spread=0.005, turn=0.15) -> list:
    """The one place this module closes hands: the planner, with the hand's closing options."""
    from .grasp_planner import plan_grasps

    with warnings.catch_warnings():  # rank-deficient grasps are rejected in words by the planner
        warnings.simplefilter("ignore")
        return plan_grasps(setup.hand, obj, direction, samples=samples, seed=seed, index=index, mu=mu,
                           spread=spread, turn=turn, progress=progress,
                           grasp_options={"synergies": S} if S is not None else None, **setup.close_options)


def plan(hand: str, kind: str, size=None, pose=None, samples: int = 8, seed: int = 0, index: str = "epsilon",
         mu: float = 0.5, synergies: int = 0, progress: bool = True) -> Plan:
    """Sample ``samples`` object poses about ``pose``, close ``hand`` on each and rank the grasps by
    ``index`` (``analysis.quality.INDICES``). Everything is checked before the first sample.

    Raises:
        ParameterError: an unknown hand, object or index; a size of the wrong count or not
            positive; a pose that is not x,y,z[,rx,ry,rz] or a rigid transform; samples, seed, mu
            out of range; more synergies than the hand has.
    """
    setup = hand_setup(hand)
    return ranked(setup, make_object(setup, kind, size, pose), synergy_basis(setup, synergies, "synergies"), samples, seed,
                  index, mu, progress)


def ranked(setup: HandSetup, obj, S, samples: int = 8, seed: int = 0, index: str = "epsilon", mu: float = 0.5,
           progress: bool = True) -> Plan:
    """``plan`` on a hand, an object and synergies already built (``hand_setup``, ``make_object``,
    ``synergy_basis``)."""
    setup = _checked_setup(setup)
    index = checks.choice(index, "index", Q.INDICES)
    candidates = _plan(setup, obj, closing_direction(setup, S), S, samples, seed, index, mu, progress)
    return Plan(setup, obj, index, mu, S, candidates)


# -- what a plan reports -------------------------------------------------------------------------
def _fingers(c) -> str:
    return " ".join(k.finger for k in c.closure.contacts) if c.closure is not None else ""


def table(p: Plan) -> str:
    """The ranked grasps, then the rejected samples with their reasons."""
    lines = [f"{p.setup.name} hand, {type(p.obj).__name__.lower()} {np.round(p.obj.size, 4).tolist()} m, "
             f"ranked by {p.index} (mu {p.mu:g}); {len(p.accepted)} of {len(p.candidates)} samples grasp",
             f"{'rank':>4} {'sample':>6} {p.index:>22} {'contacts':>8}  fingers"]
    for rank, c in enumerate(p.accepted, 1):
        lines.append(f"{rank:>4} {c.sample:>6} {c.quality:>22.6g} {len(c.closure.contacts):>8}  {_fingers(c)}")
    rejected = [c for c in p.candidates if not np.isfinite(c.quality)]
    if rejected:
        lines.append("rejected:")
        lines += [f"{'-':>4} {c.sample:>6}  {c.reason}" for c in rejected]
    return "\n".join(lines)


def _rotvec(R) -> np.ndarray:
    """The rotation vector of a rotation matrix (angle below pi)."""
    a = float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
    if a < 1e-12:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return a * w / (2 * np.sin(a))


def _csv(rows, header) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def grasps_csv(p: Plan) -> str:
    """grasps.csv: a row per sample in the ranked order, the object's pose (m, rad) and why a
    rejected one was rejected."""
    rows = []
    for rank, c in enumerate(p.candidates, 1):
        ok = np.isfinite(c.quality)
        pose = np.r_[c.pose[:3, 3], _rotvec(c.pose[:3, :3])]
        rows.append([rank if ok else "", c.sample, repr(float(c.quality)) if ok else "",
                     len(c.closure.contacts) if c.closure is not None else 0, _fingers(c),
                     *(repr(float(v)) for v in pose), c.reason])
    return _csv(rows, ["rank", "sample", p.index, "contacts", "fingers", "x", "y", "z", "rx", "ry", "rz", "reason"])


def contacts_csv(p: Plan) -> str:
    """contacts.csv: each contact of each grasp: its point on the object and its inward normal
    (palm frame, m), and the object's centre; enough to rebuild the grasp matrix."""
    rows = []
    for c in p.candidates:
        if c.closure is None:
            continue
        o = c.closure.obj.centre
        for k in c.closure.contacts:
            rows.append([c.sample, k.finger, *(repr(float(v)) for v in (*k.point, *(-k.normal), *o))])
    return _csv(rows, ["sample", "finger", "px", "py", "pz", "nx", "ny", "nz", "ox", "oy", "oz"])


def contact_forces(grasp, mu: float):
    """The contact forces of a grasp's force optimization: the smallest ||f|| within the friction
    cones (mu) that the actuation can reach from the preload (``forces.ForceTracker`` on R_f of
    the canonical form, docs/theory/forces.md); None with the reason when there is none."""
    from ..analysis.forces import ForceTracker
    from ..analysis.verification import numeric_canonical_form
    from ..robots.embedded import grasp_force_contacts
    from ..robots.hands import Grasp

    if not isinstance(grasp, Grasp):
        raise ParameterError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    mu = checks.friction(mu, "mu")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        R_f = numeric_canonical_form(grasp.system(), grasp.parameters()).named("controllable_internal_forces")
    res = ForceTracker(list(grasp_force_contacts(grasp, mu=mu)), "min_norm", "exact").solve(
        grasp.preload_forces(), R_f, grasp.grasp_matrix())
    return (res.f, "") if res.ok else (None, f"{res.status}: {res.detail}")


def write_report(p: Plan, out, say=None) -> list:
    """Write grasps.csv, contacts.csv and a 3-D figure of each of the ``FIGURES`` best grasps (the
    contact forces of ``contact_forces``; the preload where the optimization finds none) into the
    checked folder ``out``; returns the paths."""
    from .. import figures, files

    out = files.folder(out, "--out")
    written = [files.write(out / "grasps.csv", grasps_csv(p), "grasp table"),
               files.write(out / "contacts.csv", contacts_csv(p), "contact table")]
    for rank, c in enumerate(p.accepted[:FIGURES], 1):
        if say:
            say(f"forces and figure of grasp {rank} (sample {c.sample})")
        f, why = contact_forces(c.grasp, p.mu)
        what = "min-norm forces" if f is not None else "preload (no optimum)"  # why: in the table's terms
        path = out / f"grasp_{rank}.png"
        figures.hand_figure(c.grasp, path, obj=c.closure.obj, forces=f,
                            title=f"rank {rank}: {p.index} {c.quality:.3g}, {what}")
        written.append(path)
    return written


# -- from the human hand to the robot ------------------------------------------------------------
@dataclass
class Comparison:
    """The human hand and the Allegro hand closed on the same object along the same synergies
    (the robot's mapped through virtual spheres): the mapping, each hand's candidate (nominal
    pose) and their quality indices."""
    mapping: object
    human: object
    robot: object
    human_indices: dict
    robot_indices: dict
    objects: tuple


def frame_rotation(human: HandSetup, robot: HandSetup) -> np.ndarray:
    """R = F_r F_h^T: the robot palm frame's coordinates of the human palm frame's axes, each
    hand's frame ``HandSetup.frame`` taken onto the other's."""
    human, robot = _checked_setup(human, "human"), _checked_setup(robot, "robot")
    return robot.frame @ human.frame.T


def mapped_synergies(k: int = COMPARE_SYNERGIES):
    """(human setup, Allegro setup, SynergyMapping): the human hand's first k synergies mapped to
    the Allegro hand, the human open (``hand_setup``), the Allegro at its pre-grasp
    (``allegro_pregrasp``), the human motion turned into the Allegro's frame
    (``robots.mapping.map_synergies``)."""
    human = hand_setup("paradigmatic")
    return _mapped(human, synergy_basis(human, k, "k"), "k")


def _mapped(human: HandSetup, S, name: str):
    from ..robots.mapping import map_synergies

    if S is None:
        raise ParameterError(f"{name}: the comparison maps at least one synergy, got 0")
    robot = allegro_pregrasp()
    return human, robot, map_synergies(human.hand, S, robot.hand, robot_tips=robot.close_options["tips"],
                                       rotation=frame_rotation(human, robot))


def _indices(c, mu) -> dict:
    if c.grasp is None or c.reason:  # no grasp, or one whose contacts cannot balance every wrench
        return {name: float("nan") for name in Q.INDICES}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Q.indices(c.grasp, mu=mu)


def compare_human(kind: str, size=None, mu: float = 0.5, synergies: int = COMPARE_SYNERGIES,
                  progress: bool = True) -> Comparison:
    """Close the human hand along -S_1 and the Allegro hand, from its pre-grasp, along the same
    combination of the mapped synergies (S_r c, c the human's closing direction in synergy
    coordinates) on the same object (``kind``, ``size``: the human's default unless given), the
    human's at its nominal centre, and compute every quality index of both grasps. The robot's
    object is the human's as the mapping carries it: scaled by the radius ratio k, and placed (and
    turned) relative to the robot's virtual sphere as the human's is to the human's,
    o_r = c_r + k R (o_h - c_h)."""
    human = hand_setup("paradigmatic")
    obj_h = make_object(human, kind, size)  # checked before the mapping
    S_h = synergy_basis(human, synergies, "synergies")
    mu, progress = checks.friction(mu, "mu"), checks.flag(progress, "progress")
    human, robot, m = _mapped(human, S_h, "synergies")
    R = m.rotation
    g = np.eye(4)
    g[:3, :3] = R @ obj_h.pose[:3, :3]
    g[:3, 3] = m.robot.centre + m.scale * R @ (obj_h.pose[:3, 3] - m.human.centre)
    obj_r = make_object(robot, kind, m.scale * np.asarray(obj_h.size), g)
    c = np.linalg.lstsq(human.synergies[:, :synergies], human.direction, rcond=None)[0]
    d_r = m.S_robot @ c
    d_r = d_r / np.abs(d_r).max()  # a unit joint speed: the robot's s_max reads in rad
    out = []
    for setup, obj, d, S in ((human, obj_h, human.direction, human.synergies[:, :synergies]),
                             (robot, obj_r, d_r, m.S_robot)):
        out.append(_plan(setup, obj, d, S, 1, 0, "epsilon", mu, progress, spread=0.0, turn=0.0)[0])
    return Comparison(m, out[0], out[1], _indices(out[0], mu), _indices(out[1], mu), (obj_h, obj_r))


def comparison_table(c: Comparison) -> str:
    """Both hands' quality indices side by side, with their contacts and the mapping's scale."""
    def state(cand):
        return cand.reason or f"{len(cand.closure.contacts)} contacts ({_fingers(cand)})"

    def size(obj):
        return f"{type(obj).__name__.lower()} {np.round(obj.size, 4).tolist()} m"

    lines = [f"the human hand's first {c.mapping.S_robot.shape[1]} synergies mapped to the Allegro hand at its "
             f"pre-grasp (virtual spheres, radius ratio k = {c.mapping.scale:.4g})",
             f"  human:   {size(c.objects[0])}, {state(c.human)}",
             f"  Allegro: {size(c.objects[1])}, {state(c.robot)}",
             f"{'index':>24} {'human':>14} {'Allegro':>14}"]
    for name in Q.INDICES:
        lines.append(f"{name:>24} {c.human_indices[name]:>14.6g} {c.robot_indices[name]:>14.6g}")
    return "\n".join(lines)


def comparison_csv(c: Comparison) -> str:
    """comparison.csv: a row per index, the human's and the Allegro's value."""
    return _csv([[n, repr(float(c.human_indices[n])), repr(float(c.robot_indices[n]))] for n in Q.INDICES],
                ["index", "human", "allegro"])

