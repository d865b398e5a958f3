r"""A paper's own symbols for the toolkit's: ``--notation FILE`` and ``notation=``.

A notation renames symbols where they are printed, never what they are: the printers look each
symbol up by its name (a block ``K_c``, a named block's symbol ``C_g``, a variable ``w_e``, a
named intermediate ``C_u``, a scalar ``theta``), so ``K_c`` never touches ``K_cq`` or a part of
another name. The file is TOML (``.toml``) or JSON (``.json``), with two tables:

.. code-block:: toml

    [latex]                              # the LaTeX and Markdown formulas
    K_c = '\mathbf{K}_{\mathrm{c}}'
    C_g = '\mathcal{C}'
    [text]                               # the plain-text formulas (optional)
    C_g = "Cg"

TOML's literal strings ('...') take LaTeX as it is written (JSON doubles every backslash).
Plain text is not derived from the LaTeX: what ``\mathcal{C}`` reads as in text is a guess that
could collide with another symbol, so a symbol without a ``[text]`` entry keeps the toolkit's
name there. The values are inserted as LaTeX text (``checks.latex_math``: an allow-list of
alphabets, accents and Greek letters, so nothing can read a file or run a program) or as plain
names (``checks.symbol_text``); no value is ever parsed as an expression.
"""

from __future__ import annotations

import json
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path

from .. import checks
from ..errors import ParameterError

MAX_NOTATION_BYTES = 1 << 16  # a notation names tens of symbols: 64 KiB is far beyond any
TABLES = ("latex", "text")


@dataclass(frozen=True)
class Notation:
    """The renames of one notation: name -> LaTeX and name -> plain text, checked on their own
    (``read_notation``); ``resolve`` checks them against the symbols a form prints.

    Args:
        latex: symbol name -> its LaTeX (``checks.latex_math``).
        text: symbol name -> its plain-text name (``checks.symbol_text``).
        label: how messages name the notation (``--notation FILE``, ``notation``).
    """

    latex: dict = field(default_factory=dict)
    text: dict = field(default_factory=dict)
    label: str = "notation"

    def resolve(self, known: dict) -> tuple[dict, dict]:
        """(name -> LaTeX, name -> text) to print with, for a form whose symbols are ``known``
        (name -> its LaTeX as the toolkit prints it).

        Raises:
            ParameterError: naming the notation: a name the form does not print (listing those
                it does), or a symbol renamed to what another symbol prints as.
        """
        for table, names in (("latex", self.latex), ("text", self.text)):
            unknown = sorted(set(names) - set(known))
            if unknown:
                import difflib

                close = sorted({c for u in unknown for c in difflib.get_close_matches(u, list(known), n=2)})
                raise ParameterError(f"{self.label}: [{table}] names {', '.join(unknown)}, not symbols of what is "
                                     f"printed; its symbols: {', '.join(sorted(known))}"
                                     + (f" (closest: {', '.join(close)})" if close else ""))
        _distinct(self.label, "latex", {n: self.latex.get(n, tex) for n, tex in known.items()}, self.latex)
        _distinct(self.label, "text", {n: self.text.get(n, n) for n in known}, self.text)
        return {n: _atom(v) for n, v in self.latex.items()}, dict(self.text)


    def only(self, names) -> Notation:
        """The renames of the symbols among ``names`` (one form of several a report prints, each
        checked on its own by ``resolve``)."""
        keep = set(names)
        return Notation({k: v for k, v in self.latex.items() if k in keep},
                        {k: v for k, v in self.text.items() if k in keep}, self.label)


def _reads_as(tex: str) -> str:
    """How a symbol reads, for telling two apart: without spaces, ``_{c}`` as ``_c``."""
    tex = re.sub(r"\s+", "", tex)
    return re.sub(r"([_^])\{(\\[A-Za-z]+|[A-Za-z0-9])\}", r"\1\2", tex)


def _distinct(label: str, table: str, printed: dict, renamed: dict):
    """Refuse two symbols that would print alike when one of them is renamed."""
    seen = {}
    for name in sorted(printed, key=lambda n: (n not in renamed, n)):  # renamed ones first: they are named
        key = _reads_as(printed[name]) if table == "latex" else printed[name]
        if key in seen:
            other = seen[key]  # renamed: those come first
            how = (f"{other} and {name} are both given {printed[other]!r}" if name in renamed else
                   f"{other} is given {printed[other]!r}, which is how {name} prints")
            raise ParameterError(f"{label}: [{table}] {how}; two symbols would read the same")
        seen[key] = name


