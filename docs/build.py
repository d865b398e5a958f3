"""Build the documentation site: the theory pages, getting started, the API reference from the
docstrings, and the notebooks, executed at build time (they ship without outputs).

    python docs/build.py [--out DIR]    # default docs/_build/html; open DIR/index.html
    python docs/build.py --no-execute   # the notebooks as they are (without outputs): quick
    python docs/build.py --executed DIR # the notebooks as the tests executed them (.ci/run)

Warnings are errors (a broken link, a docstring Sphinx cannot read, a notebook cell that
fails). The sources are assembled and the site is built in a temporary folder (docs/ and
notebooks/ side by side); only a build that succeeds is copied into DIR, file by file, through
the toolkit's one writer (``fundamental.files``: nothing written through a link, each file
replaced atomically), so the build writes nothing but DIR and a failed build leaves DIR as it
was.

DIR may be new, empty, or a site this script built: its manifest (.fundamental-site.json, written
by the build) lists every file with its SHA-256, and a folder every file of which it lists, with
that content, is rebuilt in place; its files the new site no longer has are removed. Any other
folder (another project's site, a file edited or added) needs --force, and even then only the
site's files are written: nothing else there is removed. A link, a device or a FIFO anywhere
under DIR is refused before the build.

The formulas are typeset by MathJax 2, copied from Debian's ``libjs-mathjax``
(/usr/share/javascript/mathjax) into the site, so that the pages read offline; without it the
build stops, naming the package (never a CDN). The stages go to standard error, one line each
(a line per notebook executed); the last line on standard output names the index.html to open.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
from pathlib import Path, PurePosixPath

ROOT = Path(__file__).resolve().parent.parent
#: the build's record of the files it wrote into DIR: what makes a folder "a site this script built"
MANIFEST = ".fundamental-site.json"
FORMAT = "fundamental documentation site, version 1"
#: Debian's libjs-mathjax (MathJax 2), and what of it the site serves: the loader, the combined
#: configuration docs/conf.py names, its input, element and CommonHTML output code, the extensions
#: TeX loads on demand, the TeX web fonts and the English messages
MATHJAX = Path("/usr/share/javascript/mathjax")
MATHJAX_PARTS = ("MathJax.js", "config/TeX-AMS_CHTML.js", "extensions", "jax/input/TeX", "jax/element",
                 "jax/output/CommonHTML", "fonts/HTML-CSS/TeX/woff", "localization/en")


def _read(path: Path) -> bytes | None:
    """The bytes of ``path`` if it is a regular file, read without following a link or waiting
    on a FIFO; None for anything else."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            return None
        return fh.read()


def _sha256(path: Path) -> str | None:
    data = _read(path)
    return None if data is None else hashlib.sha256(data).hexdigest()


def _walk(root: Path) -> tuple[list, list]:
    """(files, folders) under ``root``, as relative POSIX names, links not followed: ``files``
    the regular files, ``folders`` the real folders (the entries of other kinds are neither)."""
    from fundamental.checks import kind_of
    from fundamental.errors import FundamentalError

    def refuse(e: OSError):
        raise FundamentalError(f"--out {root}: {e.filename}: {(e.strerror or str(e)).lower()}")

    found, folders = [], []
    for here, dirs, names in os.walk(root, onerror=refuse):
        rel = PurePosixPath(Path(here).relative_to(root).as_posix())
        folders += [(rel / d).as_posix() for d in dirs if kind_of(Path(here) / d) == "a folder"]
        found += [(rel / n).as_posix() for n in names if kind_of(Path(here) / n) == "a file"]
    return sorted(found), sorted(folders)


def _plain(name) -> bool:
    """A name a manifest may record: relative, inside the folder (no '..', no '.', no empty part)."""
    if not isinstance(name, str) or not name or "\0" in name or "\\" in name:
        return False
    p = PurePosixPath(name)
    return not p.is_absolute() and all(part not in ("", ".", "..") for part in name.split("/")) and name != MANIFEST


