"""The nonlinear equilibrium equations of a grasp, whose Jacobian is the FGM (docs/theory/manifold.md).

The unknowns are those of the reduced FGE: the object pose (on SE(3), or SE(2) in the plane),
the joint angles q (with elastic joints) and the synergy displacements sigma (with elastic
synergies). The contact forces follow from the virtual springs,

    f = f_0 + K_c B^T (p, vee(skew R))(g_co^-1 g_ch),

the deflection of the hand contact frame g_ch (on its link, at q) seen from the object contact
frame g_co (on the object): zero at the reference, where the two coincide. The rows are

    hand       J(q, u)^T f - K_q(p) (q_r - q) = 0          (with elastic joints)
    object     G f + w(u) = 0                              (object frame)
    synergy    S^T K_q(p) (q_r - q) - K_sigma(p) (sigma_r - sigma) = 0   (with elastic synergies)

with J(q, u) = B^T Ad_{g_co^-1} J^s(q): the contact wrench acts on the link at the object's
contact point, so f turns with the object, as the FGE's U says. The load w(u) is w_0 + w_e in
the object frame, or, with ``grasp.load == "world"``, that wrench fixed in the world (the object's
weight), seen from the turned object. The inputs are variations from the reference, as in the
FGE: w_e, the command (q, q_r, sigma or sigma_r) and the stiffness inputs p.

The Jacobian with respect to the unknowns (the object's as a body twist at the current pose) is
the rFGE's coefficient matrix: at the reference it is assembled from ``Grasp.parameters()``'s
blocks, J^T K_c J + Q + K_q, U - J^T K_c G^T, ... (``tests/manifold``). Away from the reference
the same derivatives taken at the current state are the blocks there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import check_values, real_array
from ..errors import ModelError, ParameterError
from ..robots import kinematics as K
from ..robots import symbolic as S
from ..robots.hands import Grasp
from ..robots.posture import HandLinks, contact_rows

OUTPUTS = ("r", "A", "B", "f", "tau", "F")
COMMANDS = {"rigid": "q", "elastic": "q_r", "hard_synergy": "sigma", "soft_synergy": "sigma",
            "soft_synergy_elastic": "sigma_r"}


@dataclass
class Equilibrium:
    """A point of the equilibrium manifold: the object pose g_ao (4 x 4, palm frame), the joint
    angles q, the synergy displacements sigma, the inputs (variations from the reference), the
    contact forces f (contact frames, hand on object) and the joint torques tau; ``residual`` is
    the largest residual entry, ``history`` Newton's residuals, ``condition`` the condition
    number of the FGM (the Newton matrix) there (LAPACK's 1-norm estimate).

    A state carries only what was computed for it: one made by ``EquilibriumEquations.step``
    (moved) has no forces or torques (None) and a residual and condition of NaN, one made by
    ``with_inputs`` keeps its forces and torques (they depend on the state, not on the inputs)
    with a NaN residual and condition; ``EquilibriumEquations.evaluated`` or a solver fills them
    in."""
    pose: np.ndarray
    q: np.ndarray
    sigma: np.ndarray
    inputs: dict
    forces: np.ndarray = None
    torques: np.ndarray = None
    residual: float = float("nan")
    history: list = dataclasses.field(default_factory=list)
    condition: float = float("nan")

    def with_inputs(self, **inputs) -> "Equilibrium":
        """The same state with some inputs replaced (a start for Newton): its residual and the
        FGM's condition at the new inputs are not computed (NaN)."""
        return dataclasses.replace(self, inputs={**self.inputs, **inputs}, history=[], residual=float("nan"),
                                   condition=float("nan"))


def _levels(grasp: Grasp) -> tuple[str, bool]:
    levels = [lv for lv in grasp.levels if lv != "variable_stiffness"]
    for name, stack in (("rigid", []), ("elastic", ["elastic_joints"]), ("hard_synergy", ["synergy"]),
                        ("soft_synergy", ["elastic_joints", "synergy"]),
                        ("soft_synergy_elastic", ["elastic_joints", "synergy", "elastic_synergy"])):
        if levels == stack:
            return name, "variable_stiffness" in grasp.levels
    raise ModelError(f"{grasp.name}: the equilibrium equations cover rigid, elastic and synergy-actuated hands; "
                     f"levels {grasp.levels} are not supported (adaptive synergies have no nonlinear model here)")


@arguments()
class EquilibriumEquations:
    """The nonlinear equilibrium equations of ``grasp`` as one CasADi function of the state and the
    inputs, giving the residual, the FGM (Jacobian in the unknowns) and the input columns."""

    def __init__(self, grasp: Grasp):
        self.grasp = grasp
        self.stack, vsa = _levels(grasp)
        self.planar, self.n_q = grasp.planar, grasp.n_q
        self.n_w = 3 if grasp.planar else 6
        self.S = None if grasp.synergies is None else np.asarray(grasp.synergies, dtype=float)
        self.n_s = 0 if self.S is None else self.S.shape[1]
        self.vsa = grasp.variable_stiffness if vsa else None
        self.n_p = self.vsa.n_p if self.vsa else 0
        self.params = grasp.parameters(preload=True)
        self.command = COMMANDS[self.stack]
        self.elastic_joints = self.stack in ("elastic", "soft_synergy", "soft_synergy_elastic")
        self.elastic_synergy = self.stack == "soft_synergy_elastic"
        self.unknowns = [("u", self.n_w)] + ([("q", self.n_q)] if self.elastic_joints else []) + \
                        ([("sigma", self.n_s)] if self.elastic_synergy else [])
        n_cmd = self.n_q if self.command in ("q", "q_r") else self.n_s
        self.inputs = [("w_e", self.n_w), (self.command, n_cmd)] + ([("p", self.n_p)] if self.n_p else [])
        self.rows = ([("hand", self.n_q)] if self.elastic_joints else []) + [("object", self.n_w)] + \
                    ([("synergy", self.n_s)] if self.elastic_synergy else [])
        self.q_ref, self.pose_ref = grasp.q_ref.copy(), grasp.object_pose()
        self.f_ref = grasp.preload_forces()
        self.n_f = self.f_ref.size
        self.w_ref = grasp.reference_load(self.params["G"])
        self._function = None  # built on first use: checking inputs costs nothing
        self._names = {n for n, _ in self.inputs}

    # -- layout ------------------------------------------------------------------------------
    @property
    def n_unknowns(self) -> int:
        """The size of the rFGE: object twist, joints, synergies."""
        return sum(n for _, n in self.unknowns)

    def zero_inputs(self) -> dict:
        """The reference inputs: every variation zero."""
        return {n: np.zeros(k) for n, k in self.inputs}

    def check_inputs(self, inputs: dict | None, ranged: bool = True, name: str = "inputs") -> dict:
        """The inputs completed with zeros, each checked for name, length and finiteness, and the
        stiffness inputs for their range (``ranged``: a planner's projection may step outside,
        where the validity check, not the equations, refuses the state). ``name`` is what the
        messages call the dict (a state's ``start.inputs``).

        Raises:
            ParameterError: not a dict, an unknown name, a mis-sized, non-finite or too large
                value, or (``ranged``) stiffness inputs outside their range.
        """
        if inputs is not None and not isinstance(inputs, dict):
            raise ParameterError(f"{name}: expected a dict from input names to values, got {type(inputs).__name__} "
                                 f"{inputs!r:.60}")
        who = self.grasp.name if name == "inputs" else f"{name}: {self.grasp.name}"
        out = self.zero_inputs()
        names = [n for n, _ in self.inputs]
        for key, value in (inputs or {}).items():
            if key not in out:
                raise ParameterError(f"{who}: unknown input {key!r}; this grasp's inputs are {names}")
            v = real_array(value, f"input {key}")
            if v.ndim != 1:  # a (1, 3) array is not a vector of 3: nothing is flattened silently
                raise ParameterError(f"{who}: input {key} needs a vector of {out[key].size} values, got "
                                     f"shape {v.shape}")
            if np.any(np.abs(v[np.isfinite(v)]) > checks.MAX_MAGNITUDE):
                raise ParameterError(f"{who}: input {key} has values beyond {checks.MAX_MAGNITUDE:g} in "
                                     f"magnitude: no equilibrium is computed in such units")
            if v.shape != out[key].shape or not np.all(np.isfinite(v)):
                raise ParameterError(f"{who}: input {key} needs {out[key].size} finite values, got shape "
                                     f"{np.shape(value)}{'' if v.shape != out[key].shape else ' with a non-finite value'}")
            out[key] = v
        if self.vsa is not None and ranged:
            p = self.vsa.p_ref + out["p"]
            if np.any(p < self.vsa.lower - 1e-12) or np.any(p > self.vsa.upper + 1e-12):
                raise ParameterError(f"{who}: stiffness inputs p_ref + p = {p.tolist()} leave their range "
                                     f"[{self.vsa.lower.tolist()}, {self.vsa.upper.tolist()}]")
        return out

    def check_state(self, eq, name: str = "state") -> "Equilibrium":
        """``eq`` if it is a state of this grasp: an ``Equilibrium`` whose pose is a finite rigid
        transform, whose q (n_q), sigma (n_s) and, when computed, forces (n_f) and torques (n_q)
        are finite vectors of those lengths within ``checks.MAX_MAGNITUDE``, and whose inputs are
        this grasp's (``check_inputs``, unranged). The one check of a state every method and solver makes before using it.

        Raises:
            ParameterError: naming ``name`` and the field, with the shapes (``start.q: expected
                shape (4,), got (2,)``).
        """
        if not isinstance(eq, Equilibrium):
            raise ParameterError(f"{name}: expected an Equilibrium (solve(...), EquilibriumEquations.reference()), "
                                 f"got {type(eq).__name__}")
        checks.rigid_transform(eq.pose, f"{name}.pose")
        for field, n in (("q", self.n_q), ("sigma", self.n_s), ("forces", self.n_f), ("torques", self.n_q)):
            value = getattr(eq, field)
            if value is not None or field in ("q", "sigma"):  # forces and torques: None until computed
                check_values(f"{name}.{field}", checks.real_array(value, f"{name}.{field}", shape=(n,)), False)
        if not isinstance(eq.inputs, dict):  # check_inputs reads None as "the zero inputs": a state has its own
            raise ParameterError(f"{name}.inputs: expected a dict of input name -> values, got {type(eq.inputs).__name__}")
        self.check_inputs(eq.inputs, ranged=False, name=f"{name}.inputs")
        return eq

    def reference(self) -> "Equilibrium":
        """The grasp's reference equilibrium (zero inputs), evaluated."""
        eq = Equilibrium(self.pose_ref.copy(), self.q_ref.copy(), np.zeros(self.n_s), self.zero_inputs())
        return self._evaluated(eq)

    # -- the equations in CasADi ---------------------------------------------------------------
    def _build(self):
        g, p = self.grasp, self.params
        links = HandLinks(g)
        n_q, n_s, n_w = self.n_q, self.n_s, self.n_w
        H, q_u, s_u = ca.SX.sym("pose", 4, 4), ca.SX.sym("q", n_q), ca.SX.sym("sigma", n_s)
        d = ca.SX.sym("delta", n_w)
        x_in = {n: ca.SX.sym(n, k) for n, k in self.inputs}
        twist = ca.DM(K.PLANAR) @ d if self.planar else d
        H_d = S.perturbed(H, twist)
        q = self._joints(q_u, x_in)
        f = self._forces(links, H_d, q)
        tau_c = self._contact_torques(links, H_d, q, f)
        rows = []
        tau_s = self._spring_torques(q, s_u, x_in)
        if self.elastic_joints:
            rows.append(tau_c - tau_s)
        rows.append(ca.DM(p["G"]) @ f + self._load(H_d, x_in["w_e"]))
        if self.elastic_synergy:
            rows.append(ca.DM(self.S.T) @ tau_s - self._synergy_springs(s_u, x_in))
        r = ca.vertcat(*rows)
        unknown = ca.vertcat(d, *([q_u] if self.elastic_joints else []), *([s_u] if self.elastic_synergy else []))
        A = ca.jacobian(r, unknown)
        B = ca.jacobian(r, ca.vertcat(*x_in.values()))
        F = ca.jacobian(f, unknown)  # the forces depend on the state only, not on the inputs
        out = [ca.substitute(e, d, ca.DM.zeros(n_w)) for e in (r, A, B, f, tau_c, F)]
        return ca.Function("equilibrium", [H, q_u, s_u, *x_in.values()], out,
                           ["pose", "q", "sigma", *x_in], list(OUTPUTS), {"cse": True})

    @property
    def function(self) -> ca.Function:
        """The CasADi function (pose, q, sigma, inputs) -> (r, A, B, f, tau, F)."""
        if self._function is None:
            fn = self._build()
            self._patterns = [(fn.size_out(i), *map(np.asarray, fn.sparsity_out(i).get_triplet()))
                              for i in range(fn.n_out())]
            self._function = fn
        return self._function

    def _joints(self, q_u, x):
        if self.stack == "rigid":
            return ca.DM(self.q_ref) + x["q"]
        if self.stack == "hard_synergy":
            return ca.DM(self.q_ref) + ca.DM(self.S) @ x["sigma"]
        return q_u

    def _forces(self, links, H, q):
        """The forces f = f_0 + K_c d: the springs' deflection between hand and object contact frames."""
        g, parts = self.grasp, []
        g_ao0_inv = K.inverse(self.pose_ref)
        for ct, B, on_link, g_ac0 in zip(g.contacts, g.B, links.on_link, g._object_contact_frames(), strict=True):
            g_ch = links.pose(ct, q) @ ca.DM(on_link)
            g_co = H @ ca.DM(g_ao0_inv @ g_ac0)
            rel = S.inverse(g_co) @ g_ch
            Rr = rel[:3, :3]
            spin = 0.5 * ca.vertcat(Rr[2, 1] - Rr[1, 2], Rr[0, 2] - Rr[2, 0], Rr[1, 0] - Rr[0, 1])
            parts.append(ca.DM(B.T) @ ca.vertcat(rel[:3, 3], spin))
        return ca.DM(self.f_ref) + ca.DM(self.params["K_c"]) @ ca.vertcat(*parts)

    def _contact_torques(self, links, H, q, f):
        """J(q, u)^T f: the contact wrenches on the links, at the object's contact frames."""
        g, at, tau = self.grasp, 0, ca.DM.zeros(self.n_q)
        g_ao0_inv = K.inverse(self.pose_ref)
        d1 = ca.SX.sym("d1", self.n_q)
        for ct, B, g_ac0 in zip(g.contacts, g.B, g._object_contact_frames(), strict=True):
            g_co = H @ ca.DM(g_ao0_inv @ g_ac0)
            J = ca.substitute(contact_rows(B, links.pose(ct, q + d1), g_co, d1), d1, ca.DM.zeros(self.n_q))
            tau = tau + J.T @ f[at:at + B.shape[1]]
            at += B.shape[1]
        return tau

    def _stiffness(self, K0, A, p):
        return ca.DM(K0) if A is None or p is None else ca.DM(K0) + ca.diag(ca.DM(A) @ p)

    def _spring_torques(self, q, s_u, x):
        """The spring torques tau = K_q(p) (q_r - q), with q_r from the command (or the synergies)."""
        if not self.elastic_joints:
            return ca.DM.zeros(self.n_q)
        Kq0 = self.params["K_q"]
        dq0 = np.linalg.solve(Kq0, self.params["J"].T @ self.f_ref)  # q_r - q at the reference
        q_r = ca.DM(self.q_ref + dq0)
        if self.stack == "elastic":
            q_r = q_r + x["q_r"]
        else:
            q_r = q_r + ca.DM(self.S) @ (x["sigma"] if self.stack == "soft_synergy" else s_u)
        return self._stiffness(Kq0, self.vsa.joints if self.vsa else None, x.get("p")) @ (q_r - q)

    def _synergy_springs(self, s_u, x):
        """The synergy springs eta = K_sigma(p) (sigma_r - sigma)."""
        Ks0 = self.params["K_sigma"]
        ds0 = np.linalg.solve(Ks0, self.S.T @ self.params["J"].T @ self.f_ref)
        A = self.vsa.synergies if self.vsa else None
        return self._stiffness(Ks0, A, x.get("p")) @ (ca.DM(ds0) + x["sigma_r"] - s_u)

    def _load(self, H, w_e):
        """w(u): w_0 + w_e in the object frame; fixed in the world, it turns with R_0^T R."""
        w = ca.DM(self.w_ref) + w_e
        if self.grasp.load == "object":
            return w
        R = ca.DM(self.pose_ref[:3, :3]).T @ H[:3, :3]  # the object's turn since the reference
        if self.planar:
            f = R[:2, :2].T @ w[:2]
            return ca.vertcat(f, w[2])
        return ca.vertcat(R.T @ w[:3], R.T @ w[3:])

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, eq: Equilibrium, inputs: dict | None = None) -> dict:
        """Residual r, FGM A (unknowns), input columns B, forces f, torques tau and the forces'
        Jacobian F (unknowns) at a state (``check_state``), at its inputs or at ``inputs``."""
        self.check_state(eq, "eq")
        return self._evaluate(eq, None if inputs is None else self.check_inputs(inputs, ranged=False))

    def _evaluate(self, eq: Equilibrium, x: dict | None = None) -> dict:
        """``evaluate`` without the state's check: the solvers' loops call it on states they
        built from a checked start (a full check costs half an evaluation)."""
        if x is None:  # inputs a caller set with with_inputs (lists, say) are checked here
            x = eq.inputs if self._checked(eq.inputs) else self.check_inputs(eq.inputs, ranged=False)
        res = self.function(eq.pose, eq.q, eq.sigma, *(x[n] for n, _ in self.inputs))
        out = {}
        for k, v, (shape, rows, cols) in zip(OUTPUTS, res, self._patterns, strict=True):
            a = np.zeros(shape)
            a[rows, cols] = v.nonzeros()  # the structural non-zeros only: CasADi's dense copy is 4x slower
            out[k] = a if k in ("A", "B", "F") else a.ravel()
        return out

    def _checked(self, inputs) -> bool:
        return inputs.keys() == self._names and all(isinstance(inputs[n], np.ndarray) and inputs[n].shape == (k,)
                                                    for n, k in self.inputs)

    def evaluated(self, eq: Equilibrium) -> Equilibrium:
        """The state with its forces, torques, residual and the FGM's condition filled in."""
        self.check_state(eq, "eq")
        return self._evaluated(eq)

    def _evaluated(self, eq: Equilibrium) -> Equilibrium:
        v = self._evaluate(eq)
        from .newton import condition

        return dataclasses.replace(eq, forces=v["f"], torques=v["tau"], residual=float(np.abs(v["r"]).max()),
                                   condition=float(condition(v["A"])[1]))

    def step(self, eq: Equilibrium, dz: np.ndarray) -> Equilibrium:
        """The state moved by dz in the unknowns (``n_unknowns`` values: u, then q, then sigma):
        the object by the body twist, on the group. Nothing is evaluated there: forces and
        torques None, residual and condition NaN (not computed; ``evaluated`` computes them)."""
        self.check_state(eq, "eq")
        dz = checks.real_array(dz, "dz", shape=(self.n_unknowns,))
        check_values("dz", dz, False)
        return self._step(eq, dz)

    def _step(self, eq: Equilibrium, dz: np.ndarray) -> Equilibrium:
        """``step`` without the checks, for the solvers' loops (a Newton step of a checked state)."""
        import pinocchio as pin

        du, at = dz[:self.n_w], self.n_w
        twist = K.PLANAR @ du if self.planar else du
        pose = eq.pose @ pin.exp6(pin.Motion(twist[:3], twist[3:])).homogeneous
        q, sigma = eq.q, eq.sigma
        if self.elastic_joints:
            q, at = q + dz[at:at + self.n_q], at + self.n_q
        if self.elastic_synergy:
            sigma = sigma + dz[at:at + self.n_s]
        return dataclasses.replace(eq, pose=pose, q=q, sigma=sigma, forces=None, torques=None, residual=float("nan"),
                                   history=[], condition=float("nan"))

    def twist(self, g_from, g_to) -> np.ndarray:
        """The object's body twist from pose g_from to pose g_to (log of g_from^-1 g_to; its
        (x, y, angle) part in the plane); both rigid transforms (``checks.rigid_transform``)."""
        return self._twist(checks.rigid_transform(g_from, "g_from"), checks.rigid_transform(g_to, "g_to"))

    def _twist(self, g_from, g_to) -> np.ndarray:
        import pinocchio as pin

        rel = K.inverse(g_from) @ g_to
        xi = pin.log6(pin.SE3(rel[:3, :3], rel[:3, 3])).vector
        return K.PLANAR.T @ xi if self.planar else xi

    def displacement(self, eq: Equilibrium) -> np.ndarray:
        """u: the object's body twist from the reference pose."""
        return self._twist(self.pose_ref, self.check_state(eq, "eq").pose)

    def coordinates(self, eq: Equilibrium) -> np.ndarray:
        """The unknowns of a state as one vector: u (from the reference), q - q_ref, sigma."""
        parts = [self.displacement(eq)]
        if self.elastic_joints:
            parts.append(eq.q - self.q_ref)
        if self.elastic_synergy:
            parts.append(eq.sigma)
        return np.concatenate(parts)

    def input_vector(self, inputs: dict) -> np.ndarray:
        """The inputs stacked in the order of ``self.inputs``."""
        x = self.check_inputs(inputs, ranged=False)
        return np.concatenate([x[n] for n, _ in self.inputs])

    def input_dict(self, vector) -> dict:
        """The inputs of a stacked vector (``input_vector``'s inverse): exactly the stacked
        length, each input checked as ``check_inputs`` does (unranged)."""
        v = checks.real_array(vector, "vector", shape=(sum(k for _, k in self.inputs),))
        out, at = {}, 0
        for n, k in self.inputs:
            out[n], at = v[at:at + k], at + k
        return self.check_inputs(out, ranged=False)

    def tangent(self, eq: Equilibrium) -> np.ndarray:
        """The canonical form's maps of the unknowns on the inputs at this equilibrium:
        M = -A^-1 B (rows: u, q, sigma; columns: w_e, the command, p)."""
        v = self.evaluate(eq)
        return -np.linalg.solve(v["A"], v["B"])

    def compliance(self, eq: Equilibrium) -> np.ndarray:
        """C_g = M[u, w_e] at this equilibrium."""
        return self.tangent(eq)[:self.n_w, :self.n_w]

    def normals(self) -> list:
        """Per contact: its force components' rows in f and the inward surface normal in those
        components (``Grasp.inward_normals``)."""
        out, at = [], 0
        for B, n in zip(self.grasp.B, self.grasp.inward_normals(), strict=True):
            comps = list(np.argmax(B, axis=0))
            rows = [at + i for i, c in enumerate(comps) if c < 3]
            m = n[[c for c in comps if c < 3]]
            out.append((rows, m / np.linalg.norm(m) if np.linalg.norm(m) > 0 else m))
            at += B.shape[1]
        return out

    def normal_forces(self, forces) -> np.ndarray:
        """Per contact: the force along the inward normal (negative: the hand would pull), of
        the contact forces f (n_f values)."""
        f = checks.real_array(forces, "forces", shape=(self.n_f,))
        return np.array([f[rows] @ n for rows, n in self.normals()])

    def friction_margins(self, forces, friction) -> np.ndarray:
        """Per contact: mu f_n - norm(f_t) (positive inside the friction cone; f_n for a
        frictionless one), of the contact forces f (n_f values) with the friction coefficient
        mu = ``friction`` (positive)."""
        f = checks.real_array(forces, "forces", shape=(self.n_f,))
        friction = checks.positive(friction, "friction", high=checks.MAX_MAGNITUDE)
        out = []
        for rows, n in self.normals():
            fc = f[rows]
            fn = fc @ n
            out.append(friction * fn - np.linalg.norm(fc - fn * n) if len(rows) > 1 else fn)
        return np.array(out)