def _atom(tex: str) -> str:
    r"""A renamed symbol as an atom that takes a superscript: ``{K^{\star}}`` (a ``^{T}`` after
    ``K^{\star}`` would be TeX's double superscript), others as they are."""
    depth, top_sup = 0, False
    for ch in tex:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        top_sup |= ch == "^" and depth == 0
    return "{" + tex + "}" if top_sup else tex


def _read(path: Path, label: str) -> str:
    """The file's text, read without following a swap to a FIFO or device and without reading
    more than ``MAX_NOTATION_BYTES``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as e:
        raise ParameterError(f"{label}: {(e.strerror or 'cannot be read').lower()}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # replaced since checks.reading_file looked
            raise ParameterError(f"{label}: not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(MAX_NOTATION_BYTES + 1)
    except OSError as e:
        raise ParameterError(f"{label}: {(e.strerror or 'cannot be read').lower()}") from None
    finally:
        os.close(fd)
    if len(data) > MAX_NOTATION_BYTES:
        raise ParameterError(f"{label}: more than the {MAX_NOTATION_BYTES} bytes a notation file may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ParameterError(f"{label}: not UTF-8 text (byte {e.start})") from None


def _unique_keys(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} is given twice")
        out[k] = v
    return out


def _parse(path: Path, label: str):
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ParameterError(f"{label}: expected a .toml or .json file (the suffix says which), got {suffix or 'none'}")
    text = _read(path, label)
    try:
        if suffix == ".json":
            return json.loads(text, object_pairs_hook=_unique_keys)
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10: the same parser as a package
            import tomli as tomllib
        return tomllib.loads(text)
    except (ValueError, RecursionError) as e:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        what = "JSON" if suffix == ".json" else "TOML"
        raise ParameterError(f"{label}: not valid {what}: {' '.join(str(e).split())}") from None


def _from_mapping(data, label: str, empty: bool = False) -> Notation:
    if not isinstance(data, dict):
        raise ParameterError(f"{label}: expected tables [latex] and [text], got {type(data).__name__}")
    stray = [k for k in data if k not in TABLES]
    if stray:
        raise ParameterError(f"{label}: {', '.join(map(str, stray))}: not a table of a notation; put symbols under "
                             "[latex] (LaTeX and Markdown) or [text] (plain text)")
    tables = {}
    for table in TABLES:
        names = data.get(table, {})
        if not isinstance(names, dict):
            raise ParameterError(f"{label}: [{table}]: expected a table of symbol = string, got "
                                 f"{type(names).__name__}")
        check = checks.latex_math if table == "latex" else checks.symbol_text
        for key, value in names.items():
            if not isinstance(key, str) or not checks.IDENTIFIER.match(key):
                raise ParameterError(f"{label}: [{table}] {key!r}: not a symbol's name (a letter, then letters, digits "
                                     "or _)")
            if not isinstance(value, str):
                raise ParameterError(f"{label}: [{table}] {key}: expected a string, got {type(value).__name__} "
                                     f"{checks._shown(value)}")
            check(value, f"{label}: [{table}] {key}")
        _distinct(label, table, names, names)
        tables[table] = dict(names)
    if not (tables["latex"] or tables["text"] or empty):
        raise ParameterError(f"{label}: renames nothing; give symbols under [latex] or [text]")
    return Notation(tables["latex"], tables["text"], label)


def read_notation(value, name: str = "notation") -> Notation | None:
    """A notation from a TOML or JSON file (a path), a mapping of the same tables, or a
    ``Notation``; None for None (the toolkit's own symbols).

    Raises:
        ParameterError: naming ``name`` (and the file): not one of those; a file that is not a
            readable regular file of at most ``MAX_NOTATION_BYTES`` (a folder, a FIFO, a device,
            a link to one), not UTF-8, not valid TOML or JSON; a table other than [latex] and
            [text]; a value that is not a string, is empty, is not safe LaTeX (``checks.latex_math``)
            or a plain name (``checks.symbol_text``); two symbols given the same string.
    """
    if value is None:
        return value
    if isinstance(value, Notation):  # checked again: one built by hand has not been (one of a report's may be empty)
        return _from_mapping({"latex": value.latex, "text": value.text}, str(value.label), empty=True)
    if isinstance(value, dict):
        return _from_mapping(value, name)
    if isinstance(value, (str, os.PathLike)):
        path = checks.reading_file(value, name, max_bytes=MAX_NOTATION_BYTES)
        label = f"{name} {path}"
        return _from_mapping(_parse(path, label), label)
    raise ParameterError(f"{name}: expected a TOML or JSON file, a mapping of [latex] and [text] or None, got "
                         f"{type(value).__name__} {checks._shown(value)}")