def _recorded(out: Path) -> dict:
    """What the manifest in ``out`` records: each name -> its SHA-256s ({} without a readable manifest)."""
    data = _read(out / MANIFEST)
    try:
        meta = json.loads(data) if data is not None else None
    except (ValueError, UnicodeDecodeError, RecursionError):
        return {}
    recorded = meta.get("files") if isinstance(meta, dict) and meta.get("format") == FORMAT else None
    if not isinstance(recorded, dict):
        return {}
    return {name: set(hashes) for name, hashes in recorded.items()
            if _plain(name) and isinstance(hashes, list) and all(isinstance(h, str) for h in hashes)}


def _manifest(recorded: dict) -> str:
    return json.dumps({"format": FORMAT,
                       "about": "written by docs/build.py: the files of the site it built here, with their SHA-256; "
                                "a folder every file of which is listed, with that content, is rebuilt without --force",
                       "files": {name: sorted(hashes) for name, hashes in sorted(recorded.items())}}, indent=1) + "\n"


def _check_out(out: Path, force: bool) -> dict:
    """The checks on DIR before any work (``files.out_folder``, every folder under it included);
    returns what its manifest records (``_recorded``)."""
    from fundamental import files
    from fundamental.checks import kind_of, path_text

    path_text(out, "--out")
    recorded, folders = {}, []
    if kind_of(out) == "a folder":
        present, folders = _walk(out)
        recorded = _recorded(out)
        if recorded and not force:  # ours: every regular file recorded, with its content
            force = all(name == MANIFEST or _sha256(out / name) in recorded.get(name, ()) for name in present)
    files.out_folder(out, "--out", force=force, subfolders=folders)
    files.folder(out, "--out")  # made now: a folder that cannot be made is one line, not a crash after the build
    return recorded


def _install(site: Path, out: Path, recorded: dict) -> int:
    """Copy the built ``site`` into ``out`` through ``files.write``; remove the files of the site
    built before (``recorded``, their content unchanged) that this one no longer has; the
    manifest first (the old and the new content of each file: an interrupted copy leaves a
    folder that is still ours), then, when all is in place, the new one. Returns the file count."""
    from fundamental import files

    built, _ = _walk(site)
    new = {name: {hashlib.sha256((site / name).read_bytes()).hexdigest()} for name in built}
    files.write(out / MANIFEST, _manifest({**recorded, **{n: h | recorded.get(n, set()) for n, h in new.items()}}),
                "the site's manifest")
    for name in built:
        files.folder((out / name).parent, "--out")
        files.write(out / name, (site / name).read_bytes(), name)
    emptied = set()
    for name, hashes in recorded.items():
        if name not in new and _sha256(out / name) in hashes and files.remove(out / name, name):
            emptied.update(PurePosixPath(name).parents)
    for folder in sorted(emptied, key=lambda p: -len(p.parts)):  # the deepest first; never one with anything in it
        if folder.parts:
            try:
                (out / folder).rmdir()
            except OSError:
                pass
    files.write(out / MANIFEST, _manifest(new), "the site's manifest")
    return len(built)


def _stage(text: str) -> None:
    """A progress line on standard error (the build takes minutes with the notebooks executed)."""
    print(text, file=sys.stderr, flush=True)


def _check_mathjax() -> None:
    """Refuse to build without the local MathJax: the site would show raw TeX offline."""
    from fundamental.errors import FundamentalError

    missing = [part for part in MATHJAX_PARTS if not (MATHJAX / part).exists()]
    if missing:
        raise FundamentalError(f"MathJax 2 is not installed ({MATHJAX / missing[0]} is missing): the site serves "
                               "its own copy so that its formulas typeset offline; install it with "
                               "`apt-get install libjs-mathjax`")


