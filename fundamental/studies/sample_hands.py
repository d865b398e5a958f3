"""Sample hands described by Denavit-Hartenberg tables (``robots.dh``): the 20-joint paradigmatic
human hand with Santello's postural synergies, a three-fingered gripper, a modular hand, and the
fingertip grasp of a sphere that makes each of them an example. (The underactuated sample is
``examples.softhand_like``: one tendon through every joint, adaptive synergies.)

The paradigmatic hand has SynGrasp's dimensions (Gabiccini, Bicchi, Prattichizzo, Malvezzi,
Autonomous Robots 2011): five fingers of four joints (thumb, index, middle, ring, little; each an
abduction and three flexions), in metres. Its postural synergies and mean posture are the
principal components of Santello, Flanders and Soechting (1998) as SynGrasp ships them, read at
run time from ``fundamental/data/human_hand_synergies.json`` (GNU GPL v3, with its NOTICE) or
from a user's file in the same format.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import check_values, stiffness_matrix
from ..errors import ParameterError
from ..robots import kinematics as K
from ..robots.closing import MAX_SQUEEZE
from ..robots.dh import dh, rot_z, trans
from ..robots.hands import Chain, Grasp, GraspContact

SYNERGY_FILE = Path(__file__).resolve().parents[1] / "data" / "human_hand_synergies.json"
FINGERS = ("thumb", "index", "middle", "ring", "little")

# (phalanx lengths in m, base position in the palm frame) per finger; the thumb's middle joint
# turns its last two phalanges out of the flexion plane (alpha = pi/2), as SynGrasp's does
_PARADIGMATIC = {
    "thumb": ((0.025, 0.015, 0.010), (-0.037, 0.045), (-np.pi / 2, 0.0, np.pi / 2, 0.0)),
    "index": ((0.037, 0.030, 0.015), (-0.024, 0.073), (-np.pi / 2, 0.0, 0.0, 0.0)),
    "middle": ((0.040, 0.035, 0.017), (-0.008, 0.073), (-np.pi / 2, 0.0, 0.0, 0.0)),
    "ring": ((0.037, 0.030, 0.015), (0.008, 0.073), (-np.pi / 2, 0.0, 0.0, 0.0)),
    "little": ((0.027, 0.025, 0.010), (0.024, 0.073), (-np.pi / 2, 0.0, 0.0, 0.0)),
}


#: a synergies file is a few kilobytes (20 x 20 numbers); far more is not one
MAX_SYNERGY_FILE_BYTES = 1 << 20
#: the most fingers and modules a modular hand has (each module a joint of the grasp)
MAX_FINGERS, MAX_MODULES = 100, 100


@arguments()
def load_synergies(path=None) -> tuple[np.ndarray, np.ndarray]:
    """(S, q_m): the 20 x n_s synergy matrix (1 <= n_s <= 20) and the 20 mean joint angles (rad),
    from ``path`` or the packaged file.

    Raises:
        ParameterError: starting with ``synergies_file`` and the path: not a readable file of at
            most ``MAX_SYNERGY_FILE_BYTES``, not JSON, or without the fields: S (20 rows of
            finite reals at most ``checks.MAX_MAGNITUDE`` in magnitude: booleans, text and
            nulls refused, not converted) and qm (20 angles in rad within one turn, at most 2 pi in magnitude,
            a row or a column).
    """
    p = SYNERGY_FILE if path is None else checks.reading_file(path, "synergies_file",
                                                              max_bytes=MAX_SYNERGY_FILE_BYTES)
    what = f"synergies_file {p}"
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as e:
        raise ParameterError(f"{what}: cannot be read as JSON ({e})") from None
    if not isinstance(data, dict):
        raise ParameterError(f"{what}: expected an object with fields S and qm, got {type(data).__name__}")
    S = checks.real_array(data.get("S", data.get("S_santello_20x15")), f"{what}: S", shape=(20, None))
    check_values(f"{what}: S", S, False)
    qm = checks.real_array(data.get("qm"), f"{what}: qm", ndim=(1, 2))
    if qm.shape not in ((20,), (20, 1)):  # SynGrasp writes the mean posture as a column
        raise ParameterError(f"{what}: qm: expected shape (20,) or (20, 1), got {qm.shape}")
    qm = qm.ravel()
    for i, angle in enumerate(qm):  # a posture turns a joint less than a turn: more is degrees, or no posture
        checks.real_scalar(angle, f"{what}: qm[{i}] (rad)", low=-2 * np.pi, high=2 * np.pi)
    checks.count(S.shape[1], f"{what}: S, its number of synergies", least=1, most=20)
    return S, qm


def _q_ref(q_ref, n: int) -> np.ndarray:
    return np.zeros(n) if q_ref is None else checks.real_array(q_ref, "q_ref", shape=(n,))


@arguments()
def paradigmatic_chains(q_ref=None) -> list:
    """The paradigmatic hand's five fingers as chains (standard DH), at ``q_ref`` (20 angles,
    thumb first; default zeros)."""
    q_ref = _q_ref(q_ref, 20)
    chains = []
    for k, name in enumerate(FINGERS):
        lengths, (x, y), alphas = _PARADIGMATIC[name]
        rows = [[alphas[0], 0.0, 0.0, 0.0]] + [[alphas[i + 1], a, 0.0, 0.0] for i, a in enumerate(lengths)]
        chains.append(dh(name, rows, base=trans(x, y) @ rot_z(np.pi / 2), q_ref=q_ref[4 * k:4 * k + 4]))
    return chains


def _frame(x, y, z, origin) -> np.ndarray:
    """The homogeneous frame of axes ``x``, ``y``, ``z`` (a right-handed triad) at ``origin``."""
    g = np.eye(4)
    g[:3, 0], g[:3, 1], g[:3, 2], g[:3, 3] = x, y, z, origin
    return g


@arguments()
def three_fingered_chains(q_ref=None, radius=0.05, length=0.05) -> list:
    """A three-fingered gripper (Barrett-like, our layout): three fingers at 120 degrees on a circle
    of ``radius`` in the palm plane, each pointing up (+z); the first has two flexion joints, the
    other two a spread joint about the palm normal first. Links of ``length``. The flexion axes are
    tangent to the circle: a positive flexion turns the finger inward, toward the palm's centre
    (the z axis); the spread turns a finger about its own base's vertical."""
    q_ref = _q_ref(q_ref, 8)
    radius, length = checks.length(radius, "radius"), checks.length(length, "length")
    up = np.array([0.0, 0.0, 1.0])
    chains, at = [], 0
    for k, angle in enumerate((0.0, 2 * np.pi / 3, -2 * np.pi / 3)):
        inward = -np.array([np.cos(angle), np.sin(angle), 0.0])
        axis = np.cross(up, inward)  # tangent to the circle; positive about it turns up toward inward
        origin = -radius * inward
        if k:  # the spread about the palm normal (frame 0: z up); then x_1 inward, z_1 the flexion
            # axis (alpha = -pi/2), and the finger's first link turned up by theta_2 = -pi/2
            base = _frame(inward, axis, up, origin)
            rows = [[-np.pi / 2, 0.0, 0.0, 0.0], [0.0, length, -np.pi / 2, 0.0], [0.0, length, 0.0, 0.0]]
        else:  # the finger's frame: x up the finger, y inward, z along the flexion axis
            base = _frame(up, inward, axis, origin)
            rows = [[0.0, length, 0.0, 0.0], [0.0, length, 0.0, 0.0]]
        n = len(rows)
        chains.append(dh(f"finger{k + 1}", rows, base=base, q_ref=q_ref[at:at + n]))
        at += n
    return chains


