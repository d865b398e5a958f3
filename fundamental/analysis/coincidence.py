"""Grasping and loco-manipulation as one equation (docs/theory/flme.md): the canonical blocks of a grasp
and of a humanoid coincide symbolically under the renaming G <-> G_b, with the signs of u and
f flipped (the chains start at the floating body instead of ending on it), for equivalent
actuation and no geometric terms.

``coincide`` compares the derived forms themselves (the named intermediates' definitions and
the maps, in the elimination's normal form), not numbers.
"""

from __future__ import annotations

from ..checks import arguments
from ..core.derivation import Derivation
from ..core.expr import Atom, Poly
from ..errors import ParameterError

# grasp named block -> (humanoid named block, sign)
PAIRS = {"controllable_internal_forces": ("controllable_contact_forces", 1),
         "grasp_compliance": ("base_compliance", 1),
         "controllable_object_displacements": ("base_displacements", -1),
         "force_transmission": ("force_transmission", -1)}
RENAME = {"G": "G_b"}


def _renamed(p: Poly, syms: dict) -> Poly:
    """``p`` with the grasp's symbols renamed to the humanoid's (G -> G_b)."""
    terms = {}
    for w, c in p.terms.items():
        word = tuple(Atom(syms.get(a.sym.name, a.sym), a.T, a.inv) for a in w)
        terms[word] = terms.get(word, 0) + c
    return Poly(p.rows, p.cols, terms)


@arguments()
def coincide(grasp_cf, humanoid_cf) -> dict:
    """Block by block: do the grasp's and the humanoid's forms coincide under the renaming?

    Raises:
        ParameterError: an argument that is not a canonical form (``fundamental.canonical_form``).
    """
    for name, cf in (("grasp_cf", grasp_cf), ("humanoid_cf", humanoid_cf)):
        if not isinstance(cf, Derivation):
            raise ParameterError(f"{name}: expected a canonical form (fundamental.canonical_form), got "
                                 f"{type(cf).__name__}")
    target = {d.sym.name: d.sym for d in humanoid_cf.definitions}
    target.update(humanoid_cf.system.syms())
    syms = {}
    for name, sym in grasp_cf.system.syms().items():
        syms[name] = target.get(RENAME.get(name, name), sym)
    for d in grasp_cf.definitions:
        syms[d.sym.name] = target.get(d.sym.name, d.sym)
    out = {}
    defs_h = {d.sym.name: d.block for d in humanoid_cf.definitions}
    for d in grasp_cf.definitions:
        other = defs_h.get(d.sym.name)
        out[f"definition {d.sym.name}"] = other is not None and _renamed(d.block, syms).terms == other.terms
    for g_name, (h_name, sign) in PAIRS.items():
        a = _renamed(grasp_cf.named_poly(g_name), syms).scale(sign)
        b = humanoid_cf.named_poly(h_name)
        out[f"{g_name} = {'-' if sign < 0 else ''}{h_name}"] = a.terms == b.terms
    return out
