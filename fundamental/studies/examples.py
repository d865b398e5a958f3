"""The thesis grasp examples, as editable ``Grasp`` descriptions (``load(name)``)."""

from __future__ import annotations

import numpy as np

from .. import checks, models
from ..analysis.synergies import adaptive_maps
from ..checks import arguments
from ..core.tolerance import numeric_rank
from ..errors import ModelError, ParameterError
from ..robots import kinematics as K
from ..robots.hands import Chain, Grasp, GraspContact, Joint, revolute
from ..robots.urdf import UrdfHand
from ..robots.vsa import VariableStiffness


@arguments()
def precision_grasp(L=1.0, R=1.0, theta=np.pi / 3, k_q=10.0, k_c=10.0, k_sigma=10.0,
                    synergies=None, preload=((1.0, 1.0), (-1.0, 1.0))) -> Grasp:
    """Thesis 2.10.1 (IJRR 2013, 9.1): a planar two-fingered hand, each finger two links of
    length L, holding a circle of radius R with the fingertips (planar hard fingers).

    Finger 1 has joints at (0, 0) and (0, L), finger 2 at (n, 0) and (n, L), with
    n = 2 (R + L cos theta); at the reference q = 0 the second links point at angle theta
    towards the object. The object frame is at the circle centre, axes parallel to the palm;
    contact frames are aligned with the palm. ``synergies`` None: fully actuated (elastic
    joints, inputs q_r); otherwise an n_q x n_s synergy matrix with synergy stiffness k_sigma.
    """
    L, R = checks.length(L, "L"), checks.length(R, "R")
    theta = checks.real_scalar(theta, "theta", low=-np.pi, high=np.pi)
    if preload is None or preload is False or (isinstance(preload, (list, tuple)) and not preload):
        preload = None  # no preload
    else:
        preload = [tuple(f) for f in checks.real_array(preload, "preload (the two contact forces, planar)", shape=(2, 2))]
    n = 2 * (R + L * np.cos(theta))
    tip_y = L + L * np.sin(theta)
    chains = [Chain("finger1", [revolute((0.0, 0.0)), revolute((0.0, L))]),
              Chain("finger2", [revolute((n, 0.0)), revolute((n, L))])]
    contacts = [GraspContact("finger1", 1, (L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c, preload[0] if preload else None),
                GraspContact("finger2", 1, (n - L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c,
                        preload[1] if preload else None)]
    g = Grasp(chains, contacts, object_position=(n / 2, tip_y), planar=True, joint_stiffness=k_q,
              synergies=synergies, synergy_stiffness=k_sigma if synergies is not None else None,
              name="precision-grasp")
    g.object_shape = ("circle", R)
    return g


def _on_line(a, b, t):
    return tuple(np.asarray(a) + t * (np.asarray(b) - np.asarray(a)))


def _normal_frame(normal) -> float:
    """The contact-frame angle whose y axis (the planar normal) is ``normal``."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    return float(np.arctan2(-n[0], n[1]))


def _right_normal(direction) -> np.ndarray:
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return np.array([d[1], -d[0]])


@arguments()
def power_grasp(k_q=10.0, k_c=10.0, k_sigma=10.0, synergies=None, squeeze=1.0) -> Grasp:
    """Thesis 2.10.2: a square held by a two-fingered, spider-like planar hand with contacts on
    the inner phalanges as well as on the distal ones. Our geometry (the excerpt gives none):

    * the square: centre (0, 2), side 2, corners (+-1, 1) and (+-1, 3);
    * finger 1: joint 1 at (-0.25, 0); its proximal phalanx leans on the lower-left corner
      (-1, 1) and ends at joint 2 = (-1.6, 1.8); the distal phalanx leans on the upper-left
      corner (-1, 3). Finger 2 is its mirror image (x -> -x);
    * four planar hard-finger contacts at the corners, frames with the y axis along the
      phalanx's inward normal; preload: normal forces ``squeeze`` (lower) and
      squeeze * 3 / sqrt(5) (upper), a pure squeeze (G f = 0).
    """
    contacts, chains = [], []
    upper = squeeze * 3 / np.sqrt(5)
    for sign, name in ((1.0, "finger1"), (-1.0, "finger2")):
        m = np.array([sign, 1.0])  # finger 2 mirrors finger 1
        j1, c1, c2 = m * (-0.25, 0.0), m * (-1.0, 1.0), m * (-1.0, 3.0)
        j2 = np.asarray(_on_line(j1, c1, 1.8))
        chains.append(Chain(name, [revolute(tuple(j1)), revolute(tuple(j2))]))
        # finger 1's phalanges have the square on their right; mirror the normals for finger 2
        n1, n2 = m * _right_normal((c1 - j1) * m), m * _right_normal((c2 - j2) * m)
        f1, f2 = _normal_frame(n1), _normal_frame(n2)
        contacts += [GraspContact(name, 0, tuple(c1), f1, "hard_finger", k_c, (0.0, squeeze)),
                     GraspContact(name, 1, tuple(c2), f2, "hard_finger", k_c, (0.0, upper))]
    g = Grasp(chains, contacts, object_position=(0.0, 2.0), planar=True, joint_stiffness=k_q,
              synergies=synergies, synergy_stiffness=k_sigma if synergies is not None else None,
              name="power-grasp")
    g.object_shape = ("square", 1.0)
    return g


@arguments()
def active_surface_gripper(belts: str | None = "all", k_belt=10.0, synergies=None) -> Grasp:
    """The power-grasp gripper with conveyor belts on its phalanges: each belt is an extra
    input, a prismatic joint on the phalanx that slides the contact point along it (an extra
    column of J), elastic like the joints. ``belts``: "all" (on the four phalanges), "distal"
    (fingertip phalanges only) or None (the plain gripper)."""
    base = power_grasp(synergies=None)
    chains, contacts = list(base.chains), []
    for i, ct in enumerate(base.contacts):
        if belts == "all" or (belts == "distal" and ct.link == 1):
            angle = float(ct.frame)
            tangent = (np.cos(angle), np.sin(angle), 0.0)  # the contact frame's x axis: along the phalanx
            name = f"belt{i}"
            chains.append(Chain(name, [Joint("prismatic", tangent)], parent=(ct.chain, ct.link)))
            contacts.append(GraspContact(name, 0, ct.position, ct.frame, ct.model, ct.stiffness, ct.preload))
        elif belts in ("all", "distal", None):
            contacts.append(ct)
        else:
            raise ModelError(f"belts must be 'all', 'distal' or None, got {belts!r}")
    n_belts = len(chains) - len(base.chains)
    k = np.concatenate([np.full(base.n_q, float(base.joint_stiffness)), np.full(n_belts, k_belt)])
    g = Grasp(chains, contacts, object_position=base.object_position, planar=True, joint_stiffness=k,
              synergies=synergies, synergy_stiffness=10.0 if synergies is not None else None,
              name=f"gripper-{belts or 'plain'}-belts")
    g.object_shape = base.object_shape
    return g


ALLEGRO_TIPS = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")  # index, middle, ring, thumb


def _allegro_joint(hand, joint: int) -> int:
    """The velocity index of the Allegro hand's ``joint_{joint}.0``."""
    return hand.model.joints[hand.model.getJointId(f"joint_{joint}.0")].idx_v


@arguments(types={"hand": "UrdfHand"})
def allegro_closing_direction(hand) -> np.ndarray:
    """The Allegro hand's closing direction in joint space (our choice): the three flexion joints
    of index, middle and ring at 1, the thumb's four joints at 0.5."""
    d = np.zeros(hand.n_q)
    for finger in (0, 4, 8):
        for k in (1, 2, 3):
            d[_allegro_joint(hand, finger + k)] = 1.0
    for joint in (12, 13, 14, 15):
        d[_allegro_joint(hand, joint)] = 0.5
    return d


@arguments(types={"hand": "UrdfHand"})
def allegro_synergies(hand) -> np.ndarray:
    """Two postural synergies for the Allegro hand (our choice): S1 closes the fingers (the
    three flexion joints of index, middle and ring) and the thumb's two distal joints; S2
    turns the thumb into opposition (joints 12 and 13) with half a flexion of the fingers'
    proximal joints."""
    S = np.zeros((hand.n_q, 2))

    def col(joint):
        return _allegro_joint(hand, joint)
    for finger in (0, 4, 8):
        for k in (1, 2, 3):
            S[col(finger + k), 0] = 1.0
        S[col(finger + 1), 1] = 0.5
    S[col(14), 0] = S[col(15), 0] = 1.0
    S[col(12), 1] = S[col(13), 1] = 1.0
    return S


@arguments()
def allegro_sphere(k_q=1.0, k_c=1000.0, k_sigma=1.0, synergies=None, squeeze=1.0, flexion=0.5,
                   tips=ALLEGRO_TIPS, robot="allegro_right_hand") -> Grasp:
    """The Allegro right hand of example-robot-data holding a sphere with four hard-finger
    fingertip contacts. Posture: the three fingers' flexion joints at ``flexion`` (0.5 rad), thumb
    (1.2, 0.3, 0.5, 0.5). The
    sphere (our choice) is centred at the fingertips' centroid with the mean distance to it
    as radius; the contact points are the fingertip frames and their z axes the inward
    normals. The preload is the internal force (G f = 0) nearest to a 1 N squeeze on each
    normal. ``synergies``: None (fully actuated), "two" (``allegro_synergies``) or a matrix.
    Stiffnesses: k_c in N/m, k_q in N m/rad. ``tips``: the frames in contact (at least two;
    default the four fingertips); ``robot``: the right or the left hand."""
    q = np.zeros(16)
    hand = UrdfHand(robot=robot)
    tips = hand.frames(tips, "tips", least=2)  # an unknown frame is named, with the closest, before any work
    for finger in (0, 4, 8):
        for k in (1, 2, 3):
            q[hand.model.joints[hand.model.getJointId(f"joint_{finger + k}.0")].idx_v] = flexion
    for joint, value in zip((12, 13, 14, 15), (1.2, 0.3, 0.5, 0.5), strict=True):
        q[hand.model.joints[hand.model.getJointId(f"joint_{joint}.0")].idx_v] = value
    hand = UrdfHand(robot=robot, q_ref=q)
    points = np.array([hand.frame_pose(n)[:3, 3] for n in tips])
    centre = points.mean(axis=0)
    frames = [K.frame_with_z(centre - p) for p in points]
    contacts = [GraspContact(n, frame=R, model="hard_finger", stiffness=k_c) for n, R in zip(tips, frames, strict=True)]
    S = allegro_synergies(hand) if isinstance(synergies, str) and synergies == "two" else synergies
    g = Grasp(None, contacts, object_position=tuple(centre), joint_stiffness=k_q, synergies=S,
              synergy_stiffness=k_sigma if S is not None else None, name="allegro-sphere", hand=hand)
    g.squeeze(squeeze)
    g.object_shape = ("sphere", float(np.linalg.norm(points - centre, axis=1).mean()))
    return g


# Two symmetric postural synergies for the two-finger hand: the proximal joints close
# together (q1 = sigma_1, q3 = -sigma_1), the distal ones likewise (our choice; the thesis
# excerpt does not give S).
TWO_SYNERGIES = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])

