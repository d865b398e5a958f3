"""What a generated posture evaluator needs to know of its robot, handed to codegen through
``PostureBlocks`` (codegen reads fundamental's core and foundation only): the joint names of q in
the evaluator's order, the contacts in the order of f, and the force stage's problem (the
contacts' margins, and the Python path's optimum that the folder's test program expects).

A humanoid's contacts (``HumanoidContact``) are what ``forces.constraints`` reads. A grasp's are
adapted (``GraspForceContact``): its forces are the hand's on the object in the contact frames,
and the contacts take the friction coefficient, the smallest normal force and a soft finger's
torsion coefficient from the caller (``codegen.generate(..., mu=, f_min=, torsion=)``), as a grasp
does not carry them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..analysis.forces import ForceTracker, constraints
from ..errors import ModelError, ParameterError
from .contact_models import ModelFields, contact_model

COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")  # a contact's wrench components
GRASP_MU = 0.5  # a grasp's friction coefficient unless given (fingertip rubber on most objects)
GRASP_F_MIN = 0.1  # N: a grasp contact's smallest normal force unless given (0 lets min_norm let go of an unloaded object)
GRASP_MODELS = ("hard_finger", "soft_finger")  # a grasp's contact models the force stage takes
COMMANDS = ("q_r", "sigma_r")  # the references R_f maps: joints, or synergies
SOFT_NORMAL_TOL = 1e-9  # a soft finger's inward normal is its frame's z axis to this (its moment is about z)


@dataclass(frozen=True)
class GraspForceContact(ModelFields):
    """A grasp contact as ``forces.constraints`` reads one (the fields of ``HumanoidContact`` it
    uses). f is the hand's force on the object, in the contact frame (the components of
    ``kind``: hard_finger f_x, f_y, f_z; soft_finger also m_z, the moment about the normal), and
    the margins read lambda = -f, the object's force on the hand, against ``normal``: the
    object's outward normal in the contact frame (into the finger: the opposite of
    ``Grasp.inward_normals``), so that lambda_n >= f_min is the hand pushing with at least
    f_min. The normal is fixed in the contact frame, which rides on its link."""
    label: str
    frame: str
    kind: str
    normal: tuple
    mu: float
    f_min: float = 0.0
    f_max: float | None = None
    torsion: float | None = None
    half_size: tuple | None = None  # (a surface contact's; a grasp contact has none)

    def check(self):
        """The fields ``constraints`` relies on (``grasp_force_contacts`` made them so)."""
        where = f"contact {self.label!r}"
        if self.kind not in GRASP_MODELS:
            raise ModelError(f"{where}: the force stage takes the contact models {list(GRASP_MODELS)}, got "
                             f"{self.kind!r}")
        checks.friction(self.mu, f"{where}: mu")
        checks.real_scalar(self.f_min, f"{where}: f_min", low=0.0, high=checks.MAX_MAGNITUDE)
        n = checks.real_array(self.normal, f"{where}: normal", shape=(3,))
        if abs(np.linalg.norm(n) - 1.0) > 1e-12:
            raise ParameterError(f"{where}: normal must be a unit vector, got {list(self.normal)}")
        if (self.model.moments == "normal") != (self.torsion is not None):
            raise ParameterError(f"{where}: a soft finger (and only one) takes a torsion coefficient, got "
                                 f"{self.torsion!r} for a {self.kind}")


def _label(ct) -> str:
    return ct.chain if ct.link is None else f"{ct.chain}[{ct.link}]"


def grasp_force_contacts(grasp, mu=None, f_min=None, torsion=None, f_max=None) -> tuple:
    """The grasp's contacts as the force stage's margins read them (``GraspForceContact``), in the
    order of f: each one's outward normal in its contact frame (the grasp's inward normal
    reversed), friction ``mu`` (default ``GRASP_MU``), smallest normal force ``f_min`` (N,
    default ``GRASP_F_MIN``), largest ``f_max`` (N, default none), and for soft fingers the
    torsion coefficient ``torsion`` (m: the moment about the normal at most torsion times the
    normal force).

    Raises:
        ModelError: a planar grasp (its G is 3 x n_f, its friction cones are not spatial), a
            contact model other than ``GRASP_MODELS`` (frictionless, complete: named), a soft
            finger whose inward normal is not its frame's z axis.
        ParameterError: a bad ``mu`` (``checks.friction``), ``f_min``, ``f_max`` (not above
            f_min) or ``torsion``; a torsion without soft fingers, or soft fingers without one.
    """
    mu = GRASP_MU if mu is None else checks.friction(mu, "mu")
    f_min = GRASP_F_MIN if f_min is None else checks.real_scalar(f_min, "f_min", low=0.0, high=checks.MAX_MAGNITUDE)
    if torsion is not None:
        torsion = checks.positive(torsion, "torsion", high=checks.MAX_LENGTH)
    if f_max is not None:
        f_max = checks.real_scalar(f_max, "f_max", low=f_min, high=checks.MAX_MAGNITUDE, low_open=True)
    if grasp.planar:
        raise ModelError(f"forces: {grasp.name} is planar (G is 3 x n_f): the force stage is generated for spatial "
                         f"grasps (6 x n_f, spatial friction cones)")
    bad = [f"{_label(ct)} ({ct.model})" for ct in grasp.contacts if contact_model(ct.model).name not in GRASP_MODELS]
    if bad:
        raise ModelError(f"forces: the force stage takes the contact models {list(GRASP_MODELS)}; {grasp.name} has "
                         f"{', '.join(bad)}")
    soft = [ct for ct in grasp.contacts if contact_model(ct.model).name == "soft_finger"]
    if soft and torsion is None:
        raise ParameterError(f"torsion: the soft fingers {[_label(ct) for ct in soft]} need a torsion coefficient "
                             f"(m), e.g. torsion=0.01")
    if torsion is not None and not soft:
        raise ParameterError(f"torsion: a soft finger's torsion coefficient; {grasp.name} has no soft fingers")
    out = []
    for ct, n in zip(grasp.contacts, grasp.inward_normals(), strict=True):
        model = contact_model(ct.model).name
        if model == "soft_finger" and abs(abs(n[2]) - 1.0) > SOFT_NORMAL_TOL:
            raise ModelError(f"forces: the soft finger {_label(ct)} transmits m_z, the moment about its frame's z "
                             f"axis, but its inward normal is {np.round(n, 6).tolist()} in that frame")
        out.append(GraspForceContact(_label(ct), ct.chain, model, tuple(float(v) for v in -n), mu, f_min, f_max,
                                     torsion if model == "soft_finger" else None))
    for c in out:
        c.check()
    return tuple(out)


@dataclass(frozen=True)
class ForceProblem:
    """The margins of a stance's or a grasp's contacts: linear rows G f + h >= 0, then (exact
    cones) one cone c0 . f + h0 >= ||T f|| per contact in ``cones`` as (c0, h0, T); one label per
    row, then per cone. How to solve them in Python: ``reference(f_0, R_f, G_b)`` is
    ``forces.ForceTracker``'s optimum (f, margin, status, detail); for a grasp G_b is its G."""
    objective: str
    cone: str
    facets: int
    G: np.ndarray
    h: np.ndarray
    labels: tuple
    contacts: tuple
    cones: tuple = ()

    def reference(self, f_0, R_f, G_b) -> tuple:
        """The Python path's optimum: (f, smallest margin, status, detail)."""
        tracked = ForceTracker(list(self.contacts), self.objective, self.cone, self.facets).solve(f_0, R_f, G_b)
        return tracked.f, tracked.margin, tracked.status, tracked.detail

    def contact_bounds(self) -> list:
        """Per contact, what its margins read (the layout's ``forces.contacts``): label, normal
        (into the robot or the hand), mu, f_min, f_max, torsion."""
        return [{"label": c.label, "normal": [float(v) for v in c.normal], "mu": c.mu, "f_min": c.f_min,
                 "f_max": c.f_max, "torsion": c.torsion} for c in self.contacts]


