"""What the subcommands share: the argument parser class, argument types built on the one
vocabulary of checks (``fundamental.checks``), the model flags, and the checked targets of the
one writer (``fundamental.files``)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from .. import checks, files, models
from ..analysis.verification import compare, default_sizes
from ..canonical import canonical_form
from ..core.sizes import size_values
from ..errors import FundamentalError, ParameterError


class Parser(argparse.ArgumentParser):
    """argparse, with a bad argument reported as one line (no usage block) and exit code 2."""

    def error(self, message):
        """Exit 2 with one line."""
        self.exit(2, f"error: {message}\n")


def number(kind, text: str):
    """The int or float (``kind``) a flag's item spells (``checks.number_text``: ASCII digits
    only), or ValueError."""
    try:
        return checks.number_text(text, "value", kind)
    except ParameterError:
        raise ValueError(text) from None


def typed(kind, check, what: str):
    """An argparse type: ``kind`` of the text (int or float, ``number``), then ``check(value,
    name)`` from the vocabulary of checks; a refusal is one line, argparse names the flag."""
    def parse(text: str):
        text = checks_text(text)
        try:
            value = number(kind, text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        try:
            return check(value, "value")
        except ParameterError as e:
            raise argparse.ArgumentTypeError(str(e).removeprefix("value: ")) from None
    parse.kind = "number"
    return parse


def checks_text(text: str) -> str:
    """A flag's text: not empty, at most 4096 characters, no NUL or other control character."""
    try:
        checks.text(text, "value")
    except ParameterError as e:
        raise argparse.ArgumentTypeError(str(e).removeprefix("value: ")) from None
    if any(ord(c) < 32 and c not in "\t" for c in text):
        raise argparse.ArgumentTypeError(f"a control character in {text[:40]!r}")
    return text


def TEXT(text: str) -> str:  # noqa: N802 (an argparse type, named like the others)
    """The argparse type of every free-text flag (set on each by ``check_every_flag``)."""
    return checks_text(text)


TEXT.kind = "text"


class _StoreOnce(argparse._StoreAction):
    """A flag that takes one value refuses a second (argparse would keep the last silently)."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = namespace.__dict__.setdefault("_flags_given", set())
        if self.dest in given:
            parser.error(f"argument {option_string}: given twice; give it once")
        given.add(self.dest)
        setattr(namespace, self.dest, values)


def check_every_flag(p: argparse.ArgumentParser):
    """Give every flag that takes free text the TEXT type, and every one-value flag the refusal
    of a repeat, so that no flag, today's or tomorrow's, reaches a command unchecked."""
    for a in p._actions:
        if a.nargs != 0 and a.type is None and a.choices is None:
            a.type = TEXT
        if type(a) is argparse._StoreAction and a.option_strings:
            a.__class__ = _StoreOnce


def names(text: str | None, flag: str) -> list | None:
    """'a, b' -> ['a', 'b'] (None for None); an empty item or a repeated name is refused."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise FundamentalError(f"{flag} {text!r}: expected comma-separated names, one empty")
    if len(set(items)) != len(items):
        raise FundamentalError(f"{flag} {text!r}: a name is given twice")
    return items


def scheduler(text: str) -> str:
    """--scheduler: local, serial, or a Dask scheduler's address (tcp://HOST:PORT or HOST:PORT)."""
    text = checks_text(text)
    if text in ("local", "serial"):
        return text
    host, sep, port = text.removeprefix("tcp://").rpartition(":")
    if not sep or not re.fullmatch(r"[A-Za-z0-9_.\-]+|\[[0-9A-Fa-f:]+\]", host) or not re.fullmatch(r"[0-9]+", port) \
            or not 1 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"expected local, serial or a scheduler address tcp://HOST:PORT, got {text!r}")
    return text


scheduler.kind = "text"


def count_type(least: int = 1, most: int = checks.MAX_COUNT):
    """An argparse type: an integer from ``least`` to ``most``."""
    return typed(int, lambda v, name: checks.count(v, name, least, most), f"an integer from {least} to {most}")


