"""``layout.json``: what an embedded engineer wires to a posture evaluator, without our Python.

The inputs in order with their sizes and meanings (the joint names of q, in the evaluator's
order), the outputs with their shapes and storage, the contacts in the order of f (each one's
frame, kind, the components it transmits and where they sit in f), the force stage's margins,
the conventions (base or object pose, force sign and axes) and the units.
"""

from __future__ import annotations

import json

UNITS = {"length": "m", "angle": "rad", "force": "N", "moment": "N m", "stiffness": "N/m, N m/rad",
         "time": "s"}
COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")  # a contact's wrench components, world axes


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


def contacts(source) -> list:
    """The contacts in the order of f: label, frame, kind, components and their rows in f."""
    out, at = [], 0
    for c in getattr(source, "contacts", []):
        if hasattr(c, "selection"):  # a humanoid contact: its selection of the point's wrench
            picked = [COMPONENTS[int(i)] if row.sum() == 1 else "m_n" for row in c.selection
                      for i in [int(abs(row).argmax())]]
            item = {"label": c.label, "frame": c.frame, "kind": c.kind, "offset": list(c.offset),
                    "normal": list(c.normal), "mu": c.mu, "components": picked}
        else:  # a grasp contact: the components of its model, in its contact frame (the hand on the object)
            from fundamental.robots.contact_models import contact_model

            picked = [COMPONENTS[i] for i in contact_model(c.model).spatial]
            item = {"label": c.chain if c.link is None else f"{c.chain}[{c.link}]", "frame": c.chain, "kind": c.model,
                    "components": picked}
        item["rows"] = [at, at + len(picked)]
        at += len(picked)
        out.append(item)
    return out


def layout(spec, kinematics, stage=None) -> dict:
    """The layout of a posture evaluator (``spec`` after ``posture.compose``)."""
    source = kinematics.source
    names = joint_names(source) if source is not None else []
    inputs = []
    for i in spec.inputs:
        item = {"name": i.name, "rows": i.rows, "cols": i.cols, "meaning": i.meaning or ""}
        if i.name == "q" and len(names) == i.rows:
            item["joints"] = names
        inputs.append(item)
    outputs = [{"name": o.name, "rows": o.rows, "cols": o.cols, "storage": "column-major",
                "map": f"M[{o.out}, {o.inp}]" if o.inp else f"the block {o.out}", "meaning": o.physical or o.formula}
               for o in spec.outputs]
    out = {"name": spec.name, "model": spec.title, "units": UNITS, "inputs": inputs, "outputs": outputs,
           "contacts": contacts(source) if source is not None else [],
           "conventions": {"f": next((i.meaning for i in spec.inputs if i.name == "f_0"), "") + "; by contact, in "
                                "the order of contacts (their rows)",
                           "pose": next((i.meaning for i in spec.inputs if i.name in ("base", "object")), ""),
                           "matrices": "NAME_eval: each input the column-major values of its pattern (a diagonal "
                                       "input its diagonal), each output dense column-major; NAME_eval_raw: inputs "
                                       "dense row-major".replace("NAME", spec.name)}}
    if stage is not None:
        out["forces"] = {"objective": stage.objective, "cone": stage.cone, "facets": stage.facets,
                         "margins": list(stage.labels), "header": f"{spec.name}_forces.h"}
    return out


def text(spec, kinematics, stage=None) -> str:
    """``layout.json``'s text."""
    return json.dumps(layout(spec, kinematics, stage), indent=2) + "\n"