def joint_names(source) -> list:
    """The names of q's entries in the evaluator's order (pinocchio's joint order)."""
    if hasattr(source, "robot"):  # a Stance: the humanoid's joints after the free flyer
        model = source.robot.model
        names = []
        for j in range(2, model.njoints):  # 0: the universe, 1: the free flyer (the base input)
            nq = model.joints[j].nq
            names += [model.names[j]] if nq == 1 else [f"{model.names[j]}[{k}]" for k in range(nq)]
        return names
    return list(getattr(source.hand, "joint_names", [f"q[{k}]" for k in range(source.n_q)]))


def contact_layout(source) -> list:
    """The contacts in the order of f: label, frame, kind, components and their rows in f; a
    humanoid's offset, normal (into the robot) and mu, a grasp's inward normal (into the object,
    in the contact frame)."""
    out, at = [], 0
    inward = source.inward_normals() if hasattr(source, "inward_normals") else []
    for c in getattr(source, "contacts", []):
        if hasattr(c, "selection"):  # a humanoid contact: its selection of the point's wrench
            picked = [COMPONENTS[int(abs(row).argmax())] if np.count_nonzero(row) == 1 else "m_n" for row in c.selection]
            item = {"label": c.label, "frame": c.frame, "kind": c.kind, "offset": list(c.offset),
                    "normal": list(c.normal), "mu": c.mu, "components": picked}
        else:  # a grasp contact: its model's components, in its contact frame (the hand on the object)
            picked = [COMPONENTS[i] for i in contact_model(c.model, source.planar).planar] if source.planar else \
                [COMPONENTS[i] for i in contact_model(c.model).spatial]
            item = {"label": _label(c), "frame": c.chain, "kind": c.model, "components": picked,
                    "inward_normal": [float(v) for v in inward[len(out)]]}
        item["rows"] = [at, at + len(picked)]
        at += len(picked)
        out.append(item)
    return out