def real_type(low=None, high=None, low_open=False, high_open=False):
    """An argparse type: a finite number in the given range."""
    return typed(float, lambda v, name: checks.real_scalar(v, name, low, high, low_open, high_open), "a number")


#: the largest size (n_c, n_q, ...) the command line derives or generates for: past it the
#: symbolic work and the generated code would not end in a useful time
MAX_SIZE = 10_000
COUNT = count_type(1, 10**6)
SEED = count_type(0, 2**32 - 1)  # numpy's seed range
FRACTION = real_type(0.0, 1.0, low_open=True, high_open=True)
FACETS = count_type(3, 64)  # the facets of a friction pyramid
FRICTION = real_type(0.0, 10.0)  # a friction coefficient (0: frictionless)
CONTACT_FRICTION = typed(float, checks.friction, "a number")  # a contact's mu: in (0, 10]
FORCE_BOUND = real_type(0.0, checks.MAX_MAGNITUDE, low_open=True)  # a contact's largest normal force (N)


def model_args(p: argparse.ArgumentParser):
    """The flags that choose a model (grasp, humanoid, humanoid-box) and its variant."""
    p.add_argument("model", choices=["grasp", "humanoid", "humanoid-box"],
                   help="grasp: the FGE of docs/theory/fge.md; humanoid: the FLME of docs/theory/flme.md; humanoid-box: the "
                        "whole-body equation of docs/theory/flme.md for a humanoid carrying a box (feet on the ground, "
                        "hands on the box)")
    p.add_argument("--levels", default=None,
                   help="grasp: a named stack (rigid, elastic, hard_synergy, soft_synergy, soft_synergy_elastic, "
                        "adaptive_synergy, vsa, soft_synergy_vsa) or comma-separated levels; default "
                        "soft_synergy_elastic")
    p.add_argument("--no-preload", action="store_true", help="grasp: drop the preload terms Q, U, Sigma")
    p.add_argument("--planar", action="store_true", help="grasp: planar (n_w = 3) instead of spatial (n_w = 6)")
    p.add_argument("--object-jacobian", action="store_true", help="grasp: keep the object Jacobian J_o as a symbol")
    p.add_argument("--world-load", action="store_true",
                   help="grasp: the reference load is fixed in the world (the object's weight): the term W u")
    p.add_argument("--joints", choices=["elastic", "rigid"], default=None, help="humanoid: joints (default elastic)")
    p.add_argument("--no-geometric", action="store_true", help="humanoid: drop the geometric and gravity terms")
    p.add_argument("--no-com", action="store_true", help="humanoid: no centre-of-mass row")
    p.add_argument("--inputs", help="comma-separated input variables (default: the model's)")


def humanoid_flags(args) -> list:
    """The humanoid model's flags that were given."""
    return [f for f, on in (("--joints", args.joints is not None), ("--no-geometric", args.no_geometric),
                            ("--no-com", args.no_com)) if on]


def input_names(args):
    """--inputs as a tuple of names, or None (the model's)."""
    return None if args.inputs is None else tuple(names(args.inputs, "--inputs"))


def build_form(args, sizes=None, backend="python"):
    """The model's block system and its canonical form on the --inputs, the derivation's stages on
    standard error (``stage``). ``sizes`` (given to a comparison on ``backend``) are checked against
    the model first, so that a refusal comes before the derivation and its stages."""
    system = model_system(args)
    if sizes is not None:
        at = {**default_sizes(system), **sizes}
        try:
            size_values(system, at)
        except ParameterError as e:
            raise ParameterError(f"--sizes: {e}") from None
        if backend == "c":
            from codegen.graph import check_elements

            check_elements(system, at, "--sizes")  # a C evaluator that could not be built
    return system, canonical_form(system, input_names(args), progress=stage)


