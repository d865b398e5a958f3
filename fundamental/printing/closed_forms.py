"""Entry-level closed forms as a paper prints them: the named blocks of a model written in its
own symbols (``L``, ``R``, ``theta``, ``k_c``, ``k_q``), as text, LaTeX and Markdown.

The naming rule: every entry is factored; a factor of more than one term is named ``Delta_1``,
``Delta_2``, ... (in the order the maps first use it) when it appears in two or more entries
and prints longer than ``SHARED_LENGTH`` characters, or prints longer than ``LONG_LENGTH``
wherever it stands. A named factor is defined once, before the maps, with the sign that makes
its leading term positive. A matrix whose entries share a factor (a power of a symbol, a named
factor, a rational number) shows it in front of the matrix; a matrix too wide for a line is
listed entry by entry (its non-zero entries, ``(C_g)_{13} = ...``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import reduce

import sympy as sp
from sympy.printing.str import StrPrinter

from .. import checks
from ..checks import arguments
from .documents import (
    LATEX_BUDGET,
    SOURCE_WIDTH,
    TEXT_WIDTH,
    THEORY,
    _display,
    broken,
    symbol_tex,
    tex_text,
    width,
    wrap,
)
from .notation import read_notation

SHARED_LENGTH = 20   # a factor used by two entries is named beyond this many characters
LONG_LENGTH = 40     # any factor is named beyond this many characters


def _tex(e, names: dict | None = None) -> str:
    r"""LaTeX as a paper writes it: ``\sin\theta``, not ``\sin{\left(\theta \right)}``;
    ``names`` (Symbol -> LaTeX) in place of the symbols' own."""
    return sp.latex(e, fold_func_brackets=True, symbol_names=names or {})


class _TextPrinter(StrPrinter):
    """SymPy's plain text with some symbols' names replaced (a notation's [text])."""

    def __init__(self, names: dict):
        super().__init__()
        self.names = names

    def _print_Symbol(self, expr):  # noqa: N802 (SymPy's dispatch name)
        return self.names.get(expr.name, expr.name)


@dataclass
class Names:
    """How a closed form's symbols print: a notation's renames, by name (none by default)."""
    tex: dict = field(default_factory=dict)
    text: dict = field(default_factory=dict)
    symbols: dict = field(default_factory=dict)  # name -> SymPy Symbol of the scalars and named factors

    def latex(self, e) -> str:
        """An expression in LaTeX with the renamed symbols."""
        return _tex(e, {s: self.tex[n] for n, s in self.symbols.items() if n in self.tex})

    def plain(self, e) -> str:
        """An expression in plain text with the renamed symbols."""
        return _TextPrinter(self.text).doprint(e) if self.text else sp.sstr(e)

    def block(self, name: str, symbol: str | None) -> str:
        """A block's left-hand side in LaTeX: its symbol (``C_{g}``), else its name (``K_{c}``)."""
        key = symbol or name
        return self.tex.get(key) or (symbol_tex(symbol) if symbol else _tex(sp.Symbol(name)))


def _factors(e) -> tuple:
    """(rational coefficient, {factor: exponent}) of an entry, each factor's sign normalized."""
    num, den = sp.fraction(sp.factor(e))
    coeff, out = sp.S.One, {}
    for part, sign in ((num, 1), (den, -1)):
        c, fs = sp.factor_list(part)
        coeff *= c ** sign
        for f, k in fs:
            if f.could_extract_minus_sign():
                f, coeff = -f, coeff * (-1) ** k
            out[f] = out.get(f, 0) + sign * k
    return coeff, out


@dataclass
class Entry:
    """One entry as a coefficient and a product of factors (named ones as their symbols)."""
    coeff: sp.Expr
    factors: dict

    def expr(self, skip: dict | None = None):
        """The entry, dividing out ``skip`` (factor -> exponent, the matrix's common factor)."""
        skip = skip or {}
        coeff = self.coeff / skip.get(sp.S.One, sp.S.One)
        return coeff * sp.Mul(*(f ** (k - skip.get(f, 0)) for f, k in self.factors.items()))