@arguments()
def paradigmatic_hand(synergies=2, synergies_file=None, k_c=1000.0, k_q=1.0, k_sigma=1.0, squeeze=1.0) -> Grasp:
    """SynGrasp's 20-joint paradigmatic human hand at Santello's mean posture, holding a sphere
    with its five fingertips, actuated by the first ``synergies`` postural synergies
    (``sample_hands.paradigmatic_sphere``, whose arguments these are)."""
    from .sample_hands import paradigmatic_sphere

    return paradigmatic_sphere(synergies, synergies_file, k_c, k_q, k_sigma, squeeze)


EXAMPLES = {"precision-grasp": precision_grasp, "power-grasp": power_grasp, "allegro-sphere": allegro_sphere,
            "paradigmatic-hand": paradigmatic_hand}
# What the numbers of each example are measured in (the thesis examples are in consistent units:
# any length unit, forces in any force unit, the stiffnesses in those per length or per radian).
UNITS = {
    "default": "any consistent set: lengths in the unit of L and R, forces in one force unit, K_c in force per "
               "length, K_q in force x length per radian, angles in radians",
    "allegro-sphere": "SI: m, rad, N, N m; K_c in N/m, K_q in N m/rad, K_sigma in N m/rad",
    "paradigmatic-hand": "SI: m, rad, N, N m; K_c in N/m, K_q in N m/rad, K_sigma in N m/rad",
}
VARIANTS = {name: {"fully actuated": {}, "two synergies": {"synergies": TWO_SYNERGIES}}
            for name in ("precision-grasp", "power-grasp")}