def model_system(args):
    """The block system the model flags describe (each family's flags refused on the other)."""
    grasp_only = [f for f, on in (("--levels", args.levels is not None), ("--no-preload", args.no_preload),
                                  ("--planar", args.planar), ("--object-jacobian", args.object_jacobian),
                                  ("--world-load", args.world_load)) if on]
    humanoid_only = humanoid_flags(args)
    if args.model in ("humanoid", "humanoid-box"):
        if grasp_only:
            raise FundamentalError(f"{', '.join(grasp_only)}: options of the grasp model, not of {args.model}")
        build = models.humanoid if args.model == "humanoid" else models.humanoid_with_box
        system = build(args.joints or "elastic", geometric=not args.no_geometric, com=not args.no_com)
    else:
        if humanoid_only:
            raise FundamentalError(f"{', '.join(humanoid_only)}: options of the humanoid model, not of grasp")
        # one name is a named stack unless it is a level; a comma-separated list is levels
        levels = args.levels or "soft_synergy_elastic"
        if "," in levels or levels in models.LEVELS:
            levels = names(levels, "--levels")
        system = models.grasp(levels, preload=not args.no_preload, n_w=3 if args.planar else 6,
                              object_jacobian=args.object_jacobian, world_load=args.world_load)
    return system


def notation_arg(p: argparse.ArgumentParser):
    """The --notation flag of a command that prints formulas."""
    p.add_argument("--notation", metavar="FILE",
                   help="a TOML or JSON file renaming symbols to a paper's own: [latex] K_c = '\\mathbf{K}_{c}' "
                        "(LaTeX and Markdown), [text] K_c = \"Kc\" (plain text)")


def notation(args):
    """The --notation file read and checked before any work (``printing.notation``), or None;
    its names are checked against the symbols when the formulas are printed."""
    from ..printing.notation import read_notation

    return read_notation(args.notation, "--notation")


def file_target(path: str, flag: str, force: bool = False) -> Path | None:
    """Where a --latex / --markdown / --plot file goes, checked before any work (``files.target``):
    None for "-" (standard output)."""
    return None if path == "-" else files.target(path, flag, force)


def out_dir(path: str | None, flag: str = "--out", force: bool = False) -> Path | None:
    """A report folder, checked before any work (``files.out_folder``)."""
    return None if path is None else files.out_folder(path, flag, force)


def plot_target(args) -> Path | None:
    """The checked --plot file (standard output is not offered): its suffix one matplotlib
    writes (``checks.figure_format``; none: PNG), then ``files.target``, before any work."""
    if not args.plot:
        return None
    if args.plot == "-":
        raise FundamentalError("--plot: a figure is written to a file, not to standard output")
    checks.figure_format(args.plot, "--plot")
    return file_target(args.plot, "--plot", args.force)


def tell(line: str) -> None:
    """One line on standard error, flushed. Standard error closed, or a pipe whose reader has left,
    silences it: what is told (a stage, a warning, the refusal) is never why a run fails or
    changes its exit code."""
    err = sys.stderr
    if err is None:  # started without standard error: print(file=None) would write to stdout
        return
    try:
        err.write(line + "\n")
        err.flush()
    except (OSError, ValueError):  # a broken pipe, a full disk, a closed file: the work goes on
        pass


