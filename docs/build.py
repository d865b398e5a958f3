"""Build the documentation site: the theory pages, getting started, the API reference from the
docstrings, and the notebooks, executed at build time (they ship without outputs).

    python docs/build.py [--out DIR]    # default docs/_build/html; open DIR/index.html
    python docs/build.py --no-execute   # the notebooks as they are (without outputs): quick
    python docs/build.py --executed DIR # the notebooks as the tests executed them (.ci/run)

Warnings are errors (a broken link, a docstring Sphinx cannot read, a notebook cell that
fails). The sources are assembled in a temporary folder (docs/ and notebooks/ side by side), so
the build writes nothing but DIR.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    """Assemble the sources and run Sphinx with warnings as errors; the exit status is Sphinx's."""
    from fundamental.cli.common import Parser  # a bad flag is one line, exit 2, as for the toolkit's CLI

    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "_build" / "html"),
                    help="the HTML folder (a new or empty one, or a site this script built; others need --force)")
    ap.add_argument("--force", action="store_true", help="build into a non-empty folder that holds no site of ours")
    ap.add_argument("--no-execute", action="store_true", help="do not run the notebooks (quick, no outputs)")
    ap.add_argument("--executed", metavar="DIR", help="take the notebooks from DIR, executed by tests/test_notebooks.py "
                                                       "(FUNDAMENTAL_EXECUTED_NOTEBOOKS), instead of running them again")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from fundamental import files
    from fundamental.errors import FundamentalError

    out = Path(args.out)
    ours = (out / ".buildinfo").is_file()  # Sphinx's stamp: a site built here before is rebuilt in place
    try:
        files.out_folder(out, "--out", force=args.force or ours)
        files.folder(out, "--out")  # made now: a folder that cannot be made is one line, not Sphinx's crash
        if args.executed:
            from fundamental.checks import reading_folder
            reading_folder(args.executed, "--executed")
    except FundamentalError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    from sphinx.cmd.build import build_main

    with tempfile.TemporaryDirectory(prefix="fundamental-docs-") as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(ROOT / "docs", src, ignore=shutil.ignore_patterns("_build"))
        shutil.copytree(ROOT / "notebooks", src / "notebooks", ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        if args.executed:  # every notebook must have been executed: none is shown without outputs
            names = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb"))
            missing = [n for n in names if not (Path(args.executed) / n).is_file()]
            if missing:
                print(f"--executed {args.executed}: no executed copy of {missing}", file=sys.stderr)
                return 2
            for n in names:
                shutil.copyfile(Path(args.executed) / n, src / "notebooks" / n)
        options = ["-D", "nb_execution_mode=off"] if args.no_execute or args.executed else []
        return build_main(["-W", "--keep-going", "-q", "-b", "html", "-d", str(Path(tmp) / "doctrees"),
                           *options, str(src), str(out)])


if __name__ == "__main__":
    sys.exit(main())
