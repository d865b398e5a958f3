"""The Fundamental Loco-Manipulation Equation (MATH.md 4): a compliant humanoid whose chains
start at a floating base and touch a fixed environment (feet, knees, hands, torso).

Rows: contact f - K_c c_r = 0; robot congruence c_r - J q - G_b^T u = 0; joint equilibrium
-J^T f + tau - U u - Q q = 0; base equilibrium G_b f + Q_b q + U_b u - w_e = 0; joint
elasticity tau + K_q q - K_q q_r = 0; centre of mass x_g - J_g q - J_gb u = 0. f is the force
the robot exerts on the environment.
"""

from __future__ import annotations

import sympy as sp

from ..blocks import BlockSystem, Equation, Parameter, Variable
from ..errors import ModelError

n_c, n_q = (sp.Symbol(n, integer=True, positive=True) for n in ("n_c", "n_q"))
# Generic sizes for invertibility checks: a TALOS-like stance, 8 foot points and 2 hands
# (30 force components) on 32 joints.
GENERIC = {n_c: 30, n_q: 32}


def humanoid(joints="elastic", geometric=True, com=True) -> BlockSystem:
    """The FLME; ``joints`` elastic (inputs q_r, w_e) or rigid (inputs q, w_e); ``geometric``
    keeps Q, U, Q_b, U_b (the geometric and gravity terms); ``com`` adds the centre of mass."""
    if joints not in ("elastic", "rigid"):
        raise ModelError(f"joints must be 'elastic' or 'rigid', got {joints!r}")
    P = {}

    def param(name, rows, cols, structure="general", meaning=""):
        P[name] = Parameter(name, rows, cols, structure, meaning)
        return P[name].sympy()

    G_b = param("G_b", 6, n_c, meaning="contact forces to the base wrench (stance matrix)")
    J = param("J", n_c, n_q, meaning="contact Jacobian")
    K_c = param("K_c", n_c, n_c, "spd", "contact stiffness")
    I = sp.Identity
    variables = [Variable("f", n_c, "force", "contact forces, robot on environment"),
                 Variable("tau", n_q, "force", "joint torques"),
                 Variable("u", 6, "displacement", "floating-base displacement"),
                 Variable("c_r", n_c, "displacement", "robot contact-frame displacements"),
                 Variable("q", n_q, "displacement", "joint displacements")]
    equations = [Equation("contact", n_c, "f = K_c c_r (environment fixed)", "constitutive"),
                 Equation("robot_congruence", n_c, "c_r = J q + G_b^T u", "congruence"),
                 Equation("joint_equilibrium", n_q, "J^T f + U u + Q q = tau", "equilibrium"),
                 Equation("base_equilibrium", 6, "G_b f + Q_b q + U_b u = w_e", "equilibrium")]
    blocks = {("contact", "f"): I(n_c), ("contact", "c_r"): -K_c,
              ("robot_congruence", "c_r"): I(n_c), ("robot_congruence", "q"): -J,
              ("robot_congruence", "u"): -G_b.T,
              ("joint_equilibrium", "f"): -J.T, ("joint_equilibrium", "tau"): I(n_q),
              ("base_equilibrium", "f"): G_b, ("base_equilibrium", "w_e"): -I(6)}
    if geometric:
        blocks["joint_equilibrium", "u"] = -param("U", n_q, 6, meaning="d(J^T f)/du and gravity")
        blocks["joint_equilibrium", "q"] = -param("Q", n_q, n_q, meaning="d(J^T f)/dq and gravity")
        blocks["base_equilibrium", "q"] = param("Q_b", 6, n_q, meaning="d(G_b f)/dq and gravity")
        blocks["base_equilibrium", "u"] = param("U_b", 6, 6, meaning="d(G_b f)/du and gravity")
    if com:
        variables.append(Variable("x_g", 3, "displacement", "centre-of-mass displacement"))
        equations.append(Equation("centre_of_mass", 3, "x_g = J_g q + J_gb u", "congruence"))
        blocks.update({("centre_of_mass", "x_g"): I(3),
                       ("centre_of_mass", "q"): -param("J_g", 3, n_q, meaning="CoM Jacobian (joints)"),
                       ("centre_of_mass", "u"): -param("J_gb", 3, 6, meaning="CoM Jacobian (base)")})
    command = "q"
    if joints == "elastic":
        K_q = param("K_q", n_q, n_q, "spd", "joint stiffness")
        equations.append(Equation("joint_elasticity", n_q, "tau = K_q (q_r - q)", "constitutive"))
        blocks.update({("joint_elasticity", "tau"): I(n_q), ("joint_elasticity", "q"): K_q,
                       ("joint_elasticity", "q_r"): -K_q})
        command = "q_r"
    cmd = next((v for v in variables if v.name == command), None)
    if cmd is not None:
        variables.remove(cmd)
    else:
        cmd = Variable("q_r", n_q, "displacement", "joint reference displacements")
    variables += [cmd, Variable("w_e", 6, "wrench", "external wrench on the base (payload)")]
    named = {"controllable_contact_forces": ("f", command), "base_displacements": ("u", command),
             "base_compliance": ("u", "w_e"), "force_transmission": ("f", "w_e")}
    if com:
        named["com_displacements"] = ("x_g", command)
    title = (f"FLME [{joints} joints{', geometric terms' if geometric else ''}{', CoM' if com else ''}]")
    return BlockSystem(title=title, variables=variables, equations=equations, parameters=P, blocks=blocks,
                       default_inputs=(command, "w_e"), named_blocks=named, pivot_names={"f": "K"},
                       generic_sizes=dict(GENERIC), fixed_sizes={})
