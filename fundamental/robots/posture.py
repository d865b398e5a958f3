"""From the posture to the blocks of the FGE or the FLME, as CasADi expressions.

``grasp_blocks(grasp)`` and ``humanoid_blocks(stance)`` give a ``PostureBlocks``: the blocks
(G, J, Q, U, ...) as CasADi SX expressions of the posture inputs, which ``codegen.generate``
composes with a canonical form's lowering into one C function (docs/theory/posture.md).

* A grasp's inputs are the joint angles ``q``, the object pose ``object`` (x, y, z and the
  quaternion x y z w; planar: x, y, angle) and the contact forces ``f_0`` (contact frames). The
  contact frames ride on their links: at posture q a contact frame is its link's pose times the
  frame's placement on the link at the grasp's reference, and the object contact frames
  coincide with it there. J = B^T Ad_{g_{c a}} J^s(q); Q = d(J^T f_0)/dq with the object
  contact frames held; U = d(J^T f_0)/du with them moving with the object.
* A humanoid's inputs are the base pose ``base`` (pinocchio's free-flyer configuration: x, y,
  z, quaternion x y z w), the joint angles ``q`` and the contact forces ``f_0`` (world axes at
  the contact points). Its blocks are those of ``robots.humanoid.Stance``: with F = J_c^T f_0 +
  g, [U_b Q_b; U Q] = dF/d(u, q) on the configuration manifold.

Every derivative is CasADi's algorithmic differentiation along a tangent perturbation
(``symbolic.perturbed``), never a finite difference. ``numeric(values)`` computes the same
blocks the way the rest of the toolkit does (pinocchio and the screws), for checks and for the
generated test program.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ModelError, ParameterError
from . import embedded
from . import kinematics as K
from . import symbolic as S
from .hands import ChainSet, Grasp, rot_z
from .urdf import UrdfHand

QUATERNION_MIN = 1e-6  # a pose's quaternion is normalized (in C too); one this short defines no rotation


@dataclass(frozen=True)
class PostureInput:
    """An input of the posture function: its name, length and meaning; ``quaternion``: where a
    pose's quaternion sits in it (normalized where it is used, so it must not vanish)."""
    name: str
    rows: int
    meaning: str
    quaternion: tuple | None = None  # (start, stop)


