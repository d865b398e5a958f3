"""The project carries its own theory pages: every page a docstring, help text, template, notebook
or the README cites exists, and nothing points outside the repository (no MATH.md, no ../shared)."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def tracked_text_files():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    return [ROOT / f for f in files if f.endswith((".py", ".md", ".j2", ".ipynb", ".toml")) and not f.startswith("tests/golden")]


def test_every_cited_theory_page_exists():
    cited = set()
    for f in tracked_text_files():
        cited |= set(re.findall(r"docs/theory/[a-z-]+\.md", f.read_text()))
    assert cited, "no page is cited"
    missing = sorted(c for c in cited if not (ROOT / c).exists())
    assert not missing, missing


def test_nothing_points_outside_the_repository():
    this = Path(__file__).resolve()
    bad = [str(f.relative_to(ROOT)) for f in tracked_text_files()
           if f != this and re.search(r"MATH\.md|\.\./shared", f.read_text())]
    assert not bad, bad