class ClosedForms:
    """The named blocks of an explicit canonical form with their shared factors named.

    Args:
        blocks: (name, symbol or None, sympy.Matrix) in printing order.
        name_factors: whether to name shared and long factors (the parameters print as given).
    """

    def __init__(self, blocks: list, name_factors: bool = True):
        entries = {name: [[_factors(e) if e != 0 else None for e in row] for row in m.tolist()]
                   for name, _, m in blocks}
        self.definitions = self._name_factors(blocks, entries) if name_factors else []
        names = {f: s for s, f in self.definitions}
        self.blocks = []
        for name, symbol, m in blocks:
            rows = [[None if x is None else Entry(x[0], {names.get(f, f): k for f, k in x[1].items()})
                     for x in row] for row in entries[name]]
            self.blocks.append((name, symbol, m.shape, rows))

    @staticmethod
    def _name_factors(blocks, entries) -> list:
        taken = set().union(*(m.free_symbols for _, _, m in blocks)) if blocks else set()
        uses, order = {}, []
        for name, _, _ in blocks:
            for row in entries[name]:
                for x in row:
                    for f in (x[1] if x else {}):
                        if f.is_Add:
                            order += [f] if f not in uses else []
                            uses[f] = uses.get(f, 0) + 1
        chosen = [f for f in order if len(sp.sstr(f)) > LONG_LENGTH or
                  (uses[f] > 1 and len(sp.sstr(f)) > SHARED_LENGTH)]
        head = next(h for h in ("Delta", "Xi", "Psi") if not any(str(s).startswith(h) for s in taken))
        return [(sp.Symbol(f"{head}_{i + 1}"), f) for i, f in enumerate(chosen)]

    @staticmethod
    def common(rows) -> dict:
        """The factor every non-zero entry shares: base -> exponent (``S.One`` -> the rational)."""
        cells = [x for row in rows for x in row if x is not None]
        if len(cells) < 2:
            return {}
        out = {}
        for base in set().union(*(x.factors for x in cells)):
            ks = [x.factors.get(base, 0) for x in cells]
            if all(k > 0 for k in ks):
                out[base] = min(ks)
            elif all(k < 0 for k in ks):
                out[base] = max(ks)
        coeffs = [abs(sp.Rational(x.coeff)) for x in cells if x.coeff.is_Rational]
        if len(coeffs) == len(cells):
            g = sp.Rational(reduce(sp.igcd, (c.p for c in coeffs)), reduce(sp.ilcm, (c.q for c in coeffs)))
            if g != 1:
                out[sp.S.One] = g
        return out


def _front(common: dict):
    """The common factor as one expression (1 when there is none)."""
    return common.get(sp.S.One, sp.S.One) * sp.Mul(*(b ** k for b, k in common.items() if b != sp.S.One))


def _is_identity(rows, common) -> bool:
    """Whether the block is its common factor times the identity (``K_c = k_c I``)."""
    return len(rows) == len(rows[0]) > 1 and all(
        (x is not None and x.expr(common) == 1) if i == j else x is None
        for i, row in enumerate(rows) for j, x in enumerate(row))


def _cell(tex: str) -> str:
    r"""A matrix cell as a display shows it: a bmatrix sets its cells in text style, where a
    fraction shrinks to script size. ``\displaystyle`` (not ``\dfrac``) sets the cell as the
    same entry is set outside the matrix: its fraction full size, a fraction nested in it one
    step smaller, as TeX's display rules make it, so nested fractions stay readable instead of
    every level at full size."""
    return f"\\displaystyle {tex}" if "\\frac" in tex else tex