VARIANTS["allegro-sphere"] = {"fully actuated": {}, "two synergies": {"synergies": "two"}}
VARIANTS["paradigmatic-hand"] = {"fully actuated": {"synergies": 0}, "two synergies": {"synergies": 2}}


@arguments()
def with_variable_stiffness(grasp: Grasp, gain: float | None = None, lower: float = -0.5,
                            upper: float = 2.0) -> Grasp:
    """The grasp with a variable stiffness actuator on every joint (``robots.vsa``): joint j's
    stiffness k_j + gain p_j, p_j in [lower, upper]; ``gain`` defaults to the joints' mean
    stiffness, so that p = -0.5 halves it and p = 2 triples it."""
    import dataclasses

    if gain is not None:
        gain = checks.positive(gain, "gain", high=checks.MAX_LENGTH)
    lower = checks.real_scalar(lower, "lower", low=-checks.MAX_LENGTH, high=checks.MAX_LENGTH)
    upper = checks.real_scalar(upper, "upper", low=-checks.MAX_LENGTH, high=checks.MAX_LENGTH)
    if not lower < upper:
        raise ParameterError(f"lower, upper: expected lower < upper, got {lower:g}, {upper:g}")
    if grasp.joint_stiffness is None:
        raise ModelError(f"{grasp.name}: variable stiffness joints need elastic joints")
    k = np.mean(np.diag(np.atleast_2d(grasp._stiffness(grasp.joint_stiffness, grasp.n_q, "joint stiffness"))))
    vsa = VariableStiffness(joints=(gain or k) * np.eye(grasp.n_q), lower=np.full(grasp.n_q, lower),
                            upper=np.full(grasp.n_q, upper))
    out = dataclasses.replace(grasp, variable_stiffness=vsa, name=f"{grasp.name}-vsa")
    out.object_shape = getattr(grasp, "object_shape", None)
    return out


