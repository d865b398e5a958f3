"""How a factored tree prints in LaTeX (the plain-text style is the IR's own, ``forms.TEXT``)."""

from __future__ import annotations

import sympy as sp

from ..checks import arguments
from ..core.expr import Atom, Poly
from ..forms import Style, render, tree


def _latex_atom(a: Atom) -> str:
    sup = "-T" if (a.T and a.inv) else "T" if a.T else "-1" if a.inv else ""
    return a.sym.tex() + (f"^{{{sup}}}" if sup else "")


LATEX = Style(_latex_atom, lambda c: f"{sp.latex(c)} ", lambda inner: f"\\left({inner}\\right)")
# Fixed-size parentheses: a formula may break between them (\left ... \right may not).
LATEX_BREAKABLE = Style(_latex_atom, lambda c: f"{sp.latex(c)} ", lambda inner: f"\\bigl({inner}\\bigr)")


@arguments(types={"p": "Poly"})
def latex(p: Poly) -> str:
    r"""A block in LaTeX (math mode), factored: ``\left(I - K G^{T} C_{u} G\right) K J S``."""
    return render(tree(p), LATEX)