def stage(line: str) -> None:
    """The command line's progress (``checks.progress``): each named stage on a line of its own on
    standard error, ``progress: ...``, as the stage begins, whether standard error is a terminal,
    a file or a pipe (standard output, the result, never holds one); silent where ``tell`` is.
    Standard output is flushed first, so that both on one pipe (``2>&1``) keep their order."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError, AttributeError):  # its own failure is the result's to report, not a stage's
        pass
    tell(f"progress: {line}")


def emit(target: Path | None, text: str, what: str, say=None):
    """Write ``text`` to the checked target (stdout for None), atomically; the line saying so
    goes to ``say`` (default stdout; stderr when another output goes to stdout)."""
    if target is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return
    files.write(target, text, what)
    print(f"wrote {what} to {target}", file=say or sys.stdout)


def run_compare(cf, n, seed, sizes, tol, backend="python", say=None) -> int:
    """Compare a canonical form against the dense solve (and the generated C) on random instances;
    the table goes to ``say`` (default stdout); the exit code: 0 within ``tol``, 1 above it. The
    stages (generating and compiling the C, the instances) go to standard error (``stage``)."""
    if backend == "c":
        import tempfile

        import codegen

        with tempfile.TemporaryDirectory(prefix="fundamental-compare-") as tmp:
            at = {**default_sizes(cf.system), **(sizes or {})}
            out = codegen.generate(cf, sizes=at, outputs="all", name="compare_eval", out_dir=tmp, progress=stage)
            stage("compiling the C evaluator")
            report = compare(cf, n, seed, sizes, tol, extra={"c": codegen.load(out)}, progress=stage)
    else:
        report = compare(cf, n, seed, sizes, tol, progress=stage)
    print(report.table(cf.system.named_blocks), file=say or sys.stdout)
    return 0 if report.ok else 1


def items(text: str, flag: str, sep: str = ",") -> list:
    """``text`` split at ``sep``, each item stripped; an empty item (two separators in a row, or
    one at an end) is refused, never dropped."""
    parts = [t.strip() for t in text.split(sep)]
    if not all(parts):
        raise ParameterError(f"{flag} {text!r}: an empty item; separate the items by one {sep!r}")
    return parts


def parse_sizes(text: str) -> dict:
    """'n_c=9,n_q=8' -> {'n_c': 9, 'n_q': 8} (for the command line): each size ASCII digits."""
    out = {}
    for item in items(text, "--sizes"):
        key, sep, value = item.partition("=")
        if not sep or not checks.INTEGER_TEXT.fullmatch(value.strip()) or not key.strip():
            raise ParameterError(f"--sizes: expected name=positive-integer items, got {item!r}")
        if key.strip() in out:
            raise ParameterError(f"--sizes: {key.strip()} is given twice")
        out[key.strip()] = checks.count(int(value), f"--sizes {key.strip()}", 1, MAX_SIZE)
    return out


def parse_structure(text: str) -> dict:
    """'K_c=diagonal,K_q=diagonal' -> {'K_c': 'diagonal', 'K_q': 'diagonal'} (none for no text)."""
    out = {}
    for item in items(text, "--structure") if text else []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise FundamentalError(f"--structure: expected name=kind items, got {item!r}")
        if key.strip() in out:
            raise FundamentalError(f"--structure: {key.strip()} is given twice")
        out[key.strip()] = value.strip()
    return out


def known_name(name: str, known, what: str) -> str:
    """``name`` if it is one of ``known``; else a one-line error with the closest names."""
    import difflib

    if name not in known:
        close = difflib.get_close_matches(name, list(known), n=3)
        raise FundamentalError(f"{what}: unknown {name!r}; known: {sorted(known)}"
                               + (f" (closest: {close})" if close else ""))
    return name


def floats(text: str, what: str) -> tuple:
    """'1,2.5' -> (1.0, 2.5), each a finite number (``checks.real_scalar``), at least one; an
    empty item is refused (``items``)."""
    parts = items(text, what)
    try:
        values = tuple(number(float, v) for v in parts)
    except ValueError:
        raise FundamentalError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    return tuple(checks.real_scalar(v, what) for v in values)


def integers(text: str, what: str) -> tuple:
    """'0,2' -> (0, 2): comma-separated integers of ASCII digits (0.7 is refused, not truncated)."""
    parts = items(text, what)
    try:
        values = tuple(number(int, v) for v in parts)
    except ValueError:
        raise FundamentalError(f"{what}: expected comma-separated integers, got {text!r}") from None
    return tuple(checks.count(v, what, -checks.MAX_COUNT, checks.MAX_COUNT) for v in values)


def groups(text: str, flag: str, width: int, parse=floats) -> list:
    """'0,0;2,2' -> [(0.0, 0.0), (2.0, 2.0)]: ;-separated groups, each ``width`` items read by
    ``parse`` (``floats``, or ``integers`` for indices); an empty group is refused."""
    rows = [parse(part, flag) for part in items(text, flag, ";")]
    if any(len(r) != width for r in rows):
        raise FundamentalError(f"{flag} {text!r}: expected ;-separated groups of {width} numbers")
    return rows
