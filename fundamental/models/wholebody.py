"""The Fundamental Whole-Body interaction Equation (docs/theory/flme.md): one builder for grasps,
humanoids and humanoids that manipulate.

A model is bodies (fixed or floating), chain sets (joints rooted on a body, with actuation
levels), and contact sets (the links of a chain set, or a body, against another body, with a
contact stiffness). Per contact set: a constitutive row and one congruence row per side; per
floating body: an equilibrium row; per chain set: a joint equilibrium and its actuation rows,
and, with ``com``, a centre-of-mass row. ``grasp`` and ``humanoid`` are presets of it.

Signs: f_k is the force the chain side of contact set k exerts on the touched body B::

    contact            f_k - K_k c_k + K_k c_kB = 0            (c_kB only if B floats)
    chain congruence   c_k - J_k q_A - G_{R,k}^T u_R = 0       (u_R only if the root R floats)
    body congruence    c_kB - G_{B,k}^T u_B = 0
    joint equilibrium  -sum_k J_k^T f_k + tau_A - Q q_A - sum_X U_X u_X = 0
    body equilibrium   s (sum_{k into X} G_{X,k} f_k - sum_{k out of X} G_{X,k} f_k + w_X)
                       + Q_X q + sum_Y U_{X,Y} u_Y = 0
    centre of mass     x_g - J_g q_A - J_gb u_R = 0

with s = -1 for a body that only carries chains (a humanoid's base: G_b f - w_e = 0, docs/theory/flme.md)
and s = +1 otherwise (a grasped object: G f + w_e = 0, docs/theory/fge.md). Every name can be renamed
(``rename``) so that presets print in the names of docs/theory.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..checks import arguments
from ..core.blocks import BlockSystem, Equation, Parameter, Variable
from ..core.sizes import block_size as size
from ..errors import ModelError
from .actuation import actuate, resolve_levels


def _name(value, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{what}: expected a name (non-empty text), got {type(value).__name__} {value!r}")
    return value


def _flag(value, what: str) -> bool:
    if not isinstance(value, bool):
        raise ModelError(f"{what}: expected True or False, got {type(value).__name__} {value!r}")
    return value


@dataclass(frozen=True)
class Body:
    """A body: fixed (the palm, the ground) or floating (an object, a base), with its twist size n_w."""
    name: str
    floating: bool = True
    n_w: object = 6          # twist / wrench dimension: 6 spatial, 3 planar, or a size name

    def __post_init__(self):
        _name(self.name, "name of a body")
        _flag(self.floating, f"floating of body {self.name}")
        size(self.n_w, f"n_w of body {self.name}")


@dataclass(frozen=True)
class Chains:
    """A chain set rooted on a body: n_q joints, actuation ``levels`` (a named stack or a list),
    n_s synergies if the levels use them, a centre-of-mass row with ``com``."""
    name: str
    root: str
    n_q: object = "n_q"
    levels: object = "rigid"
    n_s: object = "n_s"
    com: bool = False
    n_p: object = "n_p"  # stiffness inputs, with a variable_stiffness level

    def __post_init__(self):
        _name(self.name, "name of a chain set")
        _name(self.root, f"root of chain set {self.name}")
        for what in ("n_q", "n_s", "n_p"):
            size(getattr(self, what), f"{what} of chain set {self.name}")
        _flag(self.com, f"com of chain set {self.name}")
        resolve_levels(self.levels)  # checked here, not when a model is built of it


@dataclass(frozen=True)
class Contacts:
    """A contact set: the links of chain set (or the body) ``side`` against ``body``."""
    name: str
    side: str
    body: str
    n_c: object = "n_c"
    model: str = ""

    def __post_init__(self):
        _name(self.name, "name of a contact set")
        _name(self.side, f"side of contact set {self.name}")
        _name(self.body, f"body of contact set {self.name}")
        size(self.n_c, f"n_c of contact set {self.name}")
        if not isinstance(self.model, str):
            raise ModelError(f"model of contact set {self.name}: expected text, got {self.model!r}")


class _Builder:
    def __init__(self, rename):
        self.rename = dict(rename or {})
        self.P, self.blocks = {}, {}

    def name(self, default: str) -> str:
        return self.rename.get(default, default)

    def param(self, name, rows, cols, structure="general", meaning="", preload=False):
        """Declare a parameter (under its renamed name) and return its SymPy symbol."""
        name = self.name(name)
        self.P[name] = Parameter(name, rows, cols, structure, meaning, preload)
        return self.P[name].sympy()

    def put(self, row, col, block):
        self.blocks[self.name(row), self.name(col)] = block


def _check(bodies, chains, contacts):
    for what, items, kind in (("bodies", bodies, Body), ("chains", chains, Chains), ("contacts", contacts, Contacts)):
        if not all(isinstance(x, kind) for x in items):
            raise ModelError(f"{what}: expected a list of {kind.__name__}, got {[type(x).__name__ for x in items]}")
    names = [b.name for b in bodies] + [c.name for c in chains] + [k.name for k in contacts]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ModelError(f"bodies, chain sets and contact sets need distinct names; repeated: {dup}")
    by_body = {b.name: b for b in bodies}
    by_chain = {c.name: c for c in chains}
    for c in chains:
        if c.root not in by_body:
            raise ModelError(f"chain set {c.name!r}: root {c.root!r} is not a body; bodies: {sorted(by_body)}")
        if c.com and not by_body[c.root].floating:
            raise ModelError(f"chain set {c.name!r}: a centre-of-mass row needs a floating root, "
                             f"{c.root!r} is fixed")
    for k in contacts:
        if k.body not in by_body:
            raise ModelError(f"contact set {k.name!r}: body {k.body!r} is not a body; bodies: {sorted(by_body)}")
        if k.side not in by_chain and k.side not in by_body:
            raise ModelError(f"contact set {k.name!r}: side {k.side!r} is neither a chain set nor a body")
        if k.side == k.body:
            raise ModelError(f"contact set {k.name!r}: a body cannot touch itself")
    if not any(b.floating for b in bodies):
        raise ModelError("a whole-body model needs at least one floating body (nothing would move)")
    return by_body, by_chain


def wholebody(bodies, chains, contacts, geometric=True, body_geometric=True, rename=None, title=None,
              named_blocks=None, generic_sizes=None, object_jacobian=False, pivot_names=None,
              fixed_sizes=None, commands_first=False, param_order=(), block_symbols=None,
              world_load=False) -> BlockSystem:
    """Build the FWBE. ``geometric``: Q, U (and Sigma) in the joint equilibria; ``body_geometric``:
    Q_X, U_XY in the floating bodies' equilibria. ``object_jacobian``: write the body-side
    congruence with G^T J_o (a symbol of its own). Inputs are the external wrenches, then the
    chain sets' commands (docs/theory/fge.md), or the other way round with ``commands_first``
    (docs/theory/flme.md: q_r, w_e). ``param_order``: parameter names to list first, in this order (the
    order random instances are drawn in and generated C takes its inputs in). ``block_symbols``:
    the symbol a paper writes for each named block (``C_g``, ``R_f``, ...).

    Raises:
        ModelError: an argument of the wrong kind (named: the lists, the flags, a size that is
            not a positive integer up to ``MAX_SIZE`` or a symbol), names repeat, a chain's root or a contact's body is not a body, a side is
            neither a chain set nor a body, a body touches itself, a centre-of-mass row sits on
            a fixed root, no body floats, or a level stack is invalid.
    """
    for what, items in (("bodies", bodies), ("chains", chains), ("contacts", contacts)):
        if not isinstance(items, (list, tuple)):
            raise ModelError(f"{what}: expected a list, got {type(items).__name__}")
    for what, value in (("geometric", geometric), ("body_geometric", body_geometric),
                        ("object_jacobian", object_jacobian), ("commands_first", commands_first),
                        ("world_load", world_load)):
        _flag(value, what)
    if title is not None:
        _name(title, "title")
    for what, value in (("rename", rename), ("named_blocks", named_blocks), ("generic_sizes", generic_sizes),
                        ("pivot_names", pivot_names), ("fixed_sizes", fixed_sizes), ("block_symbols", block_symbols)):
        if value is not None and (not isinstance(value, dict) or not all(isinstance(k, str) for k in value)):
            raise ModelError(f"{what}: expected a dict keyed by names, got {type(value).__name__} {value!r:.60}")
    if rename and not all(isinstance(v, str) and v for v in rename.values()):
        raise ModelError(f"rename: expected names (non-empty text) for the new names, got {list(rename.values())!r:.60}")
    if isinstance(param_order, (str, bytes)) or not isinstance(param_order, (list, tuple)) \
            or not all(isinstance(n, str) for n in param_order):
        raise ModelError(f"param_order: expected a list of parameter names, got {type(param_order).__name__} "
                         f"{param_order!r:.60}")
    bodies, chains, contacts = list(bodies), list(chains), list(contacts)
    by_body, by_chain = _check(bodies, chains, contacts)
    b = _Builder(rename)
    I = sp.Identity
    floating = [x for x in bodies if x.floating]
    n_w = {x.name: size(x.n_w, f"n_w of body {x.name}") for x in bodies}
    u = {x.name: b.name(f"u_{x.name}") for x in floating}
    w = {x.name: b.name(f"w_{x.name}") for x in floating}

    forces, body_disp, contact_disp, joint_disp, com_disp = [], [], [], [], []
    head, eq_rows, cong_rows, com_rows, tail = [], [], [], [], []
    inputs, commands = [], []

    # contact sets: forces, displacements, the constitutive and congruence rows
    touched = {}   # body -> [(contact set, sign)]: + for forces into the body, - for reactions
    for k in contacts:
        n_c = size(k.n_c, f"n_c of contact set {k.name}")
        f, c = b.name(f"f_{k.name}"), b.name(f"c_{k.name}")
        forces.append(Variable(f, n_c, "force", f"contact forces of {k.name} ({k.side} on {k.body})"))
        contact_disp.append(Variable(c, n_c, "displacement", f"{k.side}-side contact-frame displacements"))
        K = b.param(f"K_{k.name}", n_c, n_c, "spd", f"contact stiffness of {k.name}")
        row = f"contact_{k.name}"
        head.append(Equation(b.name(row), n_c, "virtual contact springs" + (f" ({k.model})" if k.model else ""),
                             "constitutive"))
        b.put(row, f, I(n_c))
        b.put(row, c, -K)
        cong = f"{k.name}_congruence"
        cong_rows.append(Equation(b.name(cong), n_c, f"{k.side}-side contact-frame congruence", "congruence"))
        b.put(cong, c, I(n_c))
        root = by_chain[k.side].root if k.side in by_chain else k.side
        if k.side in by_chain:
            J = b.param(f"J_{k.name}", n_c, size(by_chain[k.side].n_q, f"n_q of chain set {k.side}"), meaning=f"Jacobian of {k.name}")
            b.put(cong, f"q_{k.side}", -J)
        if by_body[root].floating:
            G_r = b.param(f"G_{root}_{k.name}", n_w[root], n_c, meaning=f"{k.name} forces to the wrench on {root}")
            b.put(cong, u[root], -G_r.T)
            touched.setdefault(root, []).append((k, -1, G_r))
        if by_body[k.body].floating:
            cb = b.name(f"c_{k.name}_{k.body}")
            contact_disp.append(Variable(cb, n_c, "displacement", f"{k.body}-side contact-frame displacements"))
            b.put(row, cb, K)
            G = b.param(f"G_{k.body}_{k.name}", n_w[k.body], n_c, meaning=f"grasp matrix of {k.name} on {k.body}")
            Gt = G.T * b.param(f"J_o_{k.body}", n_w[k.body], n_w[k.body], meaning="object Jacobian (G_t^T = G^T J_o)") \
                if object_jacobian else G.T
            bc = f"{k.body}_{k.name}_congruence"
            cong_rows.append(Equation(b.name(bc), n_c, f"{k.body}-side contact-frame congruence", "congruence"))
            b.put(bc, cb, I(n_c))
            b.put(bc, u[k.body], -Gt)
            touched.setdefault(k.body, []).append((k, 1, G))

    # chain sets: joint equilibrium, geometric terms, actuation, centre of mass
    for ch in chains:
        n_q, n_s = size(ch.n_q, f"n_q of chain set {ch.name}"), size(ch.n_s, f"n_s of chain set {ch.name}")
        q, tau = b.name(f"q_{ch.name}"), b.name(f"tau_{ch.name}")
        forces.append(Variable(tau, n_q, "force", f"joint torques of {ch.name}"))
        row = f"{ch.name}_equilibrium"
        head.append(Equation(b.name(row), n_q, "kineto-static duality" + (", with preload" if geometric else ""),
                             "equilibrium"))
        b.put(row, tau, I(n_q))
        mine = [k for k in contacts if k.side == ch.name]
        for k in mine:
            b.put(row, f"f_{k.name}", -b.P[b.name(f"J_{k.name}")].sympy().T)
        if geometric:
            coupled = [x.name for x in floating if x.name == ch.root or any(k.body == x.name for k in mine)]
            for x in coupled:  # the chain's own bodies first, in the order of ``bodies``
                b.put(row, u[x], -b.param(f"U_{ch.name}_{x}", n_q, n_w[x], meaning=f"d(J^T f)/du_{x} at the reference",
                                                    preload=True))
            b.put(row, q, -b.param(f"Q_{ch.name}", n_q, n_q, meaning="d(J^T f)/dq at the reference", preload=True))
        _, stack = resolve_levels(ch.levels)
        act = actuate(stack, n_q, n_s, b.param, b.name, geometric, q=q, tau=tau,
                      n_p=size(ch.n_p, f"n_p of chain set {ch.name}"))
        forces += act.forces
        head += act.head
        tail += act.tail
        b.blocks.update(act.blocks)
        joint_disp.append(Variable(q, n_q, "displacement", f"joint displacements of {ch.name}"))
        joint_disp += act.displacements
        cmd = next(v for v in joint_disp if v.name == act.command)
        joint_disp.remove(cmd)
        commands.append(cmd)
        commands += act.extra
        if ch.com:
            xg, crow = b.name(f"x_g_{ch.name}"), f"centre_of_mass_{ch.name}"
            com_disp.append(Variable(xg, 3, "displacement", "centre-of-mass displacement"))
            com_rows.append(Equation(b.name(crow), 3, "x_g = J_g q + J_gb u", "congruence"))
            b.put(crow, xg, I(3))
            b.put(crow, q, -b.param(f"J_g_{ch.name}", 3, n_q, meaning="CoM Jacobian (joints)"))
            b.put(crow, u[ch.root], -b.param(f"J_gb_{ch.name}", 3, n_w[ch.root], meaning="CoM Jacobian (base)"))

    # floating bodies: displacement, external wrench, equilibrium
    for x in floating:
        body_disp.append(Variable(u[x.name], n_w[x.name], "displacement", f"{x.name} displacement"))
        inputs.append(Variable(w[x.name], n_w[x.name], "wrench", f"external wrench on {x.name}"))
        here = touched.get(x.name, [])
        s = 1 if any(sign > 0 for _, sign, _ in here) else -1
        row = f"{x.name}_equilibrium"
        eq_rows.append(Equation(b.name(row), n_w[x.name], f"{x.name} equilibrium", "equilibrium"))
        for k, sign, G in here:
            b.put(row, f"f_{k.name}", s * sign * G)
        b.put(row, w[x.name], s * I(n_w[x.name]))
        if world_load and s > 0 and geometric:
            b.put(row, u[x.name], b.param(f"W_{x.name}", n_w[x.name], n_w[x.name], "deficient", preload=True,
                                          meaning=f"d(w_0)/du_{x.name}: the world-fixed reference load seen from "
                                                  f"the turning {x.name}"))
        if body_geometric:
            for ch in chains:
                if ch.root == x.name or any(k.side == ch.name and k.body == x.name for k in contacts):
                    b.put(row, f"q_{ch.name}", b.param(f"Q_{x.name}_{ch.name}", n_w[x.name], size(ch.n_q, f"n_q of chain set {ch.name}"),
                                                      meaning=f"d(G f)/dq on {x.name}, with gravity",
                                                      preload=True))
            linked = {y for k, _, _ in here for y in (k.body, by_chain[k.side].root if k.side in by_chain else k.side)
                      if by_body[y].floating}
            for y in [z.name for z in floating if z.name in linked]:
                b.put(row, u[y], b.param(f"U_{x.name}_{y}", n_w[x.name], n_w[y],
                                         meaning=f"d(G f)/du_{y} on {x.name}, with gravity", preload=True))

    inputs = commands + inputs if commands_first else inputs + commands
    variables = forces + body_disp + contact_disp + joint_disp + com_disp + inputs
    equations = head + eq_rows + cong_rows + com_rows + tail
    rank = {n: i for i, n in enumerate(param_order)}
    params = {n: b.P[n] for n in sorted(b.P, key=lambda n: rank.get(n, len(rank)))}
    symbols = {s for v in variables for s in sp.sympify(v.size).free_symbols}
    generic = {s: (generic_sizes or {}).get(str(s), 6) for s in symbols}
    return BlockSystem(
        title=title or "FWBE [" + ", ".join([x.name + (" (floating)" if x.floating else " (fixed)") for x in bodies]
                                            + [f"{c.name} on {c.root}" for c in chains]) + "]",
        variables=variables, equations=equations, parameters=params, blocks=b.blocks,
        default_inputs=tuple(v.name for v in inputs),
        named_blocks=named_blocks if named_blocks is not None else _default_named(contacts, floating, commands, b),
        pivot_names=pivot_names or {}, generic_sizes=generic, fixed_sizes=dict(fixed_sizes or {}),
        block_symbols=dict(block_symbols or {}), bodies=tuple((u[x.name], w[x.name]) for x in floating))


def _default_named(contacts, floating, commands, b) -> dict:
    named = {}
    for k in contacts:
        for cmd in commands:
            named[f"controllable_forces_{k.name}" + (f"_{cmd.name}" if len(commands) > 1 else "")] = \
                (b.name(f"f_{k.name}"), cmd.name)
    for x in floating:
        u, w = b.name(f"u_{x.name}"), b.name(f"w_{x.name}")
        named[f"compliance_{x.name}"] = (u, w)
        for cmd in commands:
            named[f"controllable_displacements_{x.name}" + (f"_{cmd.name}" if len(commands) > 1 else "")] = (u, cmd.name)
    return named


@arguments()
def humanoid_with_box(joints="elastic", geometric=True, com=True) -> BlockSystem:
    """A humanoid carrying a box: two floating bodies (base, box), the feet on the ground and
    the hands on the box. Inputs: the joint references (or joints), the wrenches on base and box."""
    if joints not in ("elastic", "rigid"):
        raise ModelError(f"joints: expected 'elastic' or 'rigid', got {joints!r}")
    levels = "elastic" if joints == "elastic" else "rigid"
    return wholebody(
        [Body("ground", floating=False), Body("base"), Body("box")],
        [Chains("robot", "base", levels=levels, com=com)],
        [Contacts("feet", "robot", "ground", "n_f"), Contacts("hands", "robot", "box", "n_h")],
        geometric=geometric, body_geometric=geometric,
        rename={"q_robot": "q", "tau_robot": "tau", "q_r": "q_r", "u_base": "u", "w_base": "w_e",
                "u_box": "u_o", "w_box": "w_o", "x_g_robot": "x_g", "J_g_robot": "J_g", "J_gb_robot": "J_gb",
                "G_base_feet": "G_bf", "G_base_hands": "G_bh", "G_box_hands": "G_o",
                "K_feet": "K_f", "K_hands": "K_h", "J_feet": "J_f", "J_hands": "J_h",
                "Q_robot": "Q", "U_robot_base": "U", "U_robot_box": "U_o",
                "Q_base_robot": "Q_b", "U_base_base": "U_b", "U_base_box": "U_bo",
                "Q_box_robot": "Q_o", "U_box_box": "U_oo", "U_box_base": "U_ob",
                "robot_equilibrium": "joint_equilibrium", "centre_of_mass_robot": "centre_of_mass"},
        title=f"FWBE: humanoid carrying a box [{joints} joints{', geometric terms' if geometric else ''}"
              f"{', CoM' if com else ''}]",
        named_blocks={"controllable_foot_forces": ("f_feet", "q_r" if joints == "elastic" else "q"),
                      "controllable_hand_forces": ("f_hands", "q_r" if joints == "elastic" else "q"),
                      "box_displacements": ("u_o", "q_r" if joints == "elastic" else "q"),
                      "base_displacements": ("u", "q_r" if joints == "elastic" else "q"),
                      "box_compliance": ("u_o", "w_o"), "base_compliance": ("u", "w_e"),
                      **({"com_displacements": ("x_g", "q_r" if joints == "elastic" else "q")} if com else {})},
        block_symbols={"base_displacements": "R_u", "base_compliance": "C_b", **({"com_displacements": "R_g"} if com else {})},
        generic_sizes={"n_f": 24, "n_h": 6, "n_q": 32}, commands_first=True,
        pivot_names={"f_feet": "K_F", "f_hands": "K_H"})