@arguments()
def modular_chains(fingers: int = 3, modules: int = 3, length: float = 0.03, spacing: float = 0.04,
                   q_ref=None) -> list:
    """A modular hand (SynGrasp's modular hand, our layout): ``fingers`` identical fingers in a row
    along x, ``spacing`` apart, each ``modules`` identical flexion modules of ``length`` about x,
    pointing up (+z) at q = 0 and curling towards +y as they flex."""
    fingers = checks.count(fingers, "fingers", least=1, most=MAX_FINGERS)
    modules = checks.count(modules, "modules", least=1, most=MAX_MODULES)
    length, spacing = checks.length(length, "length"), checks.length(spacing, "spacing")
    q_ref = _q_ref(q_ref, fingers * modules)
    # the finger's frame: x (the links) up, z (the flexion axis) along -x
    turn = np.array([[0.0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])
    out = []
    for k in range(fingers):
        frame = trans((k - (fingers - 1) / 2) * spacing) @ turn
        out.append(dh(f"finger{k + 1}", [[0.0, length, 0.0, 0.0]] * modules, base=frame,
                      q_ref=q_ref[k * modules:(k + 1) * modules]))
    return out


def _tip(chain) -> np.ndarray:
    """The fingertip at the chain's reference posture (palm frame)."""
    _, g = K.spatial_jacobian([j.screw(False) for j in chain.joints], chain.q_ref)
    return (g @ np.append(chain.points[-1], 1.0))[:3]


@arguments()
def fingertip_sphere_grasp(chains, name, k_c=1000.0, k_q=1.0, synergies=None, k_sigma=1.0,
                           squeeze=1.0) -> Grasp:
    """Hard-finger contacts at the fingertips on the sphere centred at their centroid (its radius
    the mean distance), z axes along the inward normals; the preload the internal force (G f = 0)
    nearest to ``squeeze`` along each normal.

    Raises:
        ParameterError: chains that are not at least two chains with link points (robots.dh), a
            name that is not text, a stiffness that is not a number, a diagonal or an SPD matrix,
            synergies that are not (n_q, n_s) reals, a squeeze that is not a finite number.
    """
    if (not isinstance(chains, (list, tuple)) or len(chains) < 2
            or not all(isinstance(c, Chain) and c.points is not None for c in chains)):
        raise ParameterError("chains: expected a list of at least two Chains with their link points (robots.dh)")
    name = checks.text(name, "name")
    n_q = sum(len(c.joints) for c in chains)
    stiffness_matrix(k_c, 3, "k_c")
    stiffness_matrix(k_q, n_q, "k_q")
    if synergies is not None:
        synergies = checks.real_array(synergies, "synergies", shape=(n_q, None))
        checks.count(synergies.shape[1], "synergies, their number", least=1, most=n_q)
        stiffness_matrix(k_sigma, synergies.shape[1], "k_sigma")
    squeeze = checks.real_scalar(squeeze, "squeeze", low=-MAX_SQUEEZE, high=MAX_SQUEEZE)
    tips = [_tip(c) for c in chains]
    centre = np.mean(tips, axis=0)
    contacts = [GraspContact(c.name, len(c.joints) - 1, tuple(p), K.frame_with_z(centre - p), "hard_finger", k_c)
                for c, p in zip(chains, tips, strict=True)]
    g = Grasp(chains, contacts, object_position=tuple(centre), joint_stiffness=k_q, synergies=synergies,
              synergy_stiffness=k_sigma if synergies is not None else None, name=name)
    g.squeeze(squeeze)
    g.object_shape = ("sphere", float(np.mean([np.linalg.norm(p - centre) for p in tips])))
    return g


@arguments()
def paradigmatic_sphere(synergies: int = 2, synergies_file=None, k_c: float = 1000.0, k_q: float = 1.0,
                        k_sigma: float = 1.0, squeeze: float = 1.0) -> Grasp:
    """The paradigmatic hand at Santello's mean posture holding a sphere with its five fingertips,
    actuated by the first ``synergies`` postural synergies (0: fully actuated)."""
    S, qm = load_synergies(synergies_file)
    synergies = checks.count(synergies, "synergies", least=0, most=S.shape[1])
    chains = paradigmatic_chains(qm)
    return fingertip_sphere_grasp(chains, "paradigmatic-hand", k_c, k_q, S[:, :synergies] if synergies else None,
                                  k_sigma, squeeze)