@dataclass
class PostureBlocks:
    """Blocks as CasADi expressions of posture inputs, with the numeric path beside them.

    ``parameters`` are the model's other parameters (stiffnesses, synergies) at the reference:
    inputs of the generated evaluator that the posture does not change.
    """
    kind: str  # grasp | humanoid
    inputs: list
    symbols: list
    blocks: dict
    meanings: dict
    reference: dict
    parameters: dict
    numeric_path: object = dataclasses.field(repr=False, default=None)
    source: object = dataclasses.field(repr=False, default=None)  # the Grasp or Stance it was made from
    _functions: dict = dataclasses.field(repr=False, default_factory=dict)

    @property
    def names(self) -> list:
        """The input names, in order."""
        return [i.name for i in self.inputs]

    # -- what a generated folder needs of the robot (codegen reads these, not the robot) ----------
    def joint_names(self) -> list:
        """The names of q's entries, in order (``embedded.joint_names``)."""
        return embedded.joint_names(self.source) if self.source is not None else []

    def contact_layout(self) -> list:
        """The contacts in the order of f (``embedded.contact_layout``)."""
        return embedded.contact_layout(self.source) if self.source is not None else []

    def force_options(self, inputs, mu=None, f_min=None, torsion=None, f_max=None, objective=None) -> dict:
        """What the force stage reads of these kinematics, checked before any work: the
        equilibrium block, the reference R_f maps from the canonical form's ``inputs``, a grasp's
        friction (``embedded.force_options``)."""
        if self.source is None:
            raise ModelError("forces: these kinematics carry no Grasp or Stance (their contacts are unknown)")
        return embedded.force_options(self.source, tuple(inputs), mu, f_min, torsion, f_max, objective)

    def force_problem(self, n_f: int, objective: str, cone: str, facets: int, **friction):
        """The force stage's problem for the contacts (``embedded.force_problem``; ``friction``:
        a grasp's mu, f_min, torsion, f_max from ``force_options``)."""
        return embedded.force_problem(self.source, n_f, objective, cone, facets, **friction)

    def function(self, blocks=None) -> ca.Function:
        """The CasADi function of the posture inputs to the chosen blocks (default all), made once
        per choice (eliminating common subexpressions costs a second on TALOS)."""
        blocks = tuple(self.blocks) if blocks is None else tuple(blocks)
        if blocks not in self._functions:
            # common subexpressions shared: the contact Jacobians repeat the forward kinematics
            self._functions[blocks] = ca.Function(f"{self.kind}_blocks", self.symbols,
                                                  [self.blocks[b] for b in blocks], self.names, list(blocks),
                                                  {"cse": True})
        return self._functions[blocks]

    def values(self, **given) -> dict:
        """The reference inputs with those given replaced, each checked for length and finiteness."""
        unknown = sorted(set(given) - set(self.names))
        if unknown:
            raise ParameterError(f"unknown posture input(s) {unknown}; inputs are {self.names}")
        out = dict(self.reference)
        for i in self.inputs:
            if i.name in given:
                v = checks.real_array(given[i.name], f"posture input {i.name}", finite=False).ravel()
                if v.shape != (i.rows,) or not np.all(np.isfinite(v)):
                    raise ParameterError(f"posture input {i.name} ({i.meaning}): expected {i.rows} finite "
                                         f"values, got shape {np.shape(given[i.name])}"
                                         f"{'' if v.shape != (i.rows,) else ' with a non-finite value'}")
                if i.quaternion and not np.linalg.norm(v[slice(*i.quaternion)]) > QUATERNION_MIN:
                    raise ParameterError(f"posture input {i.name} ({i.meaning}): the quaternion "
                                         f"{v[slice(*i.quaternion)].tolist()} is (near) zero: no rotation")
                out[i.name] = v
        return out

    def __call__(self, **given) -> dict:
        """The blocks at these inputs, evaluated through CasADi (in Python)."""
        v = self.values(**given)
        res = self.function()(**{n: v[n] for n in self.names})
        return {b: np.array(res[b]) for b in self.blocks}

    def model_at(self, **given):
        """The ``Grasp`` or ``Stance`` at these inputs, built numerically (pinocchio, the screws)."""
        return self.numeric_path(self.values(**given))

    def numeric(self, **given) -> dict:
        """The blocks at these inputs by the toolkit's numeric path (pinocchio, screws), and
        the other parameters: the ``params`` of the canonical form at that posture."""
        import warnings

        model = self.model_at(**given)
        if self.kind == "humanoid":
            return model.params("elastic", True, True)  # K_c and K_q included
        with warnings.catch_warnings():  # a posture may be singular: checks compare numbers, not ranks
            warnings.simplefilter("ignore")
            return model.parameters(preload="Q" in self.blocks)


    def evaluator_params(self, names, **given) -> dict:
        """The params of a posture evaluator whose inputs are ``names`` (``ev.inputs``' names):
        the posture inputs at these values as columns (n x 1), the other inputs from
        ``parameters`` (the posture does not change them)."""
        v = self.values(**given)
        unknown = sorted(set(names) - set(v) - set(self.parameters))
        if unknown:
            raise ParameterError(f"evaluator inputs {unknown} are neither posture inputs {self.names} nor "
                                 f"parameters {sorted(self.parameters)} of these kinematics")
        return {n: v[n].reshape(-1, 1) if n in v else self.parameters[n] for n in names}


# -- grasps ------------------------------------------------------------------------------------
class HandLinks:
    """Link poses of a grasp's hand: CasADi (symbolic q) and numeric, and each contact frame's
    placement on its link (from the grasp's reference)."""

    def __init__(self, grasp: Grasp):
        self.hand = grasp.hand
        if isinstance(self.hand, UrdfHand):
            if self.hand.path is None:
                raise ModelError("posture kinematics need the URDF as a file (the hand was built from an XML string)")
            self.urdf = S.UrdfKinematics(self.hand.path, self.hand.joint_names)
        elif not isinstance(self.hand, ChainSet):
            raise ModelError(f"posture kinematics: unknown hand type {type(self.hand).__name__}")
        q0 = grasp.q_ref
        self.on_link = [K.inverse(self.hand.link_pose(ct, q0)) @ g
                        for ct, g in zip(grasp.contacts, grasp._object_contact_frames(), strict=True)]

    def pose(self, ct, q):
        """The contact's link pose, a CasADi expression of q."""
        if isinstance(self.hand, UrdfHand):
            return self.urdf.pose(ct.chain, ca.DM.eye(4), q)
        idx, screws = self.hand.path(ct)
        return S.product_of_exponentials(screws, [q[int(k)] for k in idx])


