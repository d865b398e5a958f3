"""The documentation site builds with warnings as errors (docs/build.py): the theory pages, the
getting-started page, the API reference from the docstrings, and the notebooks. Here without
running the notebooks (tests/test_notebooks.py runs them); `.ci/run` builds the site with them
executed."""

import hashlib
import json
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_the_site_builds_with_warnings_as_errors(docs_site):
    out, r = docs_site  # the session's build (conftest.py), which tests/test_docs_browser.py reads too
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    pages = {p.relative_to(out).as_posix() for p in out.rglob("*.html")}
    assert {"index.html", "getting-started.html", "api.html", "theory/fge.html", "theory/gerome.html",
            "notebooks/01_symbolic_core.html"} <= pages
    api = (out / "api.html").read_text()
    for name in ("canonical_form", "ExplicitForm", "RationalField", "name_repeats", "Grasp", "optimize"):
        assert name in api, name
    manifest = json.loads((out / ".fundamental-site.json").read_text())["files"]  # what makes the folder ours
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {".fundamental-site.json"}
    assert set(manifest) == written
    assert all(manifest[n] == [hashlib.sha256((out / n).read_bytes()).hexdigest()] for n in written)
    # where the site is, last (its own line on stdout), after a line per stage on stderr
    assert r.stdout.splitlines() == [f"wrote the site ({len(written)} files): open {(out / 'index.html').resolve()}"]
    assert [line.split()[0] for line in r.stderr.splitlines()] == ["assembling", "building", "copying"], r.stderr


def test_every_theory_page_and_notebook_is_in_the_site():
    index = (ROOT / "docs" / "index.md").read_text()
    for page in (ROOT / "docs" / "theory").glob("*.md"):
        assert f"theory/{page.stem}" in index, page.name
    for nb in (ROOT / "notebooks").glob("*.ipynb"):
        assert f"notebooks/{nb.stem}" in index, nb.name


# -- where the site goes: a third campaign's findings (docs/build.py wrote through links under
# DIR and took any .buildinfo for a site of its own) --------------------------------------------
def _build_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_build", ROOT / "docs" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


BUILD = _build_script()


def _sphinx(monkeypatch, pages, status=0, then=None):
    """Sphinx replaced by one that writes ``pages`` (name -> text) into its output folder."""
    calls = []

    def build_main(argv):
        calls.append(argv)
        site = Path(argv[-1])
        for name, text in pages.items():
            (site / name).parent.mkdir(parents=True, exist_ok=True)
            (site / name).write_text(text)
        if then:
            then()
        return status
    monkeypatch.setattr("sphinx.cmd.build.build_main", build_main)
    return calls


def _not_built(monkeypatch):
    def build_main(argv):
        raise AssertionError("the build ran before the refusal")
    monkeypatch.setattr("sphinx.cmd.build.build_main", build_main)


SITE = {"index.html": "index 1", "_static/pygments.css": "css 1", "_static/basic.css": "basic 1",
        "old/page.html": "old page", ".buildinfo": "# Sphinx build info version 1\n"}


def _built(tmp_path, monkeypatch):
    out = tmp_path / "html"
    _sphinx(monkeypatch, SITE)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 0
    return out


def _tree(out):
    return {p.relative_to(out).as_posix(): p.read_text() for p in sorted(out.rglob("*")) if p.is_file()}


