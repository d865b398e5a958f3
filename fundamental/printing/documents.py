"""Documents of canonical forms: the definitions of the named intermediates, then every map,
as plain text, LaTeX (``align*``, or a standalone document from ``templates/derivation.tex.j2``)
and Markdown; and the notebook rendering.

Named intermediates (the inverses of composite pivots) are printed once, as definitions, before
the maps that use them; the named blocks come first among the maps, with the symbols their
model gives them (``BlockSystem.block_symbols``).
"""

from __future__ import annotations

import re

from .. import checks
from ..checks import arguments
from ..forms import render
from .notation import read_notation
from .styles import atoms, latex_style, text_style
from .subexpressions import needed, printed

# Displayed characters per LaTeX line: the standalone document is landscape A4 with 2 cm margins
# (about 730 pt of text width) at 10 pt, some 7 pt a character with the spacing of operators.
LATEX_BUDGET = 80


def width(latex: str) -> int:
    r"""Roughly how many characters a LaTeX formula shows: delimiters' sizing commands and
    ``\displaystyle`` show nothing, every other command one glyph, braces and scripts' carets nothing."""
    s = re.sub(r"\\(left|right|bigl|bigr|quad|displaystyle)\b", "", latex)
    s = re.sub(r"\\[A-Za-z]+", "x", s)
    return len(re.sub(r"[{}^_&]", "", s))


def _pieces(latex: str) -> list:
    """Where a formula may break: before every sum's sign (at any depth, the parentheses being
    fixed-size), and, inside a piece still too wide, between the factors of a product."""
    parts = re.split(r"(?= [+-] )", latex)
    out = []
    for part in parts:
        if width(part) <= LATEX_BUDGET:
            out.append(part)
            continue
        depth, start = 0, 0
        for i, ch in enumerate(part):
            depth += {"{": 1, "}": -1}.get(ch, 0)
            if ch == " " and depth == 0 and i > start and part[i - 1] not in "+-" and part[i + 1:i + 2] not in "+-":
                out.append(part[start:i])
                start = i
        out.append(part[start:])
    return out


#: the theory the documents follow, by its name: a paper's reader has no repository paths
THEORY = "the theory of canonical forms in the fundamental toolkit's documentation"

SOURCE_WIDTH = 160   # characters per line of LaTeX or Markdown source
TEXT_WIDTH = 160     # characters per line of a plain-text derivation


def wrap(line: str, limit: int, indent: str) -> str:
    """A long source or text line folded at sums' signs (else at spaces outside braces), each
    continuation indented: whitespace in math mode and in plain text, so nothing changes but
    the line lengths."""
    for name, value in (("line", line), ("indent", indent)):
        if not isinstance(value, str):
            raise checks.ParameterError(f"{name}: expected text, got {type(value).__name__} {checks._shown(value)}")
    limit = checks.count(limit, "limit", least=len(indent) + 1)  # a continuation must hold more than its indent
    if len(line) <= limit:
        return line
    pieces = []
    for part in re.split(r"(?= [+-] )", line):
        if len(part) <= limit - len(indent):
            pieces.append(part)
            continue
        depth, start = 0, 0
        for i, ch in enumerate(part):
            depth += {"{": 1, "}": -1}.get(ch, 0)
            if ch == " " and depth == 0 and i - start > 0:
                pieces.append(part[start:i])
                start = i
        pieces.append(part[start:])
    lines, current = [], ""
    for piece in pieces:
        if current and len(current) + len(piece) > limit - (len(indent) if lines else 0):
            lines.append(current)
            current = piece.lstrip()
        else:
            current += piece
    lines.append(current)
    return ("\n" + indent).join(lines)


def broken(lhs: str, relation: str, body: str, tag: str = "") -> str:
    """One ``align*`` entry ``lhs relation body tag``, broken into lines of at most
    ``LATEX_BUDGET`` shown characters (continuations indented under the relation)."""
    lines, current = [], ""
    for piece in _pieces(body):
        if current and width(lhs + current + piece) > LATEX_BUDGET:
            lines.append(current)
            current = piece.lstrip()
        else:
            current += piece
    lines.append(current)
    return f"{lhs} {relation} {lines[0]}{tag}" + "".join(f" \\\\\n  &\\quad {line}" for line in lines[1:])


