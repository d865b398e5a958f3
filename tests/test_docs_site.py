"""The documentation site builds with warnings as errors (docs/build.py): the theory pages, the
getting-started page, the API reference from the docstrings, and the notebooks. Here without
running the notebooks (tests/test_notebooks.py runs them); `.ci/run` builds the site with them
executed."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, str(ROOT / "docs" / "build.py"), "--no-execute", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    pages = {p.relative_to(out).as_posix() for p in out.rglob("*.html")}
    assert {"index.html", "getting-started.html", "api.html", "theory/fge.html", "theory/gerome.html",
            "notebooks/01_symbolic_core.html"} <= pages
    api = (out / "api.html").read_text()
    for name in ("canonical_form", "ExplicitForm", "RationalField", "name_repeats", "Grasp", "optimize"):
        assert name in api, name


def test_every_theory_page_and_notebook_is_in_the_site():
    index = (ROOT / "docs" / "index.md").read_text()
    for page in (ROOT / "docs" / "theory").glob("*.md"):
        assert f"theory/{page.stem}" in index, page.name
    for nb in (ROOT / "notebooks").glob("*.ipynb"):
        assert f"notebooks/{nb.stem}" in index, nb.name