def contact_rows(B, L, g_co, d1):
    """B^T Ad_{g_{c a}} J^s: the link's spatial Jacobian (from its pose L(q + d1)) seen in the
    object contact frame g_co (the point of the link at the frame's origin, the frame's axes)."""
    R_L, p_L = L[:3, :3], L[:3, 3]
    w = S.angular_jacobian(R_L, d1)
    v = ca.jacobian(p_L, d1) + S.hat(p_L) @ w  # spatial twist: v = pdot - w x p, the velocity at the origin
    R, p = g_co[:3, :3], g_co[:3, 3]
    return ca.DM(B.T) @ ca.vertcat(R.T @ (v - S.hat(p) @ w), R.T @ w)


def _at_zero(expr, *symbols):
    """The expression with the perturbations set to zero."""
    return ca.substitute(expr, ca.vertcat(*symbols), ca.DM.zeros(sum(s.numel() for s in symbols)))


def grasp_blocks(grasp: Grasp) -> PostureBlocks:
    """G, J and (with preload) Q, U, Sigma of a grasp as CasADi expressions of (q, object, f_0)."""
    links, n_q, planar = HandLinks(grasp), grasp.n_q, grasp.planar
    q, f0 = ca.SX.sym("q", n_q), ca.SX.sym("f_0", grasp.n_c)
    obj = ca.SX.sym("object", 3 if planar else 7)
    d1, d2, u = ca.SX.sym("d1", n_q), ca.SX.sym("d2", n_q), ca.SX.sym("u", 6)
    g_ao = S.planar_pose(obj) if planar else S.quaternion_pose(obj)
    moved = g_ao @ (ca.DM.eye(4) + S.twist_hat(u)) @ S.inverse(g_ao)  # the object's motion u (first order)
    rows, G = [], []
    for ct, B, on_link in zip(grasp.contacts, grasp.B, links.on_link, strict=True):
        g_ac = links.pose(ct, q) @ ca.DM(on_link)  # the contact frame at posture q
        rows.append(contact_rows(B, links.pose(ct, q + d2 + d1), moved @ g_ac, d1))
        Gi = S.adjoint(S.inverse(g_ac) @ g_ao).T @ ca.DM(B)
        G.append(ca.DM(K.PLANAR.T) @ Gi if planar else Gi)
    J_all = _at_zero(ca.vertcat(*rows), d1)
    J = _at_zero(J_all, d2, u)
    blocks = {"G": ca.horzcat(*G), "J": J}
    if grasp.has_preload:
        tau = J_all.T @ f0
        blocks["Q"] = _at_zero(ca.jacobian(tau, d2), d2, u)
        U = _at_zero(ca.jacobian(tau, u), d2, u)
        blocks["U"] = U @ ca.DM(K.PLANAR) if planar else U
        if grasp.synergies is not None and grasp.tendon_routing is None:
            n_s = np.asarray(grasp.synergies).shape[1]
            if grasp.synergy_derivative is not None:
                raise ModelError("posture kinematics: a configuration-dependent synergy matrix (synergy_derivative) "
                                 "is not supported; give a constant S")
            blocks["Sigma"] = ca.SX.zeros(n_s, n_s)
        if grasp.load == "world":
            blocks["W"] = _load_term(-blocks["G"] @ f0, planar)
    params = grasp.parameters()
    if grasp.variable_stiffness is not None:
        blocks.update(_stiffness_terms(grasp, params, J.T @ f0))
    rest = {k: v for k, v in params.items() if k not in blocks}
    inputs = [PostureInput("q", n_q, "joint angles (rad, or m for prismatic joints), in the hand's joint order"),
              PostureInput("object", 3 if planar else 7, "object pose in the palm frame: x, y, angle (planar)"
                           if planar else "object pose in the palm frame: x, y, z, quaternion x y z w",
                           None if planar else (3, 7)),
              PostureInput("f_0", grasp.n_c, "reference contact forces, hand on object, in the contact frames (N)")]
    reference = {"q": grasp.q_ref.copy(), "object": _object_values(grasp), "f_0": grasp.preload_forces()}
    meanings = {"G": "grasp matrix", "J": "hand Jacobian", "Q": "preload term d(J^T f_0)/dq",
                "U": "preload term d(J^T f_0)/du", "Sigma": "synergy preload term (zero: constant S)",
                "W": "world-fixed load term d(w_0)/du, w_0 = -G f_0", "P_q": "stiffness inputs' joint torques",
                "P_sigma": "stiffness inputs' synergy forces"}
    return PostureBlocks("grasp", inputs, [q, obj, f0], blocks, {b: meanings[b] for b in blocks}, reference, rest,
                         lambda v: grasp_at(grasp, links, v), source=grasp)