def _tex_matrix(rows, common, names: Names, markdown: bool = False) -> str:
    if _is_identity(rows, common):
        return f"I_{{{len(rows)}}}"
    cells = [["0" if x is None else _cell(names.latex(x.expr(common))) for x in row] for row in rows]
    # display-size fractions fill their rows to the edges, so rows of them touch: a gap between rows.
    # TeX's \\[1ex] only deepens a row's strut (no room where a cell is deeper), so LaTeX gets a
    # \noalign skip; MathJax and KaTeX know no \noalign, and there \\[1ex] does add the room
    gap = r" \\ "
    if any("\\frac" in c for row in cells for c in row):
        gap = r" \\[1ex] " if markdown else r" \\ \noalign{\vskip 1ex} "
    return r"\begin{bmatrix} " + gap.join(" & ".join(row) for row in cells) + r" \end{bmatrix}"


def latex_lines(forms: ClosedForms, names: Names | None = None, markdown: bool = False) -> list:
    """``align*`` entries: the named factors, then every block (whole, or entry by entry);
    ``markdown``: for MathJax and KaTeX (``_tex_matrix``)."""
    names = names or Names()
    out = [broken(names.latex(s), "&=", names.latex(f)) for s, f in forms.definitions]
    for name, symbol, shape, rows in forms.blocks:
        lhs = names.block(name, symbol)
        tag = f" && \\text{{{tex_text(name.replace('_', ' '))}}}" if symbol else ""
        common = ClosedForms.common(rows)
        front = _front(common)
        head = "" if front == 1 else names.latex(front) + " "
        widest = max(sum(width(names.latex(x.expr(common))) + 3 if x else 4 for x in row) for row in rows)
        if width(lhs + head) + widest <= LATEX_BUDGET:
            out.append(wrap(f"{lhs} &= {head}{_tex_matrix(rows, common, names, markdown)}{tag}", SOURCE_WIDTH, "    "))
            continue
        cells = [(i, j, x) for i, row in enumerate(rows) for j, x in enumerate(row) if x is not None]
        out.append(f"{lhs} &\\in \\mathbb{{R}}^{{{shape[0]} \\times {shape[1]}}},"
                   f" \\text{{non-zero entries:}}{tag}")
        for i, j, x in cells:
            entry = broken(f"\\left({lhs}\\right)_{{{i + 1}{j + 1}}}", "&=", names.latex(x.expr()))
            out.append("\n".join(wrap(line, SOURCE_WIDTH, "    ") for line in entry.split("\n")))
    return out


def text_lines(forms: ClosedForms, names: Names | None = None) -> list:
    """Plain-text lines: ``Delta_1 = ...``, then each block as its common factor and rows."""
    names = names or Names()
    out = [wrap(f"{names.plain(s)} = {names.plain(f)}", TEXT_WIDTH, "      ") for s, f in forms.definitions]
    for name, symbol, _shape, rows in forms.blocks:
        common = ClosedForms.common(rows)
        front = _front(common)
        shown = names.text.get(symbol or name, symbol or name)
        lhs = f"{name} {shown}" if symbol else shown
        if _is_identity(rows, common):
            out.append(f"{lhs} = {'' if front == 1 else names.plain(front) + ' * '}I_{len(rows)}")
            continue
        out.append(f"{lhs} =" + ("" if front == 1 else f" {names.plain(front)} *"))
        for row in rows:
            out.append(wrap("  [" + ", ".join("0" if x is None else names.plain(x.expr(common)) for x in row) + "]",
                            TEXT_WIDTH, "      "))
    return out


def _parts(form) -> tuple:
    """The parameters as given, and the named blocks with their factors named."""
    symbols = form.system.block_symbols
    params = ClosedForms([(k, None, m) for k, m in form.parameters.items()], name_factors=False)
    blocks = ClosedForms([(n, symbols.get(n), form.named(n)) for n in form.names if n in form.computed])
    return params, blocks


