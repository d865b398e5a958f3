"""The Fundamental Grasp Equation (MATH.md 1) as a stack of actuation levels.

The base (rigid joints) has the contact, hand-equilibrium, object-equilibrium and the two
congruence rows; its command is the pair (q, tau). Each level adds rows and moves the command
one step down:

* ``elastic_joints``  tau + K_q q - K_q q_r = 0                      command (q_r, tau)
* ``synergy``         x - S sigma = 0,  -S^T y + eta - Sigma sigma = 0  command (sigma, eta)
  where (x, y) is the command before it
* ``elastic_synergy`` eta + K_sigma sigma - K_sigma sigma_r = 0       command (sigma_r, eta)
* ``adaptive_synergy`` tau - R^T eta + E q = 0 (joint springs E, tendon tensions eta),
                      R q - sigma = 0 (tendon routing R)              command (sigma, eta)
  on rigid joints: q = S_a sigma - C_a tau with S_a = E^-1 R^T (R E^-1 R^T)^-1 and
  C_a = E^-1 - S_a R E^-1 (MATH.md 7).
"""

from __future__ import annotations

import sympy as sp

from ..blocks import BlockSystem, Equation, Parameter, Variable
from ..errors import ModelError

NAMED_STACKS = {
    "rigid": ("rigid joints", []),
    "elastic": ("elastic joints", ["elastic_joints"]),
    "hard_synergy": ("rigid joints and postural synergies", ["synergy"]),
    "soft_synergy": ("elastic joints and postural synergies", ["elastic_joints", "synergy"]),
    "soft_synergy_elastic": ("elastic joints, postural synergies and elastic synergies",
                             ["elastic_joints", "synergy", "elastic_synergy"]),
    "adaptive_synergy": ("adaptive synergies (tendon routing R, joint springs E)", ["adaptive_synergy"]),
}
LEVELS = ("elastic_joints", "synergy", "elastic_synergy", "adaptive_synergy")

SIZE_SYMBOLS = {name: sp.Symbol(name, integer=True, positive=True) for name in ("n_c", "n_q", "n_s", "n_w")}

# Sizes at which "generically invertible" is checked: an Allegro-like spatial hand, and the
# planar two-finger precision grasp of the thesis.
GENERIC_SIZES = {6: {"n_c": 12, "n_q": 16, "n_s": 2}, 3: {"n_c": 4, "n_q": 4, "n_s": 2}}


def resolve_levels(levels) -> tuple[str, list]:
    """A named stack or a list of level names -> (description, validated level list)."""
    if isinstance(levels, str):
        if levels not in NAMED_STACKS:
            raise ModelError(f"unknown stack {levels!r}; named stacks are {sorted(NAMED_STACKS)}, "
                             f"or pass a list of levels from {LEVELS}")
        return NAMED_STACKS[levels]
    levels = list(levels)
    for lv in levels:
        if lv not in LEVELS:
            raise ModelError(f"unknown level {lv!r}; levels are {LEVELS}")
    if len(set(levels)) != len(levels):
        raise ModelError(f"level stack {levels} repeats a level")
    if "elastic_joints" in levels and levels[0] != "elastic_joints":
        raise ModelError(f"level stack {levels}: elastic_joints acts on q and must come first")
    if "elastic_synergy" in levels and (
            "synergy" not in levels or levels.index("elastic_synergy") < levels.index("synergy")):
        raise ModelError(f"level stack {levels}: elastic_synergy needs a synergy level before it")
    if "adaptive_synergy" in levels and levels != ["adaptive_synergy"]:
        raise ModelError(f"level stack {levels}: adaptive_synergy acts on rigid joints and stands alone "
                         f"(its joint springs E replace elastic_joints)")
    return " + ".join(levels) or "rigid joints", levels


def _size(sizes: dict, name: str):
    value = sizes.get(name, SIZE_SYMBOLS[name])
    if isinstance(value, str):
        return sp.Symbol(value, integer=True, positive=True)
    if isinstance(value, int) and value <= 0:
        raise ModelError(f"size {name} must be a positive integer, got {value}")
    return value