def _latex(lhs: str, relation: str, node, before: str = "", after: str = "", tag: str = "", names=None) -> str:
    """A formula on one line when it fits, else with fixed-size parentheses, broken into lines."""
    one = f"{before}{render(node, latex_style(names))}{after}"
    if width(lhs + one) <= LATEX_BUDGET:
        return wrap(f"{lhs} {relation} {one}{tag}", SOURCE_WIDTH, "    ")
    left, right = (before.replace("\\left(", "\\bigl("), after.replace("\\right)", "\\bigr)"))
    entry = broken(lhs, relation, f"{left}{render(node, latex_style(names, breakable=True))}{right}", tag)
    return "\n".join(wrap(line, SOURCE_WIDTH, "    ") for line in entry.split("\n"))


def symbol_tex(symbol: str) -> str:
    """A named block's symbol in LaTeX: ``C_g`` -> ``C_{g}``."""
    head, _, sub = symbol.partition("_")
    return f"{head}_{{{sub}}}" if sub else head


def symbols(cf) -> dict:
    """Every symbol a derivation's documents print, name -> its LaTeX: the blocks, the named
    intermediates and sub-expressions, the variables and the named blocks' symbols (the names
    a notation may rename)."""
    definitions, trees = printed(cf)
    out = {}
    for node in [d.body for d in definitions] + [t for t in trees.values() if t is not None]:
        out.update({n: s.tex() for n, s in atoms(node).items()})
    out.update({d.sym.name: d.sym.tex() for d in definitions})
    out.update({v: cf.system.variable(v).tex() for v in (*cf.outputs, *cf.inputs)})
    out.update({s: symbol_tex(s) for n in cf.names if (s := cf.system.block_symbols.get(n))})
    return out


def names(cf, notation) -> tuple[dict, dict]:
    """(name -> LaTeX, name -> text) a notation gives a derivation's symbols (none without one)."""
    nota = read_notation(notation)
    return nota.resolve(symbols(cf)) if nota else ({}, {})


def _definition_lines(cf, fmt: str, for_maps, renames: tuple) -> list:
    tex, text = renames
    out = []
    definitions, trees = printed(cf)
    if for_maps is not None:
        definitions = needed(definitions, [trees[pq] for pq in for_maps])
    for d in definitions:
        if fmt == "latex":
            before, after = ("\\left(", "\\right)^{-1}") if d.inverse else ("", "")
            out.append(_latex(tex.get(d.sym.name, d.sym.tex()), "&:=", d.body, before, after, names=tex))
        else:
            body = render(d.body, text_style(text))
            sym = text.get(d.sym.name, d.sym.name)
            out.append(wrap(f"{sym} := ({body})^-1" if d.inverse else f"{sym} := {body}", TEXT_WIDTH, " " * 6))
    return out


@arguments()
def definition_lines(cf, fmt: str, for_maps=None, notation=None) -> list:
    """One line per definition, in dependency order, in ``fmt`` (text or latex): a named
    intermediate ``C := (X)^-1``, or a repeated sub-expression ``X_1 := ...``
    (``printing.subexpressions``); with ``for_maps`` (output, input) pairs, only those the
    maps use, directly or through other definitions. ``notation`` (a TOML or JSON file, its
    mapping or a ``Notation``: ``printing.notation``) renames the symbols."""
    fmt = checks.choice(fmt, "fmt", ("text", "latex"))
    return _definition_lines(cf, fmt, for_maps, names(cf, notation))


def _map_lines(cf, fmt: str, renames: tuple) -> list:
    tex, text = renames
    physical = {cf.system.named_blocks[n]: n for n in cf.names}
    pairs = [(o, i) for o in cf.outputs for i in cf.inputs]
    pairs.sort(key=lambda pr: pr not in physical)
    trees = printed(cf)[1]
    var_tex = lambda v: tex.get(v, cf.system.variable(v).tex())  # noqa: E731
    out = []
    for o, i in pairs:
        name = physical.get((o, i))
        symbol = cf.system.block_symbols.get(name) if name else None
        if fmt == "latex":
            lhs = f"\\frac{{\\partial {var_tex(o)}}}{{\\partial {var_tex(i)}}}"
            if symbol:
                lhs = tex.get(symbol, symbol_tex(symbol)) + " = " + lhs
            tag = f" && \\text{{{name.replace('_', ' ')}}}" if name else ""
            out.append(_latex(lhs, "&=", trees[o, i], tag=tag, names=tex))
        else:
            body = render(trees[o, i], text_style(text))
            lhs = f"M[{text.get(o, o)}, {text.get(i, i)}]"
            tag = f"   # {name} {text.get(symbol, symbol) if symbol else ''}".rstrip() if name else ""
            out.append(wrap(f"{lhs} = {body}{tag}", TEXT_WIDTH, " " * 6))
    return out


