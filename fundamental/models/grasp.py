"""The Fundamental Grasp Equation (docs/theory/fge.md): the whole-body preset with a fixed palm, one
floating object and one chain set (the hand), in the names of docs/theory/fge.md.

The base (rigid joints) has the contact, hand-equilibrium, object-equilibrium and the two
congruence rows; its command is the pair (q, tau). Each actuation level adds rows and moves
the command one step down; the table of levels, their rows and commands is in
``fundamental.models.actuation``.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from ..core.blocks import BlockSystem
from ..errors import ModelError
from .actuation import NAMED_STACKS, resolve_levels
from .wholebody import Body, Chains, Contacts, size, wholebody

SIZE_NAMES = ("n_c", "n_q", "n_s", "n_p")
SIZE_SYMBOLS = {name: sp.Symbol(name, integer=True, positive=True) for name in ("n_c", "n_q", "n_s", "n_w", "n_p")}

# Sizes at which "generically invertible" is checked: an Allegro-like spatial hand, and the
# planar two-finger precision grasp of the thesis.
GENERIC_SIZES = {6: {"n_c": 12, "n_q": 16, "n_s": 2, "n_p": 16}, 3: {"n_c": 4, "n_q": 4, "n_s": 2, "n_p": 4}}


# The symbols of the named blocks (docs/theory/canonical-forms.md).
GRASP_SYMBOLS = {"grasp_compliance": "C_g", "force_transmission": "T_f",
                 "controllable_internal_forces": "R_f", "controllable_object_displacements": "R_u",
                 "stiffness_internal_forces": "R_fp", "stiffness_object_displacements": "R_up"}

GRASP_NAMES = {"f_contact": "f", "c_contact": "c_h", "c_contact_object": "c_o", "K_contact": "K_c",
               "J_contact": "J", "G_object_contact": "G", "J_o_object": "J_o", "contact_contact": "contact",
               "contact_congruence": "hand_congruence", "object_contact_congruence": "object_congruence",
               "u_object": "u", "w_object": "w_e", "q_hand": "q", "tau_hand": "tau",
               "U_hand_object": "U", "Q_hand": "Q", "W_object": "W"}


def grasp(levels="soft_synergy_elastic", preload=True, n_w=6, object_jacobian=False, sizes=None,
          world_load=False) -> BlockSystem:
    """Build the FGE of docs/theory/fge.md for a hand with the given actuation levels: the
    whole-body preset with a fixed palm, one floating object and one chain set (the hand).

    ``levels``: a named stack (``rigid``, ``elastic``, ``hard_synergy``, ``soft_synergy``,
    ``soft_synergy_elastic``, ``adaptive_synergy``) or a list of level names stacked in order.
    ``preload``: keep the geometric-stiffness terms Q, U, Sigma (dropped, not zeroed, if off).
    ``n_w``: 6 (spatial), 3 (planar), or a symbol name. ``object_jacobian``: write the object
    congruence as c_o - G^T J_o u = 0 with J_o a symbol of its own. ``world_load``: the reference
    load (the one the preload balances: the object's weight) is fixed in the world, so the object
    equilibrium gains W u with W = d(w_0)/du (a preload term; docs/theory/manifold.md).
    ``sizes``: integers (or symbol names) for ``n_c``, ``n_q``, ``n_s``, ``n_p``; symbolic by default.

    Raises:
        ModelError: an unknown stack or level; an unknown size name; a size that is not a
            positive integer up to ``wholebody.MAX_SIZE``, a symbol name or a SymPy size
            expression (2.5, "12", True, None are refused by name); a flag that is not a bool.
    """
    description, stack = resolve_levels(levels)
    if sizes is not None and not isinstance(sizes, dict):
        raise ModelError(f"sizes: expected a dict from n_c, n_q, n_s, n_p to sizes, got {type(sizes).__name__}")
    sizes = dict(sizes or {})
    unknown = [k for k in sizes if k not in SIZE_NAMES]
    if unknown:
        raise ModelError(f"sizes: unknown sizes {unknown!r}; give n_c, n_q, n_s, n_p (n_w has its own argument)")
    for what, value in (("preload", preload), ("object_jacobian", object_jacobian), ("world_load", world_load)):
        if not isinstance(value, bool):
            raise ModelError(f"{what}: expected True or False, got {type(value).__name__} {value!r}")
    if isinstance(n_w, bool) or not (n_w in (6, 3) and isinstance(n_w, int) or isinstance(n_w, (str, sp.Symbol))):
        raise ModelError(f"n_w must be 6 (spatial), 3 (planar) or a symbol name, got {n_w!r}")
    n_w_size = size(n_w, "n_w")
    n_c, n_q, n_s, n_p = (size(sizes.get(k, SIZE_SYMBOLS[k]), k) for k in SIZE_NAMES)
    defaults = GENERIC_SIZES.get(n_w_size, GENERIC_SIZES[6])
    named = [k for k, (_, st) in NAMED_STACKS.items() if st == stack]
    name = levels if isinstance(levels, str) else named[0] if named else None
    title = (f"FGE {f'[{name}] ' if name else ''}{description}, {'with' if preload else 'without'} preload, "
             f"{'world-fixed load, ' if world_load and preload else ''}"
             f"{'spatial' if n_w_size == 6 else 'planar' if n_w_size == 3 else 'n_w = ' + str(n_w_size)}")
    system = wholebody(
        [Body("palm", floating=False), Body("object", n_w=n_w_size)],
        [Chains("hand", "palm", n_q=n_q, levels=stack, n_s=n_s, n_p=n_p)],
        [Contacts("contact", "hand", "object", n_c=n_c)],
        geometric=preload, body_geometric=False, rename=GRASP_NAMES, title=title,
        object_jacobian=object_jacobian, world_load=world_load,
        named_blocks={},
        pivot_names={"f": "K"},
        param_order=("G", "J", "K_c", "J_o", "Q", "U"),
        generic_sizes={str(size): defaults.get(key, 6)
                       for size, key in ((n_c, "n_c"), (n_q, "n_q"), (n_s, "n_s"), (n_w_size, "n_w"),
                                         (n_p, "n_p"))
                       if isinstance(size, sp.Symbol)},
        fixed_sizes={k: v for k, v in (("n_c", n_c), ("n_q", n_q), ("n_s", n_s), ("n_w", n_w_size), ("n_p", n_p))
                     if isinstance(v, int)},
    )
    command = system.default_inputs[1]  # w_e, the command, then the stiffness inputs p if any
    named = {"grasp_compliance": ("u", "w_e"), "force_transmission": ("f", "w_e"),
             "controllable_internal_forces": ("f", command), "controllable_object_displacements": ("u", command)}
    if "p" in system.default_inputs:
        named.update({"stiffness_internal_forces": ("f", "p"), "stiffness_object_displacements": ("u", "p")})
    return replace(system, named_blocks=named, block_symbols={k: v for k, v in GRASP_SYMBOLS.items() if k in named})
