"""How a factored tree prints in LaTeX (the plain-text style is the IR's own, ``forms.TEXT``),
and both with a notation's names (``printing.notation``): each atom looked up by its symbol's
name, so that renaming ``K_c`` never touches ``K_cq``."""

from __future__ import annotations

import sympy as sp

from ..checks import arguments
from ..core.expr import Atom, Poly
from ..forms import TEXT, Style, render, tree


def _sup(a: Atom, tex: bool) -> str:
    if tex:
        sup = "-T" if (a.T and a.inv) else "T" if a.T else "-1" if a.inv else ""
        return f"^{{{sup}}}" if sup else ""
    return "^-T" if (a.T and a.inv) else "^T" if a.T else "^-1" if a.inv else ""


def _latex_atom(a: Atom) -> str:
    return a.sym.tex() + _sup(a, True)


def _paren(breakable: bool):
    if breakable:  # fixed-size parentheses: a formula may break between them (\left ... \right may not)
        return lambda inner: f"\\bigl({inner}\\bigr)"
    return lambda inner: f"\\left({inner}\\right)"


LATEX = Style(_latex_atom, lambda c: f"{sp.latex(c)} ", _paren(False))
LATEX_BREAKABLE = Style(_latex_atom, lambda c: f"{sp.latex(c)} ", _paren(True))


def latex_style(names: dict, breakable: bool = False) -> Style:
    """The LaTeX style with ``names`` (symbol name -> LaTeX) in place of the symbols' own."""
    if not names:
        return LATEX_BREAKABLE if breakable else LATEX
    return Style(lambda a: names.get(a.sym.name, a.sym.tex()) + _sup(a, True), lambda c: f"{sp.latex(c)} ",
                 _paren(breakable))


def text_style(names: dict) -> Style:
    """The plain-text style with ``names`` (symbol name -> plain text) in place of the names."""
    if not names:
        return TEXT
    return Style(lambda a: names.get(a.sym.name, a.sym.name) + _sup(a, False), TEXT.coeff, TEXT.paren)


def atoms(node) -> dict:
    """Every symbol a tree prints: name -> Sym."""
    if isinstance(node, Atom):
        return {node.sym.name: node.sym}
    out = {}
    for child in getattr(node, "terms", ()) or getattr(node, "factors", ()):
        out.update(atoms(child))
    return out


@arguments(types={"p": "Poly"})
def latex(p: Poly, notation=None) -> str:
    r"""A block in LaTeX (math mode), factored: ``\left(I - K G^{T} C_{u} G\right) K J S``;
    ``notation`` (a TOML or JSON file, its mapping or a ``Notation``; see ``printing.notation``)
    renames its symbols."""
    from .notation import read_notation

    node = tree(p)
    nota = read_notation(notation)
    names = nota.resolve({n: s.tex() for n, s in atoms(node).items()})[0] if nota else {}
    return render(node, latex_style(names))