def _load_term(w0, planar: bool):
    """W = [[0, hat(f_0)], [0, hat(m_0)]] of the reference load w_0 (``Grasp.load_term``)."""
    w = ca.DM(K.PLANAR) @ w0 if planar else w0
    W = ca.vertcat(ca.horzcat(ca.DM.zeros(3, 3), S.hat(w[:3])), ca.horzcat(ca.DM.zeros(3, 3), S.hat(w[3:])))
    return ca.DM(K.PLANAR.T) @ W @ ca.DM(K.PLANAR) if planar else W


def _stiffness_terms(grasp: Grasp, params: dict, tau0) -> dict:
    """P_q, P_sigma at the posture's torques tau_0 = J^T f_0 (``Grasp._stiffness_terms``)."""
    vsa, out = grasp.variable_stiffness, {}
    if "K_q" in params:
        dq = ca.DM(np.linalg.inv(params["K_q"])) @ tau0
        out["P_q"] = (ca.DM(vsa.joints) if vsa.joints is not None else ca.DM.zeros(grasp.n_q, vsa.n_p)) * \
            ca.repmat(dq, 1, vsa.n_p)
    if "K_sigma" in params:
        ds = ca.DM(np.linalg.solve(params["K_sigma"], params["S"].T)) @ tau0
        A = vsa.synergies if vsa.synergies is not None else np.zeros((params["S"].shape[1], vsa.n_p))
        out["P_sigma"] = ca.DM(A) * ca.repmat(ds, 1, vsa.n_p)
    return out


def _object_values(grasp: Grasp) -> np.ndarray:
    g = grasp.object_pose()
    if grasp.planar:
        return np.array([g[0, 3], g[1, 3], np.arctan2(g[1, 0], g[0, 0])])
    import pinocchio as pin

    return np.concatenate([g[:3, 3], pin.Quaternion(g[:3, :3]).coeffs()])


def _pose_of(values: np.ndarray, planar: bool) -> np.ndarray:
    if planar:
        return K.pose(rot_z(values[2]), [values[0], values[1], 0.0])
    import pinocchio as pin

    quat = values[3:7] / np.linalg.norm(values[3:7])
    return K.pose(pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix(), values[:3])


def grasp_at(grasp: Grasp, links: HandLinks, v: dict) -> Grasp:
    """The grasp at posture v["q"], object pose v["object"] and preload v["f_0"]: contact frames
    carried by their links, computed numerically (pinocchio or the screws)."""
    hand = grasp.hand.at(v["q"])
    contacts, at = [], 0
    for ct, B, on_link in zip(grasp.contacts, grasp.B, links.on_link, strict=True):
        g = grasp.hand.link_pose(ct, v["q"]) @ on_link
        n = B.shape[1]
        contacts.append(dataclasses.replace(ct, position=tuple(g[:3, 3]), frame=g[:3, :3],
                                            preload=tuple(v["f_0"][at:at + n])))
        at += n
    g_ao = _pose_of(v["object"], grasp.planar)
    chains = hand.chains if isinstance(hand, ChainSet) else grasp.chains
    return dataclasses.replace(grasp, chains=chains, contacts=contacts, object_position=tuple(g_ao[:3, 3]),
                               object_frame=g_ao[:3, :3], hand=hand)


