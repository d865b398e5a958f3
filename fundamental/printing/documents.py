"""Documents of canonical forms: the definitions of the named intermediates, then every map,
as plain text, LaTeX (``align*``, or a standalone document from ``templates/derivation.tex.j2``)
and Markdown; and the notebook rendering.

Named intermediates (the inverses of composite pivots) are printed once, as definitions, before
the maps that use them; the named blocks come first among the maps, with the symbols their
model gives them (``BlockSystem.block_symbols``).
"""

from __future__ import annotations

from ..forms import TEXT, render, tree
from .styles import LATEX

STYLES = {"text": TEXT, "latex": LATEX}


def _var_tex(cf, name):
    return cf.system.variable(name).tex()


def definition_lines(cf, fmt: str) -> list:
    """One line per named intermediate, ``C := (X)^-1``, in ``fmt`` (text or latex)."""
    out = []
    for d in cf.definitions:
        body = render(tree(d.block), STYLES[fmt])
        if fmt == "latex":
            out.append(f"{d.sym.tex()} &:= \\left({body}\\right)^{{-1}}")
        else:
            out.append(f"{d.sym.name} := ({body})^-1")
    return out


def map_lines(cf, fmt: str) -> list:
    """One line per map, the named ones first, annotated with their physical names."""
    names = {cf.system.named_blocks[n]: n for n in cf.names}
    pairs = [(o, i) for o in cf.outputs for i in cf.inputs]
    pairs.sort(key=lambda pr: pr not in names)
    out = []
    for o, i in pairs:
        body = render(tree(cf.poly(o, i)), STYLES[fmt])
        name = names.get((o, i))
        if fmt == "latex":
            lhs = f"\\frac{{\\partial {_var_tex(cf, o)}}}{{\\partial {_var_tex(cf, i)}}}"
            if name:
                lhs = f"{cf.system.block_symbols.get(name, name)} = " + lhs
            tag = f" && \\text{{{name.replace('_', ' ')}}}" if name else ""
            out.append(f"{lhs} &= {body}{tag}")
        else:
            lhs = f"M[{o}, {i}]"
            tag = f"   # {name} {cf.system.block_symbols.get(name, '')}".rstrip() if name else ""
            out.append(f"{lhs} = {body}{tag}")
    return out


def _align(lines) -> str:
    return "\\begin{align*}\n" + " \\\\\n".join(lines) + "\n\\end{align*}"


def document(cf, fmt: str) -> str:
    """The whole canonical form as one document in ``fmt``: text, latex or markdown."""
    head = f"{cf.system.title}; inputs ({', '.join(cf.inputs)})"
    style = "text" if fmt == "text" else "latex"
    defs, maps = definition_lines(cf, style), map_lines(cf, style)
    if fmt == "text":
        return "\n".join([head, "", "definitions:"] + [f"  {d}" for d in defs] +
                         ["", "maps (M[a, b] = d a / d b):"] + [f"  {m}" for m in maps])
    if fmt == "latex":
        return _align(defs + maps) if defs else _align(maps)
    lines = ["# Canonical form", "", f"{head}.", "",
             "Maps are M[a, b] = d a / d b (docs/theory/canonical-forms.md); named intermediates are the inverses "
             "of the composite pivots of GEROME-B.", ""]
    if defs:
        lines += ["## Definitions", ""] + [f"$$ {d.replace('&', '')} $$" for d in defs] + [""]
    lines += ["## Maps", ""] + ["$$ " + m.replace("&&", "\\qquad").replace("&", "") + " $$" for m in maps]
    return "\n".join(lines) + "\n"


def notebook_latex(cf) -> str:
    """The definitions and maps as one ``aligned`` display, for Jupyter's LaTeX rendering."""
    lines = definition_lines(cf, "latex") + map_lines(cf, "latex")
    return "$\\displaystyle \\begin{aligned}" + " \\\\ ".join(lines) + "\\end{aligned}$"


def latex_document(cf, command: str = "fundamental derive ...") -> str:
    """A standalone LaTeX document of the definitions and maps (templates/derivation.tex.j2)."""
    from ..templating import render as render_template
    from ..version import __version__

    return render_template(
        "derivation.tex.j2", version=__version__, command=command, title=cf.system.title,
        inputs=", ".join(cf.system.variable(i).tex() for i in cf.inputs),
        definitions=definition_lines(cf, "latex"), maps=map_lines(cf, "latex"))