def force_options(source, inputs, mu=None, f_min=None, torsion=None, f_max=None, objective=None) -> dict:
    """What the force stage reads of a Stance's or a Grasp's evaluator, checked before any work:
    the equilibrium block (a stance's G_b, a grasp's G), the reference R_f maps (``COMMANDS`` in
    the canonical form's ``inputs``) and, for a grasp, its contacts' friction (``friction``: the
    keywords of ``force_problem``).

    Raises:
        ParameterError: ``mu``, ``f_min``, ``f_max`` or ``torsion`` for a humanoid (its contacts
            carry their own), a canonical form without q_r or sigma_r among its inputs; the
            ``margin`` objective for a grasp without ``f_max`` (squeezing harder raises every
            margin: the optimum is unbounded); what ``grasp_force_contacts`` refuses.
    """
    command = next((c for c in COMMANDS if c in inputs), None)
    if command is None:
        raise ParameterError(f"forces: the force stage reads R_f = M[f, q_r] (M[f, sigma_r] with synergies); the "
                             f"canonical form's inputs are {list(inputs)}")
    if hasattr(source, "robot"):
        given = [n for n, v in (("mu", mu), ("f_min", f_min), ("f_max", f_max), ("torsion", torsion)) if v is not None]
        if given:
            raise ParameterError(f"{', '.join(given)}: a humanoid's contacts carry their own (HumanoidContact "
                                 f"{', '.join(given)}); set them on the contacts")
        return {"equilibrium": "G_b", "command": command, "friction": {}}
    grasp_force_contacts(source, mu, f_min, torsion, f_max)  # refused now, by name, not after the derivation
    if objective == "margin" and f_max is None:
        raise ParameterError("f_max: the margin of a grasp's contacts grows without bound as the hand squeezes harder "
                             "(no external load bounds it); give the largest normal force per contact, f_max (N)")
    return {"equilibrium": "G", "command": command,
            "friction": {"mu": mu, "f_min": f_min, "torsion": torsion, "f_max": f_max}}


def force_problem(source, n_f: int, objective: str, cone: str, facets: int, mu=None, f_min=None,
                  torsion=None, f_max=None) -> ForceProblem:
    """The force stage's problem for a Stance's contacts, or a Grasp's (``grasp_force_contacts``
    with ``mu``, ``f_min``, ``torsion``, ``f_max``)."""
    if hasattr(source, "robot"):
        contacts = tuple(source.contacts)
    else:
        contacts = grasp_force_contacts(source, mu, f_min, torsion, f_max)
    cons = constraints(list(contacts), n_f, cone, facets)
    return ForceProblem(objective, cone, facets, cons.G.copy(), cons.h.copy(), tuple(cons.labels), contacts,
                        tuple((c0.copy(), float(h0), T.copy()) for c0, h0, T in cons.socs))
