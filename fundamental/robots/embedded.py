"""What a generated posture evaluator needs to know of its robot, handed to codegen through
``PostureBlocks`` (codegen reads fundamental's core and foundation only): the joint names of q in
the evaluator's order, the contacts in the order of f, and the force stage's problem (the
contacts' margins, and the Python path's optimum that the folder's test program expects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.forces import ForceTracker, constraints
from ..errors import ModelError
from .contact_models import contact_model

COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")  # a contact's wrench components


@dataclass(frozen=True)
class ForceProblem:
    """The margins of a stance's contacts: linear rows G f + h >= 0, then (exact cones) one cone
    c0 . f + h0 >= ||T f|| per contact in ``cones`` as (c0, h0, T); one label per row, then per
    cone. How to solve them in Python: ``reference(f_0, R_f, G_b)`` is ``forces.ForceTracker``'s
    optimum (f, margin, status, detail)."""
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
    """The contacts in the order of f: label, frame, kind, components and their rows in f."""
    out, at = [], 0
    for c in getattr(source, "contacts", []):
        if hasattr(c, "selection"):  # a humanoid contact: its selection of the point's wrench
            picked = [COMPONENTS[int(abs(row).argmax())] if np.count_nonzero(row) == 1 else "m_n" for row in c.selection]
            item = {"label": c.label, "frame": c.frame, "kind": c.kind, "offset": list(c.offset),
                    "normal": list(c.normal), "mu": c.mu, "components": picked}
        else:  # a grasp contact: its model's components, in its contact frame (the hand on the object)
            picked = [COMPONENTS[i] for i in contact_model(c.model).spatial]
            item = {"label": c.chain if c.link is None else f"{c.chain}[{c.link}]", "frame": c.chain, "kind": c.model,
                    "components": picked}
        item["rows"] = [at, at + len(picked)]
        at += len(picked)
        out.append(item)
    return out


def force_problem(source, n_f: int, objective: str, cone: str, facets: int) -> ForceProblem:
    """The force stage's problem for a Stance's contacts (a grasp's is to come)."""
    if not hasattr(source, "robot"):
        raise ModelError("forces: the force stage is generated for a humanoid's posture evaluator (kinematics of a "
                         "Stance) so far; a grasp's is to come")
    cons = constraints(list(source.contacts), n_f, cone, facets)
    return ForceProblem(objective, cone, facets, cons.G.copy(), cons.h.copy(), tuple(cons.labels),
                        tuple(source.contacts), tuple((c0.copy(), float(h0), T.copy()) for c0, h0, T in cons.socs))