def grasp(levels="soft_synergy_elastic", preload=True, n_w=6, object_jacobian=False, sizes=None) -> BlockSystem:
    """Build the FGE of MATH.md 1.3-1.4 for a hand with the given actuation levels.

    ``levels``: a named stack (``rigid``, ``elastic``, ``hard_synergy``, ``soft_synergy``,
    ``soft_synergy_elastic``) or a list of level names stacked in order.
    ``preload``: keep the geometric-stiffness terms Q, U, Sigma (dropped, not zeroed, if off).
    ``n_w``: 6 (spatial), 3 (planar), or a symbol name. ``object_jacobian``: write the object
    congruence as c_o - G^T J_o u = 0 with J_o a symbol of its own.
    ``sizes``: integers (or symbol names) for ``n_c``, ``n_q``, ``n_s``; symbolic by default.
    """
    description, stack = resolve_levels(levels)
    sizes = dict(sizes or {})
    unknown = set(sizes) - {"n_c", "n_q", "n_s"}
    if unknown:
        raise ModelError(f"unknown sizes {sorted(unknown)}; give n_c, n_q, n_s (n_w has its own argument)")
    if n_w not in (6, 3) and not isinstance(n_w, (str, sp.Symbol)):
        raise ModelError(f"n_w must be 6 (spatial), 3 (planar) or a symbol name, got {n_w!r}")
    n_w_size = sp.Symbol(n_w, integer=True, positive=True) if isinstance(n_w, str) else n_w
    n_c, n_q, n_s = _size(sizes, "n_c"), _size(sizes, "n_q"), _size(sizes, "n_s")

    P = {}

    def param(name, rows, cols, structure="general", meaning=""):
        P[name] = Parameter(name, rows, cols, structure, meaning)
        return P[name].sympy()

    G = param("G", n_w_size, n_c, meaning="grasp matrix")
    J = param("J", n_c, n_q, meaning="hand Jacobian in the object contact frames")
    K_c = param("K_c", n_c, n_c, "spd", "contact stiffness")
    Go_T = G.T
    if object_jacobian:
        Go_T = G.T * param("J_o", n_w_size, n_w_size, meaning="object Jacobian (G_t^T = G^T J_o)")
    if preload:
        Q = param("Q", n_q, n_q, meaning="d(J^T f)/dq at the reference")
        U = param("U", n_q, n_w_size, meaning="d(J^T f)/du at the reference")

    I = sp.Identity
    forces = [Variable("f", n_c, "force", "contact forces on the object"),
              Variable("tau", n_q, "force", "joint torques")]
    displacements = [Variable("q", n_q, "displacement", "joint displacements")]
    obj = Variable("u", n_w_size, "displacement", "object displacement")
    contacts = [Variable("c_h", n_c, "displacement", "hand contact-frame displacements"),
                Variable("c_o", n_c, "displacement", "object contact-frame displacements")]
    w_e = Variable("w_e", n_w_size, "wrench", "external wrench on the object")

    blocks = {("contact", "f"): I(n_c), ("contact", "c_h"): -K_c, ("contact", "c_o"): K_c,
              ("hand_equilibrium", "f"): -J.T, ("hand_equilibrium", "tau"): I(n_q),
              ("object_equilibrium", "f"): G, ("object_equilibrium", "w_e"): I(n_w_size),
              ("hand_congruence", "c_h"): I(n_c), ("hand_congruence", "q"): -J,
              ("object_congruence", "c_o"): I(n_c), ("object_congruence", "u"): -Go_T}
    if preload:
        blocks["hand_equilibrium", "u"] = -U
        blocks["hand_equilibrium", "q"] = -Q
    head = [Equation("contact", n_c, "virtual contact springs", "constitutive"),
            Equation("hand_equilibrium", n_q, "kineto-static duality, with preload", "equilibrium")]
    middle = [Equation("object_equilibrium", n_w_size, "object equilibrium", "equilibrium"),
              Equation("hand_congruence", n_c, "hand contact-frame congruence", "congruence"),
              Equation("object_congruence", n_c, "object contact-frame congruence", "congruence")]
    tail = []

    def elastic(row, x, size, K, ref_meaning):
        """An elastic level on the command pair (x, y): y + K x - K x_r = 0, command x_r."""
        x_r = f"{x}_r"
        displacements.append(Variable(x_r, size, "displacement", ref_meaning))
        tail.append(Equation(row, size, f"{dual} = {K.name} ({x_r} - {x})", "constitutive"))
        blocks.update({(row, dual): I(size), (row, x): K, (row, x_r): -K})
        return x_r

    command, dual = "q", "tau"
    for level in stack:
        if level == "elastic_joints":
            command = elastic("joint_elasticity", "q", n_q, param("K_q", n_q, n_q, "spd", "joint stiffness"),
                              "joint reference displacements")
        elif level == "synergy":
            S = param("S", n_q, n_s, meaning="synergy matrix")
            forces.append(Variable("eta", n_s, "force", "synergy generalized forces"))
            displacements.append(Variable("sigma", n_s, "displacement", "synergy displacements"))
            head.append(Equation("synergy_equilibrium", n_s, "duality at synergy level", "equilibrium"))
            tail.append(Equation("synergy_map", n_q, f"{command} = S sigma", "congruence"))
            blocks.update({("synergy_equilibrium", dual): -S.T, ("synergy_equilibrium", "eta"): I(n_s),
                           ("synergy_map", command): I(n_q), ("synergy_map", "sigma"): -S})
            if preload:
                blocks["synergy_equilibrium", "sigma"] = -param(
                    "Sigma", n_s, n_s, meaning="d(S^T tau)/dsigma at the reference")
            command, dual = "sigma", "eta"
        elif level == "elastic_synergy":
            command = elastic("synergy_elasticity", "sigma", n_s,
                              param("K_sigma", n_s, n_s, "spd", "synergy stiffness"), "synergy references")
        elif level == "adaptive_synergy":
            R = param("R", n_s, n_q, meaning="tendon routing")
            E = param("E", n_q, n_q, "spd", "joint springs")
            forces.append(Variable("eta", n_s, "force", "tendon tensions"))
            displacements.append(Variable("sigma", n_s, "displacement", "tendon displacements"))
            tail.append(Equation("adaptive_equilibrium", n_q, "tau = R^T eta - E q", "constitutive"))
            tail.append(Equation("tendon_congruence", n_s, "sigma = R q", "congruence"))
            blocks.update({("adaptive_equilibrium", "tau"): I(n_q), ("adaptive_equilibrium", "eta"): -R.T,
                           ("adaptive_equilibrium", "q"): E, ("tendon_congruence", "q"): R,
                           ("tendon_congruence", "sigma"): -I(n_s)})
            command, dual = "sigma", "eta"

    # Inputs last (w_e, then the command), as in MATH.md 1.3.
    cmd_var = next(v for v in displacements if v.name == command)
    displacements.remove(cmd_var)
    variables = forces + [obj] + contacts + displacements + [w_e, cmd_var]
    equations = head + middle + tail

    defaults = GENERIC_SIZES.get(n_w_size, GENERIC_SIZES[6])
    generic = {size: defaults.get(key, 6)
               for size, key in ((n_c, "n_c"), (n_q, "n_q"), (n_s, "n_s"), (n_w_size, "n_w"))
               if isinstance(size, sp.Symbol)}
    name = levels if isinstance(levels, str) else "+".join(stack) or "rigid"
    title = (f"FGE [{name}] {description}, {'with' if preload else 'without'} preload, "
             f"{'spatial' if n_w_size == 6 else 'planar' if n_w_size == 3 else 'n_w = ' + str(n_w_size)}")
    return BlockSystem(
        title=title,
        variables=variables,
        equations=equations,
        parameters=P,
        blocks=blocks,
        default_inputs=("w_e", command),
        named_blocks={"grasp_compliance": ("u", "w_e"),
                      "force_transmission": ("f", "w_e"),
                      "controllable_internal_forces": ("f", command),
                      "controllable_object_displacements": ("u", command)},
        pivot_names={"f": "K"},
        generic_sizes=generic,
        fixed_sizes={k: v for k, v in (("n_c", n_c), ("n_q", n_q), ("n_s", n_s), ("n_w", n_w_size))
                     if isinstance(v, int)},
    )
