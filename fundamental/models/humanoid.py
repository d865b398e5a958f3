"""The Fundamental Loco-Manipulation Equation (docs/theory/flme.md): the whole-body preset of a compliant
humanoid whose chains start at a floating base and touch a fixed environment (feet, knees,
hands, torso), in the names of docs/theory/flme.md.

Rows: contact f - K_c c_r = 0; robot congruence c_r - J q - G_b^T u = 0; joint equilibrium
-J^T f + tau - U u - Q q = 0; base equilibrium G_b f + Q_b q + U_b u - w_e = 0; joint
elasticity tau + K_q q - K_q q_r = 0; centre of mass x_g - J_g q - J_gb u = 0. f is the force
the robot exerts on the environment.
"""

from __future__ import annotations

from ..checks import arguments
from ..core.blocks import BlockSystem
from ..errors import ModelError
from .wholebody import Body, Chains, Contacts, wholebody

# Generic sizes for invertibility checks: a TALOS-like stance, 8 foot points and 2 hands
# (30 force components) on 32 joints.
GENERIC = {"n_c": 30, "n_q": 32}
HUMANOID_SYMBOLS = {"controllable_contact_forces": "R_f", "base_displacements": "R_u", "com_displacements": "R_g",
                    "base_compliance": "C_b", "force_transmission": "T_f"}
HUMANOID_NAMES = {"f_contact": "f", "c_contact": "c_r", "K_contact": "K_c", "J_contact": "J",
                  "G_base_contact": "G_b", "u_base": "u", "w_base": "w_e", "q_robot": "q", "tau_robot": "tau",
                  "robot_equilibrium": "joint_equilibrium", "contact_contact": "contact",
                  "contact_congruence": "robot_congruence", "Q_robot": "Q", "U_robot_base": "U",
                  "Q_base_robot": "Q_b", "U_base_base": "U_b", "x_g_robot": "x_g", "J_g_robot": "J_g",
                  "J_gb_robot": "J_gb", "centre_of_mass_robot": "centre_of_mass"}


@arguments()
def humanoid(joints="elastic", geometric=True, com=True) -> BlockSystem:
    """The FLME of a compliant humanoid (docs/theory/flme.md).

    Args:
        joints: ``elastic`` (inputs q_r, w_e) or ``rigid`` (inputs q, w_e).
        geometric: keep Q, U, Q_b, U_b (the geometric and gravity terms).
        com: add the centre-of-mass row (x_g).

    Returns:
        The BlockSystem.

    Raises:
        ModelError: an unknown joint model.
    """
    if joints not in ("elastic", "rigid"):
        raise ModelError(f"joints must be 'elastic' or 'rigid', got {joints!r}")
    command = "q_r" if joints == "elastic" else "q"
    named = {"controllable_contact_forces": ("f", command), "base_displacements": ("u", command),
             "base_compliance": ("u", "w_e"), "force_transmission": ("f", "w_e")}
    if com:
        named["com_displacements"] = ("x_g", command)
    return wholebody(
        [Body("ground", floating=False), Body("base")],
        [Chains("robot", "base", levels="elastic" if joints == "elastic" else "rigid", com=com)],
        [Contacts("contact", "robot", "ground")],
        geometric=geometric, body_geometric=geometric, rename=HUMANOID_NAMES,
        title=f"FLME [{joints} joints{', geometric terms' if geometric else ''}{', CoM' if com else ''}]",
        named_blocks=named, block_symbols={k: v for k, v in HUMANOID_SYMBOLS.items() if k in named},
        pivot_names={"f": "K"}, generic_sizes=GENERIC, commands_first=True,
        param_order=("G_b", "J", "K_c", "U", "Q", "Q_b", "U_b", "J_g", "J_gb", "K_q"))
