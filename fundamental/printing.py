"""Formulas a paper can use: factored block expressions in LaTeX, Markdown and plain text.

The elimination keeps blocks expanded (a sum of words), which is right for cancellation and
wrong for reading. Printing factors them back: the longest common left and right factors of
a sum come out (``K J S - K G^T C G K J S`` prints as ``(I - K G^T C G) K J S``), and terms
sharing a factor are grouped. Named intermediates (the inverses of composite pivots) are
printed once, as definitions, before the maps that use them.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .expr import Atom, Poly

# Symbols of MATH.md 2.1 (and 4) for the named blocks.
PHYSICAL_SYMBOLS = {
    "grasp_compliance": "C_g",
    "force_transmission": "T_f",
    "controllable_internal_forces": "R_f",
    "controllable_object_displacements": "R_u",
    "controllable_contact_forces": "R_f",
    "base_displacements": "R_u",
    "com_displacements": "R_g",
    "base_compliance": "C_b",
}


@dataclass(frozen=True)
class Prod:
    coeff: object
    factors: tuple  # Atom or Sum


@dataclass(frozen=True)
class Sum:
    terms: tuple  # Prod


def _common(words, from_end: bool) -> tuple:
    shortest = min(len(w) for w in words)
    n = 0
    while n < shortest:
        pick = (lambda w: w[len(w) - 1 - n]) if from_end else (lambda w: w[n])
        if len({pick(w) for w in words}) != 1:
            break
        n += 1
    return n


def _best_group(terms):
    """Indices of the terms sharing the most valuable common prefix or suffix, or None."""
    best, best_score = None, 0
    # words as tuples of small ints: equal atoms, equal codes, and tuple hashing stays in C
    # (hashing atom tuples called Python's __hash__ a hundred million times on large systems)
    code = {}
    coded = [tuple(code.setdefault(a, len(code)) for a in w) for _, w in terms]
    for from_end in (True, False):
        seen = {}
        for i, w in enumerate(coded):
            for n in range(1, len(w) + 1):
                key = w[len(w) - n:] if from_end else w[:n]
                seen.setdefault(key, []).append(i)
        for key, idx in seen.items():
            score = (len(idx) - 1) * len(key)
            if any(len(terms[i][1]) == len(key) for i in idx):
                score -= 1  # pulling out a whole term leaves an identity behind: worth less
            if 1 < len(idx) < len(terms) and score > best_score:
                best, best_score = idx, score
    return best


def _order(terms):
    return sorted(terms, key=lambda t: (len(t[1]), t[1] == ()))  # stable: identity first by length


def factor(terms) -> Sum | Prod:
    """A factored tree of a list of (coeff, word) terms."""
    terms = _order(terms)
    if len(terms) == 1:
        c, w = terms[0]
        return Prod(c, w)
    words = [w for _, w in terms]
    # Right factors first: (I - K G^T C G) K J S reads as MATH.md does; the left factors
    # of what is left come out in the recursion.
    s = _common(words, from_end=True)
    p = 0 if s else _common(words, from_end=False)
    if p or s:
        inner = [(c, w[p:len(w) - s]) for c, w in _order(terms)]
        # Pull a minus out of a sum that is mostly negative (or leads with a minus), so that
        # the same sub-expression reads the same way wherever it appears.
        neg = [sp.sympify(c).could_extract_minus_sign() for c, _ in inner]
        sign = -1 if 2 * sum(neg) > len(neg) or (2 * sum(neg) == len(neg) and neg[0]) else 1
        inner_tree = factor([(c * sign, w) for c, w in inner])
        middle = (inner_tree,)
        if isinstance(inner_tree, Prod):  # a product inside a product needs no parentheses
            sign, middle = sign * inner_tree.coeff, inner_tree.factors
        return Prod(sign, words[0][:p] + middle + words[0][len(words[0]) - s:])
    idx = _best_group(terms)
    if idx is None:
        return Sum(tuple(Prod(c, w) for c, w in terms))
    group = factor([terms[i] for i in idx])
    rest = factor([t for i, t in enumerate(terms) if i not in idx])
    flat = lambda t: t.terms if isinstance(t, Sum) else (t,)  # noqa: E731
    parts = flat(group) + flat(rest)
    return Sum(tuple(sorted(parts, key=lambda t: bool(t.factors))))  # identity first, as I - ...


def tree(p: Poly):
    return factor([(c, w) for w, c in p.terms.items()]) if not p.is_zero() else None


# -- rendering --------------------------------------------------------------------------
def _atom(a: Atom, fmt: str) -> str:
    if fmt == "latex":
        sup = "-T" if (a.T and a.inv) else "T" if a.T else "-1" if a.inv else ""
        return a.sym.tex() + (f"^{{{sup}}}" if sup else "")
    sup = "^-T" if (a.T and a.inv) else "^T" if a.T else "^-1" if a.inv else ""
    return a.sym.name + sup


def _coeff(c, fmt: str) -> str:
    if c == 1:
        return ""
    if c == -1:
        return "-"
    body = sp.latex(c) if fmt == "latex" else sp.sstr(c)
    return f"{body} " if fmt == "latex" else f"{body}*"


def render(node, fmt: str) -> str:
    if node is None:
        return "0"
    if isinstance(node, Sum):
        out = ""
        for i, t in enumerate(node.terms):
            s = render(t, fmt)
            if i == 0:
                out = s
            elif s.startswith("-"):
                out += " - " + s[1:]
            else:
                out += " + " + s
        return out
    parts = []
    for f in node.factors:
        if isinstance(f, Atom):
            parts.append(_atom(f, fmt))
        else:
            inner = render(f, fmt)
            parts.append(f"\\left({inner}\\right)" if fmt == "latex" else f"({inner})")
    body = " ".join(parts) if parts else "I"
    return _coeff(node.coeff, fmt) + body


def text(p: Poly) -> str:
    return render(tree(p), "text")


def latex(p: Poly) -> str:
    return render(tree(p), "latex")


# -- documents --------------------------------------------------------------------------
def _var_tex(cf, name):
    return cf.system.variable(name).tex()


def definition_lines(cf, fmt: str) -> list:
    out = []
    for d in cf.definitions:
        body = render(tree(d.block), fmt)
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
        body = render(tree(cf.poly(o, i)), fmt)
        name = names.get((o, i))
        if fmt == "latex":
            lhs = f"\\frac{{\\partial {_var_tex(cf, o)}}}{{\\partial {_var_tex(cf, i)}}}"
            if name:
                lhs = f"{PHYSICAL_SYMBOLS.get(name, name)} = " + lhs
            tag = f" && \\text{{{name.replace('_', ' ')}}}" if name else ""
            out.append(f"{lhs} &= {body}{tag}")
        else:
            lhs = f"M[{o}, {i}]"
            tag = f"   # {name} {PHYSICAL_SYMBOLS.get(name, '')}".rstrip() if name else ""
            out.append(f"{lhs} = {body}{tag}")
    return out


def _align(lines) -> str:
    return "\\begin{align*}\n" + " \\\\\n".join(lines) + "\n\\end{align*}"


def document(cf, fmt: str) -> str:
    head = f"{cf.system.title}; inputs ({', '.join(cf.inputs)})"
    style = "text" if fmt == "text" else "latex"
    defs, maps = definition_lines(cf, style), map_lines(cf, style)
    if fmt == "text":
        return "\n".join([head, "", "definitions:"] + [f"  {d}" for d in defs] +
                         ["", "maps (M[a, b] = d a / d b):"] + [f"  {m}" for m in maps])
    if fmt == "latex":
        return _align(defs + maps) if defs else _align(maps)
    lines = ["# Canonical form", "", f"{head}.", "",
             "Maps are M[a, b] = d a / d b (MATH.md 2); named intermediates are the inverses "
             "of the composite pivots of GEROME-B.", ""]
    if defs:
        lines += ["## Definitions", ""] + [f"$$ {d.replace('&', '')} $$" for d in defs] + [""]
    lines += ["## Maps", ""] + ["$$ " + m.replace("&&", "\\qquad").replace("&", "") + " $$" for m in maps]
    return "\n".join(lines) + "\n"


def notebook_latex(cf) -> str:
    lines = definition_lines(cf, "latex") + map_lines(cf, "latex")
    return "$\\displaystyle \\begin{aligned}" + " \\\\ ".join(lines) + "\\end{aligned}$"


def latex_document(cf, command: str = "fundamental derive ...") -> str:
    """A standalone LaTeX document of the definitions and maps (templates/derivation.tex.j2)."""
    from . import __version__
    from .templating import render as render_template

    return render_template(
        "derivation.tex.j2", version=__version__, command=command, title=cf.system.title,
        inputs=", ".join(cf.system.variable(i).tex() for i in cf.inputs),
        definitions=definition_lines(cf, "latex"), maps=map_lines(cf, "latex"))