def _assemble(src: Path, executed: str | None) -> str | None:
    """Lay out the sources in ``src``: docs/, notebooks/ beside it (from ``executed`` if given),
    MathJax in _static/mathjax. Returns why it cannot, or None."""
    shutil.copytree(ROOT / "docs", src, ignore=shutil.ignore_patterns("_build"))
    shutil.copytree(ROOT / "notebooks", src / "notebooks", ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    for part in MATHJAX_PARTS:  # copied, not linked: the site must hold the files themselves
        if (MATHJAX / part).is_dir():
            shutil.copytree(MATHJAX / part, src / "_static" / "mathjax" / part)
        else:
            (src / "_static" / "mathjax" / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(MATHJAX / part, src / "_static" / "mathjax" / part)
    if executed:  # every notebook must have been executed: none is shown without outputs
        names = sorted(p.name for p in (ROOT / "notebooks").glob("*.ipynb"))
        missing = [n for n in names if not (Path(executed) / n).is_file()]
        if missing:
            return f"--executed {executed}: no executed copy of {missing}"
        for n in names:
            shutil.copyfile(Path(executed) / n, src / "notebooks" / n)
    return None


def main(argv=None) -> int:
    """Assemble the sources, run Sphinx with warnings as errors into a temporary folder and, if
    it succeeds, copy the site into --out; the exit status is Sphinx's (2 for a refusal)."""
    from fundamental.cli.common import Parser  # a bad flag is one line, exit 2, as for the toolkit's CLI

    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "_build" / "html"),
                    help="the HTML folder (a new or empty one, or a site this script built; others need --force)")
    ap.add_argument("--force", action="store_true",
                    help="build into a non-empty folder that is not a site of ours (its other files are kept)")
    ap.add_argument("--no-execute", action="store_true", help="do not run the notebooks (quick, no outputs)")
    ap.add_argument("--executed", metavar="DIR", help="take the notebooks from DIR, executed by tests/test_notebooks.py "
                                                       "(FUNDAMENTAL_EXECUTED_NOTEBOOKS), instead of running them again")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from fundamental.errors import FundamentalError

    out = Path(args.out)
    try:
        if args.executed:  # before --out, whose check may create DIR: a refusal leaves nothing behind
            from fundamental.checks import reading_folder
            reading_folder(args.executed, "--executed")
        _check_mathjax()
        recorded = _check_out(out, args.force)
    except FundamentalError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    from sphinx.cmd.build import build_main

    with tempfile.TemporaryDirectory(prefix="fundamental-docs-") as tmp:
        src, site = Path(tmp) / "src", Path(tmp) / "html"
        _stage(f"assembling the sources (docs/, notebooks/, MathJax from {MATHJAX}) in {tmp}")
        try:
            refusal = _assemble(src, args.executed)
        except OSError as e:  # an unreadable file among the sources or MathJax's: one line, not a traceback
            refusal = "assembling the sources: " + " ".join(
                (f"{e.filename}: {e.strerror.lower()}" if e.strerror else str(e)).split())
        if refusal:
            print(f"error: {refusal}", file=sys.stderr)
            return 2
        options = ["-D", "nb_execution_mode=off"] if args.no_execute or args.executed else []
        notebooks = ("as executed in " + args.executed if args.executed else
                     "without outputs" if args.no_execute else "executed now, one line each")
        _stage(f"building the site with Sphinx, warnings as errors; the notebooks {notebooks}")
        status = build_main(["-W", "--keep-going", "-q", "-b", "html", "-d", str(Path(tmp) / "doctrees"),
                             *options, str(src), str(site)])
        if status != 0:
            print(f"the build failed (Sphinx's status {status}); {out} is left as it was", file=sys.stderr)
            return status
        _stage(f"copying the site into {out}")
        try:
            count = _install(site, out, recorded)
        except FundamentalError as e:
            print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
            return 2
    print(f"wrote the site ({count} files): open {(out / 'index.html').resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