def test_a_site_of_ours_is_rebuilt_in_place_by_its_manifest(tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    manifest = json.loads((out / BUILD.MANIFEST).read_text())
    assert sorted(manifest["files"]) == sorted(SITE)
    _sphinx(monkeypatch, {"index.html": "index 2", "_static/pygments.css": "css 2", ".buildinfo": "info 2"})
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 0  # no --force: the folder is ours
    files = _tree(out)
    assert files.pop(BUILD.MANIFEST) and files == {"index.html": "index 2", "_static/pygments.css": "css 2",
                                                   ".buildinfo": "info 2"}  # the old site's other files removed
    assert not (out / "old").exists() and sorted(json.loads((out / BUILD.MANIFEST).read_text())["files"]) == \
        [".buildinfo", "_static/pygments.css", "index.html"]


def test_a_buildinfo_does_not_make_a_folder_ours(tmp_path, monkeypatch, capsys):
    out = tmp_path / "html"
    out.mkdir()
    (out / ".buildinfo").write_text("# Sphinx build info version 1\nconfig: 0123\n")
    (out / "index.html").write_text("<html>my own project's site</html>")
    _not_built(monkeypatch)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--out" in err and "--force" in err and len(err.splitlines()) == 1, err
    assert (out / "index.html").read_text() == "<html>my own project's site</html>"


@pytest.mark.parametrize("change", ["edited", "added"])
def test_a_site_with_a_file_of_the_user_needs_force_and_keeps_it(change, tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    mine = out / ("old/page.html" if change == "edited" else "_static/notes.txt")
    mine.write_text("the user's")
    _not_built(monkeypatch)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2
    assert "--force" in capsys.readouterr().err
    _sphinx(monkeypatch, {"index.html": "index 2"})
    assert BUILD.main(["--out", str(out), "--no-execute", "--force"]) == 0
    assert mine.read_text() == "the user's" and (out / "index.html").read_text() == "index 2"
    assert not (out / "_static" / "basic.css").exists()  # the old site's own files go, unchanged ones only
    _not_built(monkeypatch)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2  # the user's file is not the site's


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("where", ["_static/pygments.css", "_static/basic.css", "old/deeper/x.css", "_images"])
def test_a_link_anywhere_under_the_folder_is_refused_before_the_build(where, force, tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    victim = tmp_path / ("victim" if where == "_images" else "victim.css")
    if where == "_images":
        victim.mkdir()
    else:
        victim.write_text("victim")
    link = out / where
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.exists():
        link.unlink()
    link.symlink_to(victim)
    _not_built(monkeypatch)
    capsys.readouterr()  # the first build's progress lines
    assert BUILD.main(["--out", str(out), "--no-execute", *(["--force"] if force else [])]) == 2
    err = capsys.readouterr().err.strip()
    assert f"holds a symbolic link '{where}'" in err and len(err.splitlines()) == 1, err
    assert (list(victim.iterdir()) == [] if victim.is_dir() else victim.read_text() == "victim")


def test_a_link_planted_during_the_build_is_not_written_through(tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    victim = tmp_path / "victim.css"
    victim.write_text("victim")

    def plant():
        (out / "_static" / "pygments.css").unlink()
        (out / "_static" / "pygments.css").symlink_to(victim)
    _sphinx(monkeypatch, SITE, then=plant)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2
    assert "refusing to write through it" in capsys.readouterr().err and victim.read_text() == "victim"


def test_a_failed_build_leaves_the_folder_as_it_was(tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    before = _tree(out)
    _sphinx(monkeypatch, {"index.html": "broken"}, status=1)
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 1
    assert _tree(out) == before and "left as it was" in capsys.readouterr().err


def test_a_manifest_names_nothing_outside_the_folder(tmp_path, monkeypatch):
    out = tmp_path / "site" / "html"
    out.mkdir(parents=True)
    victim = tmp_path / "site" / "victim.txt"
    victim.write_text("victim")
    digest = hashlib.sha256(b"victim").hexdigest()
    (out / BUILD.MANIFEST).write_text(json.dumps({"format": BUILD.FORMAT, "files": {
        "index.html": ["0" * 64], "../victim.txt": [digest], str(victim): [digest], "./../victim.txt": [digest]}}))
    _sphinx(monkeypatch, {"index.html": "index"})
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 0  # ours: the manifest alone is there
    assert victim.read_text() == "victim"


def test_a_missing_executed_folder_leaves_no_out_folder(tmp_path, capsys):
    """--executed was checked after --out's check had created DIR: a refusal left it behind."""
    out = tmp_path / "new"
    assert BUILD.main(["--executed", str(tmp_path / "nonexistent"), "--out", str(out)]) == 2
    assert capsys.readouterr().err.startswith("error: --executed") and not out.exists()


# -- what the build says and what it needs (issue 24) ----------------------------------------------
def test_the_build_says_each_stage_and_ends_with_the_page_to_open(tmp_path, monkeypatch, capsys):
    out = _built(tmp_path, monkeypatch)
    captured = capsys.readouterr()
    stages = captured.err.splitlines()
    assert [s.split()[0] for s in stages] == ["assembling", "building", "copying"], stages
    assert "without outputs" in stages[1] and str(out) in stages[2]
    assert captured.out.splitlines() == [f"wrote the site (5 files): open {(out / 'index.html').resolve()}"]


def test_the_site_serves_its_own_mathjax(tmp_path, monkeypatch):
    """The assembled sources hold MathJax itself, file for file as Debian ships it."""
    seen = {}

    def build_main(argv):
        src = Path(argv[-2])
        seen.update({p.relative_to(src / "_static" / "mathjax").as_posix(): p.read_bytes()
                     for p in (src / "_static" / "mathjax").rglob("*") if p.is_file()})
        return 1  # nothing to install: the sources were the point
    monkeypatch.setattr("sphinx.cmd.build.build_main", build_main)
    assert BUILD.main(["--out", str(tmp_path / "html"), "--no-execute"]) == 1
    assert seen["MathJax.js"] == (BUILD.MATHJAX / "MathJax.js").read_bytes()
    assert seen["config/TeX-AMS_CHTML.js"] == (BUILD.MATHJAX / "config" / "TeX-AMS_CHTML.js").read_bytes()
    fonts = {n for n in seen if n.startswith("fonts/HTML-CSS/TeX/woff/")}
    assert fonts == {f"fonts/HTML-CSS/TeX/woff/{p.name}" for p in (BUILD.MATHJAX / "fonts/HTML-CSS/TeX/woff").iterdir()}
    assert "MathJax_Main-Regular.woff" in {n.rsplit("/", 1)[-1] for n in fonts}


def test_without_libjs_mathjax_the_build_stops_in_one_line(tmp_path, monkeypatch, capsys):
    """Never a site whose formulas need a CDN: the build refuses before any work, naming the package."""
    monkeypatch.setattr(BUILD, "MATHJAX", tmp_path / "no-mathjax")
    _not_built(monkeypatch)
    out = tmp_path / "html"
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "apt-get install libjs-mathjax" in err, err
    assert err.startswith("error: MathJax 2 is not installed") and not out.exists()


def test_a_mathjax_file_that_cannot_be_copied_is_one_line(tmp_path, monkeypatch, capsys):
    """A broken MathJax installation (a dangling link among its files) stops the build in one
    line, not a traceback, before Sphinx runs; --out is left as it was."""
    fake = tmp_path / "mathjax"
    for part in BUILD.MATHJAX_PARTS:
        copy = shutil.copytree if (BUILD.MATHJAX / part).is_dir() else shutil.copyfile
        (fake / part).parent.mkdir(parents=True, exist_ok=True)
        copy(BUILD.MATHJAX / part, fake / part)
    (fake / "extensions" / "gone.js").symlink_to(tmp_path / "nowhere.js")
    monkeypatch.setattr(BUILD, "MATHJAX", fake)
    _not_built(monkeypatch)
    out = tmp_path / "html"
    out.mkdir()
    assert BUILD.main(["--out", str(out), "--no-execute"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("assembling") and len(err) == 2, err
    assert err[1].startswith("error: assembling the sources:") and "gone.js" in err[1], err
    assert list(out.iterdir()) == []