def _head(form, names: Names) -> str:
    return f"{form.system.title}; symbols {', '.join(names.text.get(s, s) for s in form.symbols)}"


def symbols(form, blocks: ClosedForms) -> dict:
    """Every symbol an explicit form's documents print, name -> its LaTeX: the parameters'
    blocks, the named blocks' symbols, the scalars and the named factors (what a notation may
    rename)."""
    out = {k: _tex(sp.Symbol(k)) for k in form.parameters}
    out.update({s: symbol_tex(s) for _, s, _, _ in blocks.blocks if s})
    out.update({n: _tex(x) for n, x in form.symbols.items()})
    out.update({str(s): _tex(s) for s, _ in blocks.definitions})
    return out


def _names(form, blocks: ClosedForms, notation) -> Names:
    nota = read_notation(notation)
    if nota is None:
        return Names()
    tex, text = nota.resolve(symbols(form, blocks))
    return Names(tex, text, {**form.symbols, **{str(s): s for s, _ in blocks.definitions}})


@arguments()
def document(form, fmt: str, notation=None) -> str:
    """An explicit form (``canonical.ExplicitForm``) as text, LaTeX (``align*``) or Markdown;
    ``notation`` (a TOML or JSON file, its mapping or a ``Notation``: ``printing.notation``)
    renames the symbols, its [latex] in LaTeX and Markdown, its [text] in text."""
    fmt = checks.choice(fmt, "fmt", ("text", "latex", "markdown"))
    params, blocks = _parts(form)
    names = _names(form, blocks, notation)
    if fmt == "text":
        indent = lambda x: "  " + x.replace("\n", "\n  ")  # noqa: E731
        out = [_head(form, names), "", "parameters:"] + [indent(x) for x in text_lines(params, names)]
        lines = text_lines(blocks, names)
        if blocks.definitions:
            out += ["", "named factors:"] + [indent(x) for x in lines[:len(blocks.definitions)]]
        out += ["", "named blocks:"] + [indent(x) for x in lines[len(blocks.definitions):]]
        return "\n".join(out) + "\n"
    if fmt == "latex":
        return ("\\begin{align*}\n" + " \\\\\n".join(latex_lines(params, names) + latex_lines(blocks, names))
                + "\n\\end{align*}\n")
    defs, tex = len(blocks.definitions), latex_lines(blocks, names, markdown=True)
    lines = ["# Closed forms", "", _head(form, names) + ".", "", "## Parameters", ""]
    lines += [_display(t) for t in latex_lines(params, names, markdown=True)] + [""]
    if defs:
        rule = _RULE.format(names=", ".join(names.text.get(str(s), str(s)) for s, _ in blocks.definitions[:2]))
        lines += ["## Named factors", "", rule, ""] + [_display(t) for t in tex[:defs]] + [""]
    lines += ["## Named blocks", ""] + [_display(t) for t in tex[defs:]]
    return "\n".join(lines) + "\n"


_RULE = ("Factors of more than one term that several entries share, or that are long, are named once "
         "({names}, ... in the order the blocks use them).")


@arguments()
def latex_document(form, command: str, notation=None) -> str:
    """A standalone LaTeX document of the parameters, named factors and named blocks
    (``templates/closed_forms.tex.j2``); ``notation`` renames the symbols (as in ``document``)."""
    from ..templating import render as render_template
    from ..version import __version__

    params, blocks = _parts(form)
    names = _names(form, blocks, notation)
    tex = latex_lines(blocks, names)
    defs = len(blocks.definitions)
    return render_template("closed_forms.tex.j2", version=__version__, command=command,
                           title=tex_text(form.system.title), theory=tex_text(THEORY),
                           symbols=", ".join(names.latex(s) for s in form.symbols.values()),
                           parameters=latex_lines(params, names), definitions=tex[:defs], blocks=tex[defs:],
                           factors=", ".join(names.latex(s) for s, _ in blocks.definitions[:2]))