# -- humanoids ---------------------------------------------------------------------------------
def humanoid_blocks(stance) -> PostureBlocks:
    """G_b, J, Q, U, Q_b, U_b, J_g, J_gb of a stance as CasADi expressions of (base, q, f_0)."""
    robot = stance.robot
    model = robot.model
    if any(model.joints[j].nq != 1 or model.joints[j].nv != 1 for j in range(2, model.njoints)):
        raise ModelError("posture kinematics: only revolute and prismatic joints after the free flyer")
    kin = S.UrdfKinematics(robot.urdf_path, [model.names[j] for j in range(2, model.njoints)])
    nv, n_q = model.nv, robot.n_q
    base, q, f0 = ca.SX.sym("base", 7), ca.SX.sym("q", n_q), ca.SX.sym("f_0", stance.n_c)
    d1, d2 = ca.SX.sym("d1", nv), ca.SX.sym("d2", nv)
    H = S.perturbed(S.perturbed(S.quaternion_pose(base), d2[:6]), d1[:6])
    s = q + d2[6:] + d1[6:]
    rows = []
    for c in stance.contacts:
        g = kin.pose(c.frame, H, s)
        point = g[:3, :3] @ ca.DM(np.asarray(c.offset, dtype=float)) + g[:3, 3]
        rows.append(ca.DM(c.selection) @ ca.vertcat(ca.jacobian(point, d1), S.angular_jacobian(g[:3, :3], d1)))
    gravity = robot.model.gravity.linear
    com = kin.com(H, s)
    g_gen = ca.jacobian(-kin.mass * ca.dot(ca.DM(gravity), com), d1).T  # pinocchio's generalized gravity
    J_c = _at_zero(ca.vertcat(*rows), d1)
    F = J_c.T @ f0 + _at_zero(g_gen, d1)
    dF = _at_zero(ca.jacobian(F, d2), d2)
    J_c0, J_com = _at_zero(J_c, d2), _at_zero(ca.jacobian(com, d1), d1, d2)
    blocks = {"G_b": J_c0[:, :6].T, "J": J_c0[:, 6:], "Q": dF[6:, 6:], "U": dF[6:, :6], "Q_b": dF[:6, 6:],
              "U_b": dF[:6, :6], "J_g": J_com[:, 6:], "J_gb": J_com[:, :6]}
    meanings = {"G_b": "base grasp matrix", "J": "joint contact Jacobian", "Q": "geometric and gravity term dF/dq "
                "(joints)", "U": "geometric and gravity term dF/du (joints)", "Q_b": "geometric and gravity term "
                "dF/dq (base)", "U_b": "geometric and gravity term dF/du (base)", "J_g": "CoM Jacobian (joints)",
                "J_gb": "CoM Jacobian (base)"}
    inputs = [PostureInput("base", 7, "base pose in the world: x, y, z, quaternion x y z w (pinocchio's free flyer)",
                           (3, 7)),
              PostureInput("q", n_q, "joint angles (rad), in pinocchio's joint order"),
              PostureInput("f_0", stance.n_c, "reference contact forces, robot on the environment, world axes (N)")]
    reference = {"base": robot.q[:7].copy(), "q": robot.q[7:].copy(), "f_0": stance.f0.copy()}
    rest = {k: v for k, v in stance.params("elastic", True, True).items() if k not in blocks}  # K_c, K_q
    return PostureBlocks("humanoid", inputs, [base, q, f0], blocks, meanings, reference, rest,
                         lambda v: stance_at(stance, v), source=stance)


def stance_at(stance, v: dict):
    """The stance at base pose v["base"], joints v["q"] and forces v["f_0"] (pinocchio)."""
    import copy

    robot = copy.copy(stance.robot)  # the frames exist already: the copy adds none to the shared model
    quat = v["base"][3:7] / np.linalg.norm(v["base"][3:7])
    robot.q = np.concatenate([v["base"][:3], quat, v["q"]])
    return robot.stance(stance.contacts, f0=v["f_0"], joint_stiffness=stance.K_q)


@arguments()
def posture_blocks(model) -> PostureBlocks:
    """The posture kinematics of a ``Grasp`` (``grasp_blocks``) or a ``Stance`` (``humanoid_blocks``)."""
    from .humanoid import Stance

    if isinstance(model, Grasp):
        return grasp_blocks(model)
    if isinstance(model, Stance):
        return humanoid_blocks(model)
    raise ModelError(f"model: posture kinematics are made from a Grasp or a Stance, got {type(model).__name__}")


__all__ = ["posture_blocks", "PostureBlocks", "PostureInput", "grasp_blocks", "humanoid_blocks", "grasp_at", "stance_at"]
