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

from ..errors import ModelError, ParameterError
from ..robots import kinematics as K
from ..robots.dh import dh, rot_x, rot_z, trans
from ..robots.hands import Grasp, GraspContact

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


def load_synergies(path=None) -> tuple[np.ndarray, np.ndarray]:
    """(S, q_m): the 20 x 15 synergy matrix and the 20 mean joint angles (rad), from ``path`` or
    the packaged file; refused with the field named when the file does not hold them."""
    p = Path(path) if path is not None else SYNERGY_FILE
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise ParameterError(f"synergies file {p}: cannot be read as JSON ({e})") from None
    if not isinstance(data, dict):
        raise ParameterError(f"synergies file {p}: expected an object with fields S and qm")
    S = np.asarray(data.get("S", data.get("S_santello_20x15")), dtype=float)
    qm = np.asarray(data.get("qm"), dtype=float).ravel()
    if S.ndim != 2 or S.shape[0] != 20 or S.shape[1] < 1 or not np.all(np.isfinite(S)):
        raise ParameterError(f"synergies file {p}: S must be 20 x n_s finite numbers, got shape {S.shape}")
    if qm.shape != (20,) or not np.all(np.isfinite(qm)):
        raise ParameterError(f"synergies file {p}: qm must hold 20 finite joint angles, got shape {qm.shape}")
    return S, qm


def paradigmatic_chains(q_ref=None) -> list:
    """The paradigmatic hand's five fingers as chains (standard DH), at ``q_ref`` (20 angles,
    thumb first; default zeros)."""
    q_ref = np.zeros(20) if q_ref is None else np.asarray(q_ref, dtype=float)
    chains = []
    for k, name in enumerate(FINGERS):
        lengths, (x, y), alphas = _PARADIGMATIC[name]
        rows = [[alphas[0], 0.0, 0.0, 0.0]] + [[alphas[i + 1], a, 0.0, 0.0] for i, a in enumerate(lengths)]
        chains.append(dh(name, rows, base=trans(x, y) @ rot_z(np.pi / 2), q_ref=q_ref[4 * k:4 * k + 4]))
    return chains


def three_fingered_chains(q_ref=None, radius=0.05, length=0.05) -> list:
    """A three-fingered gripper (Barrett-like, our layout): three fingers at 120 degrees on a circle
    of ``radius`` in the palm plane, each pointing up (+z); the first has two flexion joints, the
    other two a spread joint about the palm normal first. Links of ``length``."""
    q_ref = np.zeros(8) if q_ref is None else np.asarray(q_ref, dtype=float)
    chains, at = [], 0
    for k, angle in enumerate((0.0, 2 * np.pi / 3, -2 * np.pi / 3)):
        # the finger's frame: x up the finger, z along the flexion axis (tangent to the circle)
        base = rot_z(angle) @ trans(radius) @ rot_z(np.pi / 2) @ rot_x(np.pi / 2) @ rot_z(np.pi / 2)
        rows = [[0.0, length, 0.0, 0.0], [0.0, length, 0.0, 0.0]]
        if k:
            rows = [[-np.pi / 2, 0.0, 0.0, 0.0]] + rows
            base = base @ rot_x(np.pi / 2)
        n = len(rows)
        chains.append(dh(f"finger{k + 1}", rows, base=base, q_ref=q_ref[at:at + n]))
        at += n
    return chains


def modular_chains(fingers: int = 3, modules: int = 3, length: float = 0.03, spacing: float = 0.04,
                   q_ref=None) -> list:
    """A modular hand (SynGrasp's modular hand, our layout): ``fingers`` identical fingers in a row
    along x, ``spacing`` apart, each ``modules`` identical flexion modules of ``length`` about x,
    pointing up (+z) at q = 0 and curling towards +y as they flex."""
    if not (isinstance(fingers, int) and fingers >= 1 and isinstance(modules, int) and modules >= 1):
        raise ModelError(f"modular hand: at least one finger of at least one module, got {fingers}, {modules}")
    q_ref = np.zeros(fingers * modules) if q_ref is None else np.asarray(q_ref, dtype=float)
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


def fingertip_sphere_grasp(chains, name, k_c=1000.0, k_q=1.0, synergies=None, k_sigma=1.0,
                           squeeze=1.0) -> Grasp:
    """Hard-finger contacts at the fingertips on the sphere centred at their centroid (its radius
    the mean distance), z axes along the inward normals; the preload the internal force (G f = 0)
    nearest to ``squeeze`` along each normal."""
    tips = [_tip(c) for c in chains]
    centre = np.mean(tips, axis=0)
    contacts = [GraspContact(c.name, len(c.joints) - 1, tuple(p), K.frame_with_z(centre - p), "hard_finger", k_c)
                for c, p in zip(chains, tips, strict=True)]
    g = Grasp(chains, contacts, object_position=tuple(centre), joint_stiffness=k_q, synergies=synergies,
              synergy_stiffness=k_sigma if synergies is not None else None, name=name)
    g.squeeze(squeeze)
    g.object_shape = ("sphere", float(np.mean([np.linalg.norm(p - centre) for p in tips])))
    return g


def paradigmatic_sphere(synergies: int = 2, synergies_file=None, k_c: float = 1000.0, k_q: float = 1.0,
                        k_sigma: float = 1.0, squeeze: float = 1.0) -> Grasp:
    """The paradigmatic hand at Santello's mean posture holding a sphere with its five fingertips,
    actuated by the first ``synergies`` postural synergies (0: fully actuated)."""
    S, qm = load_synergies(synergies_file)
    if not (isinstance(synergies, (int, np.integer)) and 0 <= synergies <= S.shape[1]):
        raise ModelError(f"paradigmatic-hand: synergies is a count from 0 to {S.shape[1]}, got {synergies!r}")
    chains = paradigmatic_chains(qm)
    return fingertip_sphere_grasp(chains, "paradigmatic-hand", k_c, k_q, S[:, :synergies] if synergies else None,
                                  k_sigma, squeeze)
