"""Actuation levels (docs/theory/fge.md), shared by every chain set of every model.

A chain set starts with rigid joints: its command is the pair (q, tau). Each level adds rows
and moves the command one step down::

    elastic_joints    tau + K_q q - K_q q_r = 0                        command (q_r, tau)
    synergy           x - S sigma = 0,  -S^T y + eta - Sigma sigma = 0  command (sigma, eta)
                      where (x, y) is the command before it
    elastic_synergy   eta + K_sigma sigma - K_sigma sigma_r = 0         command (sigma_r, eta)
    adaptive_synergy  tau - R^T eta + E q = 0 (joint springs E, tendon tensions eta),
                      R q - sigma = 0 (tendon routing R)                command (sigma, eta)
                      on rigid joints: q = S_a sigma - C_a tau with S_a = E^-1 R^T (R E^-1 R^T)^-1
                      and C_a = E^-1 - S_a R E^-1 (docs/theory/design.md)
    variable_stiffness  K_q = K_q(p), K_sigma = K_sigma(p) (variable stiffness actuators): every
                      elastic row below it gains -P p, P = (dK/dp)(x_r - x) at the reference
                      (P_q, P_sigma); p (n_p) is an input beside the command
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..core.blocks import Equation, Variable
from ..errors import ModelError

NAMED_STACKS = {
    "rigid": ("rigid joints", []),
    "elastic": ("elastic joints", ["elastic_joints"]),
    "hard_synergy": ("rigid joints and postural synergies", ["synergy"]),
    "soft_synergy": ("elastic joints and postural synergies", ["elastic_joints", "synergy"]),
    "soft_synergy_elastic": ("elastic joints, postural synergies and elastic synergies",
                             ["elastic_joints", "synergy", "elastic_synergy"]),
    "adaptive_synergy": ("adaptive synergies (tendon routing R, joint springs E)", ["adaptive_synergy"]),
    "vsa": ("variable-stiffness joints", ["elastic_joints", "variable_stiffness"]),
    "soft_synergy_vsa": ("variable-stiffness joints, postural synergies and variable-stiffness synergies",
                         ["elastic_joints", "synergy", "elastic_synergy", "variable_stiffness"]),
}
LEVELS = ("elastic_joints", "synergy", "elastic_synergy", "adaptive_synergy", "variable_stiffness")


def resolve_levels(levels) -> tuple[str, list]:
    """A named stack or a list of level names -> (description, validated level list)."""
    if isinstance(levels, str):
        if levels not in NAMED_STACKS:
            raise ModelError(f"levels: unknown stack {levels!r}; named stacks are {sorted(NAMED_STACKS)}, "
                             f"or pass a list of levels from {LEVELS}")
        return NAMED_STACKS[levels]
    if not isinstance(levels, (list, tuple)):
        raise ModelError(f"levels: expected a named stack ({sorted(NAMED_STACKS)}) or a list of levels from {LEVELS}, "
                         f"got {levels!r}")
    levels = list(levels)
    for lv in levels:
        if not isinstance(lv, str) or lv not in LEVELS:
            raise ModelError(f"levels: unknown level {lv!r}; levels are {LEVELS}")
    if len(set(levels)) != len(levels):
        raise ModelError(f"levels: the stack {levels} repeats a level")
    if "elastic_joints" in levels and levels[0] != "elastic_joints":
        raise ModelError(f"levels: the stack {levels}: elastic_joints acts on q and must come first")
    if "elastic_synergy" in levels and (
            "synergy" not in levels or levels.index("elastic_synergy") < levels.index("synergy")):
        raise ModelError(f"levels: the stack {levels}: elastic_synergy needs a synergy level before it")
    if "variable_stiffness" in levels and (levels[-1] != "variable_stiffness" or not
                                           {"elastic_joints", "elastic_synergy"} & set(levels)):
        raise ModelError(f"levels: the stack {levels}: variable_stiffness comes last, after an elastic level "
                         f"(elastic_joints or elastic_synergy) whose stiffness it varies")
    if "adaptive_synergy" in levels and levels != ["adaptive_synergy"]:
        raise ModelError(f"levels: the stack {levels}: adaptive_synergy acts on rigid joints and stands alone "
                         f"(its joint springs E replace elastic_joints)")
    for description, stack in NAMED_STACKS.values():  # a list that is a named stack reads as one
        if stack == levels:
            return description, levels
    return " + ".join(lv.replace("_", " ") for lv in levels) or "rigid joints", levels


@dataclass
class Actuated:
    """What a level stack adds to a chain set: variables, rows (head: next to the joint
    equilibrium; tail: after the congruences), blocks, and the final command pair."""
    forces: list = field(default_factory=list)
    displacements: list = field(default_factory=list)
    head: list = field(default_factory=list)
    tail: list = field(default_factory=list)
    blocks: dict = field(default_factory=dict)
    command: str = "q"
    dual: str = "tau"
    extra: list = field(default_factory=list)  # inputs beside the command (the stiffness inputs p)


def actuate(stack, n_q, n_s, param, name, preload: bool, q="q", tau="tau", n_p="n_p") -> Actuated:
    """Stack the levels on a chain set with joints ``q`` and torques ``tau``.

    ``param(name, rows, cols, structure, meaning)`` declares a parameter and returns its SymPy
    symbol; ``name(default)`` maps a default variable/row/parameter name to the model's.
    """
    I = sp.Identity
    a = Actuated(command=q, dual=tau)
    elastic_rows = []  # (row, size, stiffness name) of each elastic level, for variable_stiffness

    def elastic(row, x, size, K, ref_meaning):
        """An elastic level on the command pair (x, y): y + K x - K x_r = 0, command x_r."""
        elastic_rows.append((name(row), size, K.name))
        x_r = name(f"{x}_r")
        a.displacements.append(Variable(x_r, size, "displacement", ref_meaning))
        a.tail.append(Equation(name(row), size, f"{a.dual} = {K.name} ({x_r} - {x})", "constitutive"))
        a.blocks.update({(name(row), a.dual): I(size), (name(row), x): K, (name(row), x_r): -K})
        return x_r

    def lower_pair(force_meaning, displacement_meaning):
        """The (sigma, eta) pair a synergy or tendon level adds below the current command."""
        eta, sigma = name("eta"), name("sigma")
        a.forces.append(Variable(eta, n_s, "force", force_meaning))
        a.displacements.append(Variable(sigma, n_s, "displacement", displacement_meaning))
        return eta, sigma

    for level in stack:
        if level == "elastic_joints":
            a.command = elastic("joint_elasticity", a.command, n_q,
                                param(name("K_q"), n_q, n_q, "spd", "joint stiffness"), "joint reference displacements")
        elif level == "synergy":
            S = param(name("S"), n_q, n_s, "general", "synergy matrix")
            eta, sigma = lower_pair("synergy generalized forces", "synergy displacements")
            eq, smap = name("synergy_equilibrium"), name("synergy_map")
            a.head.append(Equation(eq, n_s, "duality at synergy level", "equilibrium"))
            a.tail.append(Equation(smap, n_q, f"{a.command} = S sigma", "congruence"))
            a.blocks.update({(eq, a.dual): -S.T, (eq, eta): I(n_s), (smap, a.command): I(n_q), (smap, sigma): -S})
            if preload:
                a.blocks[eq, sigma] = -param(name("Sigma"), n_s, n_s, "general", "d(S^T tau)/dsigma at the reference",
                                            preload=True)
            a.command, a.dual = sigma, eta
        elif level == "elastic_synergy":
            a.command = elastic("synergy_elasticity", a.command, n_s,
                                param(name("K_sigma"), n_s, n_s, "spd", "synergy stiffness"), "synergy references")
        elif level == "adaptive_synergy":
            R = param(name("R"), n_s, n_q, "general", "tendon routing")
            E = param(name("E"), n_q, n_q, "spd", "joint springs")
            eta, sigma = lower_pair("tendon tensions", "tendon displacements")
            ae, tc = name("adaptive_equilibrium"), name("tendon_congruence")
            a.tail.append(Equation(ae, n_q, "tau = R^T eta - E q", "constitutive"))
            a.tail.append(Equation(tc, n_s, "sigma = R q", "congruence"))
            a.blocks.update({(ae, tau): I(n_q), (ae, eta): -R.T, (ae, q): E, (tc, q): R, (tc, sigma): -I(n_s)})
            a.command, a.dual = sigma, eta
        elif level == "variable_stiffness":
            p = name("p")
            a.extra.append(Variable(p, n_p, "displacement", "stiffness inputs of the variable stiffness actuators"))
            for row, size, K in elastic_rows:
                P = param(name(f"P_{K.split('_', 1)[1]}"), size, n_p, "general",
                          f"d({K} (x_r - x))/dp at the reference: the stiffness inputs' torque")
                a.blocks[row, p] = -P
    return a
