"""``layout.json``: what an embedded engineer wires to a posture evaluator, without our Python.
The robot's part (joint names, contacts) comes from the kinematics (``PostureBlocks``).

The inputs in order with their sizes and meanings (the joint names of q, in the evaluator's
order), the outputs with their shapes and storage, the contacts in the order of f (each one's
frame, kind, the components it transmits and where they sit in f), the force stage's margins,
the conventions (base or object pose, force sign and axes) and the units; with a force stage,
what each contact's margins read (normal, mu, f_min, f_max, torsion).
"""

from __future__ import annotations

import json

UNITS = {"length": "m", "angle": "rad", "force": "N", "moment": "N m", "stiffness": "N/m, N m/rad",
         "time": "s"}


NORMALS = ("each margin reads lambda = -f (the environment's or the object's force on the robot or the hand) "
           "against the contact's normal, which points into the robot or the hand: a grasp contact's is the "
           "opposite of its inward_normal, in its contact frame; lambda . normal >= f_min is pushing")


def layout(spec, kinematics, stage=None) -> dict:
    """The layout of a posture evaluator (``spec`` after ``posture.compose``)."""
    names = kinematics.joint_names()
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
           "contacts": kinematics.contact_layout(),
           "conventions": {"f": next((i.meaning for i in spec.inputs if i.name == "f_0"), "") + "; by contact, in "
                                "the order of contacts (their rows)",
                           "pose": next((i.meaning for i in spec.inputs if i.name in ("base", "object")), ""),
                           "matrices": "NAME_eval: each input the column-major values of its pattern (a diagonal "
                                       "input its diagonal), each output dense column-major; NAME_eval_raw: inputs "
                                       "dense row-major".replace("NAME", spec.name)}}
    if stage is not None:
        out["forces"] = {"objective": stage.objective, "cone": stage.cone, "facets": stage.facets,
                         "margins": list(stage.labels), "header": f"{spec.name}_forces.h",
                         "R_f": stage.R_f, "equilibrium": stage.G_b, "contacts": stage.problem.contact_bounds(),
                         "normals": NORMALS}
    return out


def text(spec, kinematics, stage=None) -> str:
    """``layout.json``'s text."""
    return json.dumps(layout(spec, kinematics, stage), indent=2) + "\n"
