"""``fundamental derive`` and ``fundamental compare``: a canonical form, printed, written and
checked against the dense numeric solve."""

from __future__ import annotations

import sys

from ..analysis.verification import DEFAULT_TOL
from ..errors import FundamentalError
from .common import (
    COUNT,
    FRACTION,
    SEED,
    build_form,
    emit,
    file_target,
    model_args,
    notation,
    notation_arg,
    parse_sizes,
    run_compare,
    stage,
)


def cmd_derive(args) -> int:
    """``fundamental derive``: print (and optionally write and check) a canonical form."""
    latex = file_target(args.latex, "--latex", args.force) if args.latex else False
    markdown = file_target(args.markdown, "--markdown", args.force) if args.markdown else False
    if latex is None and markdown is None:
        raise FundamentalError("--latex -, --markdown -: both to standard output would run two documents together; "
                               "give one of them a file")
    if latex and markdown and latex.resolve() == markdown.resolve():
        raise FundamentalError(f"--latex, --markdown: the same file {latex}; the second would replace the first")
    sizes = parse_sizes(args.sizes) if args.sizes else None
    names = notation(args)
    # a document on standard output ('-') is all that goes there: the text for people goes to stderr
    say = sys.stderr if latex is None or markdown is None else sys.stdout
    system, cf = build_form(args, sizes if args.check else None)
    stage("printing the maps")
    print(cf.text(names), file=say)  # checks the notation's names against the form's: before any file is written
    if args.trace:
        print(file=say)
        print(cf.trace(), file=say)
    if latex is not False:
        from ..printing import latex_document
        stage("writing the LaTeX document")
        emit(latex, latex_document(cf, "fundamental " + " ".join(sys.argv[1:]), names), "LaTeX", say)
    if markdown is not False:
        stage("writing the Markdown document")
        emit(markdown, cf.markdown(names), "Markdown", say)
    if args.check:
        print(file=say)
        return run_compare(cf, args.check, args.seed, sizes, args.tol, say=say)
    return 0


def cmd_compare(args) -> int:
    """``fundamental compare``: symbolic maps against the dense solve on random instances."""
    sizes = parse_sizes(args.sizes) if args.sizes else None
    _, cf = build_form(args, sizes or {}, args.backend)
    return run_compare(cf, args.random, args.seed, sizes, args.tol, args.backend)


def add(sub):
    """Register the derive, compare subcommands."""
    d = sub.add_parser("derive", help="derive a canonical form with GEROME-B and print its maps")
    model_args(d)
    d.add_argument("--latex", metavar="FILE", help="write a standalone LaTeX document of the formulas (- for stdout: then the text "
                        "report goes to stderr)")
    d.add_argument("--markdown", metavar="FILE", help="write the formulas as Markdown (- for stdout: then the text report goes to stderr)")
    d.add_argument("--force", action="store_true", help="replace an existing --latex / --markdown file")
    notation_arg(d)
    d.add_argument("--trace", action="store_true", help="print the pivot plan (step, column, row, pivot)")
    d.add_argument("--check", type=COUNT, default=0, metavar="N",
                   help="then compare against the dense numeric solve on N random instances")
    d.add_argument("--seed", type=SEED, default=0)
    d.add_argument("--sizes", help="sizes for --check, e.g. n_c=9,n_q=8,n_s=2,n_w=6")
    d.add_argument("--tol", type=FRACTION, default=DEFAULT_TOL)
    d.set_defaults(func=cmd_derive)

    c = sub.add_parser("compare", help="symbolic maps against the dense numeric solve on random instances")
    model_args(c)
    c.add_argument("--random", type=COUNT, default=20, metavar="N", help="number of random instances (default 20)")
    c.add_argument("--seed", type=SEED, default=0)
    c.add_argument("--sizes", help="e.g. n_c=9,n_q=8,n_s=2,n_w=6 (default: those, filtered to the model)")
    c.add_argument("--tol", type=FRACTION, default=DEFAULT_TOL, help=f"relative tolerance (default {DEFAULT_TOL:g})")
    c.add_argument("--backend", choices=["python", "c"], default="python",
                   help="c: also generate, compile and run a C evaluator (a third column)")
    c.set_defaults(func=cmd_compare)