@arguments()
def map_lines(cf, fmt: str, notation=None) -> list:
    """One line per map, the named ones first, annotated with their physical names;
    ``notation`` renames the symbols (as in ``definition_lines``)."""
    fmt = checks.choice(fmt, "fmt", ("text", "latex"))
    return _map_lines(cf, fmt, names(cf, notation))


def _align(lines) -> str:
    return "\\begin{align*}\n" + " \\\\\n".join(lines) + "\n\\end{align*}"


@arguments()
def document(cf, fmt: str, notation=None) -> str:
    """The whole canonical form as one document in ``fmt``: text, latex or markdown;
    ``notation`` (a TOML or JSON file, its mapping or a ``Notation``: ``printing.notation``)
    renames the symbols, its [latex] in LaTeX and Markdown, its [text] in text."""
    fmt = checks.choice(fmt, "fmt", ("text", "latex", "markdown"))
    renames = names(cf, notation)
    head = f"{cf.system.title}; inputs ({', '.join(renames[1].get(i, i) for i in cf.inputs)})"
    style = "text" if fmt == "text" else "latex"
    defs, maps = _definition_lines(cf, style, None, renames), _map_lines(cf, style, renames)
    if fmt == "text":
        indent = lambda x: "  " + x.replace("\n", "\n  ")  # noqa: E731
        return "\n".join([head, "", "definitions:"] + [indent(d) for d in defs] +
                         ["", "maps (M[a, b] = d a / d b):"] + [indent(m) for m in maps])
    if fmt == "latex":
        return _align(defs + maps) if defs else _align(maps)
    lines = ["# Canonical form", "", f"{head}.", "",
             f"Maps are M[a, b] = d a / d b, with the signs of {THEORY}; named intermediates are the inverses "
             "of the composite pivots of GEROME-B.", ""]
    if defs:
        lines += ["## Definitions", ""] + [_display(d) for d in defs] + [""]
    lines += ["## Maps", ""] + [_display(m) for m in maps]
    return "\n".join(lines) + "\n"


def _display(line: str) -> str:
    """A Markdown display of one align* entry: as it was on one line, in ``aligned`` when broken."""
    if "\\\\" not in line:
        return "$$ " + line.replace("&&", "\\qquad").replace("&", "") + " $$"
    return "$$\n\\begin{aligned}\n" + line.replace("&&", "\\qquad") + "\n\\end{aligned}\n$$"


@arguments()
def notebook_latex(cf, notation=None) -> str:
    """The definitions and maps as one ``aligned`` display, for Jupyter's LaTeX rendering;
    ``notation`` renames the symbols (as in ``document``)."""
    renames = names(cf, notation)
    lines = _definition_lines(cf, "latex", None, renames) + _map_lines(cf, "latex", renames)
    return "$\\displaystyle \\begin{aligned}" + " \\\\ ".join(lines) + "\\end{aligned}$"


def tex_text(text: str) -> str:
    """Text safe in LaTeX's text mode: its special characters escaped."""
    if not isinstance(text, str):  # a number would be printed as text without a word
        raise checks.ParameterError(f"text: expected text, got {type(text).__name__} {checks._shown(text)}")
    special = {"\\": r"\textbackslash{}", "_": r"\_", "%": r"\%", "&": r"\&", "#": r"\#", "$": r"\$",
               "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}
    return "".join(special.get(ch, ch) for ch in text)


@arguments()
def latex_document(cf, command: str = "fundamental derive ...", notation=None) -> str:
    """A standalone LaTeX document of the definitions and maps (templates/derivation.tex.j2);
    ``notation`` renames the symbols (as in ``document``)."""
    from ..templating import render as render_template
    from ..version import __version__

    renames = names(cf, notation)
    tex = renames[0]
    return render_template(
        "derivation.tex.j2", version=__version__, command=command, title=tex_text(cf.system.title),
        theory=tex_text(THEORY),
        inputs=", ".join(tex.get(i, cf.system.variable(i).tex()) for i in cf.inputs),
        definitions=_definition_lines(cf, "latex", None, renames), maps=_map_lines(cf, "latex", renames))