def load(name: str, **kwargs) -> Grasp:
    """An example grasp by name (keyword arguments change its parameters).

    Raises:
        ModelError: an unknown example (with the known ones).
        ParameterError: a keyword the example does not take (with the ones it takes).
    """
    import inspect

    if not isinstance(name, str) or name not in EXAMPLES:
        raise ModelError(f"unknown example {name!r}; examples are {sorted(EXAMPLES)}")
    takes = [k for k, p in inspect.signature(EXAMPLES[name]).parameters.items()
             if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    for key in kwargs:
        checks.choice(key, f"keyword of example {name}", takes)
    return EXAMPLES[name](**kwargs)


@arguments()
def precision_grasp_symbolic(synergies=None):
    """The precision grasp with L, R, theta, k_c, k_q (and k_sigma) as SymPy symbols, without
    preload: (system, explicit parameter matrices, symbols). G and J are written from the
    geometry (the velocity of each fingertip under each joint), independently of the screw
    machinery of ``hand``; a test checks both agree on numbers."""
    import sympy as sp

    L, R, th, k_c, k_q, k_s = sp.symbols("L R theta k_c k_q k_sigma", positive=True)
    n = 2 * (R + L * sp.cos(th))
    tips = [sp.Matrix([L * sp.cos(th), L + L * sp.sin(th)]), sp.Matrix([n - L * sp.cos(th), L + L * sp.sin(th)])]
    joints = [[(0, 0), (0, L)], [(n, 0), (n, L)]]
    J = sp.zeros(4, 4)
    for f, (tip, js) in enumerate(zip(tips, joints, strict=True)):
        for k, j in enumerate(js):
            r = tip - sp.Matrix(j)
            J[2 * f:2 * f + 2, 2 * f + k] = sp.Matrix([-r[1], r[0]])  # z x r
    G = sp.Matrix([[1, 0, 1, 0], [0, 1, 0, 1], [0, -R, 0, R]])  # contacts at (-R, 0) and (R, 0)
    params = {"G": G, "J": J, "K_c": k_c * sp.eye(4), "K_q": k_q * sp.eye(4)}
    levels = ["elastic_joints"]
    if synergies is not None:
        params["S"] = sp.Matrix(synergies)
        params["K_sigma"] = k_s * sp.eye(params["S"].shape[1])
        levels += ["synergy", "elastic_synergy"]
    system = models.grasp(levels, preload=False, n_w=3)
    return system, params, {"L": L, "R": R, "theta": th, "k_c": k_c, "k_q": k_q, "k_sigma": k_s}


SYMBOLIC = {"precision-grasp": precision_grasp_symbolic}


@arguments()
def softhand_like(k_e=1.0, k_c=10.0):
    """A SoftHand-like planar hand: two fingers of three joints each (the middle joint off the
    line of the others), ONE tendon closing all six (R = [1 .8 .6 -1 -.8 -.6]), joint springs
    E = k_e I, fingertip hard-finger contacts on a circle, no preload. Returns (adaptive,
    matched soft, naive soft) grasps:

    * matched: S = S_a and K_q = (C_a + N N^T)^-1 with N a basis of ker J: the compliance
      differs from C_a only where the contacts cannot see it, so J C_s J^T = J C_a J^T;
    * naive: S = S_a and K_q = E, the springs taken as joint stiffness.
    """
    L, theta = 1.0, np.pi / 3
    n = 2 * (1.0 + L * np.cos(theta))
    tip_y = 1.0 + L * np.sin(theta)

    def finger(name, x, sign):  # joints off a line, so that the contacts leave the tendon room to move
        return Chain(name, [revolute((x, 0.0)), revolute((x - 0.2 * sign, 0.5)), revolute((x, 1.0))])
    chains = [finger("finger1", 0.0, 1), finger("finger2", n, -1)]
    contacts = [GraspContact("finger1", 2, (L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c),
                GraspContact("finger2", 2, (n - L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c)]
    R = np.array([[1.0, 0.8, 0.6, -1.0, -0.8, -0.6]])  # pulley radii shrinking towards the tips
    E = k_e * np.eye(6)
    adaptive = Grasp(chains, contacts, object_position=(n / 2, tip_y), planar=True, tendon_routing=R,
                     joint_springs=E, name="softhand-adaptive")
    J = adaptive.jacobian()
    S_a, C_a = adaptive_maps(R, E)
    N = np.linalg.svd(J)[2][numeric_rank(J):].T
    K_matched = np.linalg.inv(C_a + N @ N.T)
    K_matched = (K_matched + K_matched.T) / 2
    matched = Grasp(chains, contacts, object_position=(n / 2, tip_y), planar=True, joint_stiffness=K_matched,
                    synergies=S_a, name="softhand-soft-matched")
    naive = Grasp(chains, contacts, object_position=(n / 2, tip_y), planar=True, joint_stiffness=E,
                  synergies=S_a, name="softhand-soft-naive")
    for g in (adaptive, matched, naive):
        g.object_shape = ("circle", 1.0)
    return adaptive, matched, naive
