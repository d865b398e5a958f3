"""Every command and snippet of the docs runs as written: each fenced shell block (```, ```sh,
```bash, ```console) and Python block of README.md and docs/**/*.md, as a reader pasting it would.

* A shell block runs through bash with ``set -e`` in a fresh copy of the checkout (its tracked
  files: the docs' commands are run from the repository's root), with ``fundamental``,
  ``python -m fundamental`` and ``python`` resolving to the tree under test. In a ```console
  block the lines after ``$ `` are the commands, the others their output.
* The Python blocks of one file run in order, in one namespace, in one process, in an empty
  temporary folder; a traceback names the Markdown file and its line.
* ``pip install ...`` is not run (CI's own install proves it): a line ``pip install X && cmd``
  runs ``cmd``, and a block of installs alone is listed as skipped.
* A block may be left out only with a reason written just before its fence:
  ``<!-- snippet: skip (why) -->`` (never run; a reason beginning "synopsis" has every line
  parsed by the command's own parser instead, so a flag that is gone or an argument now required
  fails here), or ``<!-- snippet: slow (why) -->``: run in the slow tier (``pytest -m slow``).
  A file's Python blocks run in the slow tier if one of them is marked slow.
  ``test_the_blocks_left_out_and_why`` lists them all.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SHELLS = {"", "sh", "bash", "shell", "console"}
MARK = re.compile(r"<!--\s*snippet:\s*(?P<kind>skip|slow)\s*\((?P<why>[^()]*(?:\([^()]*\)[^()]*)*)\)\s*-->")
INSTALLS = "installs: CI's own install proves it"
INSTALL = re.compile(r"^\s*(python3? -m )?pip install\b")


@dataclass(frozen=True)
class Block:
    """One fenced block: where it is, its kind (shell or python), its text and its marker."""

    path: str
    line: int  # of the fence, 1-based
    kind: str
    code: str
    lang: str = ""
    mark: str | None = None  # "skip" or "slow"
    why: str = ""

    def __str__(self):
        return f"{self.path}:{self.line}"


def _tokens(path: Path):
    return MarkdownIt("commonmark").enable("table").parse(path.read_text())


def _marker(previous, token):
    """The snippet marker just before ``token`` (the comment on the line above its fence), or None."""
    if previous is None or previous.type != "html_block" or previous.map[1] != token.map[0]:
        return None
    return MARK.fullmatch(previous.content.strip())


def _name(path: Path) -> str:
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else path.name


def blocks(path: Path) -> list[Block]:
    """Every shell and Python block of ``path``, in order, with its marker."""
    found, previous = [], None
    for token in _tokens(path):
        if token.type == "fence":
            lang = (token.info.split() or [""])[0]
            kind = "python" if lang in ("python", "py") else "shell" if lang in SHELLS else None
            mark = _marker(previous, token)
            if kind:
                found.append(Block(_name(path), token.map[0] + 1, kind, token.content, lang,
                                   mark and mark["kind"], mark["why"].strip() if mark else ""))
        if token.level == 0 or token.type in ("fence", "html_block"):
            previous = token
    return found


ALL = [b for path in SOURCES for b in blocks(path)]


def _lines(block: Block) -> list[str]:
    """The shell lines a reader types: continuations joined, a console block's prompts taken."""
    lines = block.code.replace("\\\n", " ").splitlines()
    if block.lang == "console":
        lines = [line[2:] for line in lines if line.startswith("$ ")]
    return [line for line in lines if line.strip() and not line.strip().startswith("#")]


def commands(block: Block) -> list[str]:
    """What of ``block`` runs: its lines with the installs dropped (``pip install X && cmd`` keeps ``cmd``)."""
    kept = []
    for line in _lines(block):
        parts = line.split("&&")
        while parts and INSTALL.match(parts[0]):
            parts.pop(0)
        if parts and parts[0].strip():
            kept.append("&&".join(parts).strip())
    return kept


def installs(block: Block) -> bool:
    return any(INSTALL.match(part) for line in _lines(block) for part in line.split("&&"))


def _tier(b: Block, slow: bool):
    return pytest.param(b, id=str(b), marks=[pytest.mark.slow] if slow else [])


SHELL_RUNS = [_tier(b, b.mark == "slow") for b in ALL if b.kind == "shell" and b.mark != "skip" and commands(b)]
PYTHON_FILES = sorted({b.path for b in ALL if b.kind == "python"})
PYTHON_RUNS = [pytest.param(p, id=p, marks=[pytest.mark.slow] if any(
    b.mark == "slow" for b in ALL if b.path == p and b.kind == "python") else []) for p in PYTHON_FILES]


def _environment(tmp_path: Path) -> dict:
    """The reader's shell: ``fundamental`` and ``python`` are this interpreter on the tree under test."""
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    for name, run in (("fundamental", f'"{sys.executable}" -m fundamental'), ("python", f'"{sys.executable}"'),
                      ("python3", f'"{sys.executable}"')):
        (bin_ / name).write_text(f'#!/bin/sh\nexec {run} "$@"\n')
        (bin_ / name).chmod(0o755)
    return {**os.environ, "PATH": f"{bin_}{os.pathsep}{os.environ['PATH']}", "MPLBACKEND": "Agg",
            "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def _checkout(folder: Path) -> Path:
    """A copy of the repository's tracked files: where a reader who cloned it types the commands."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, listed.decode().split("\0")):
        if (ROOT / name).is_file():  # a file deleted in the work tree is not part of it
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, folder / name)
    return folder


def _failed(what: str, r: subprocess.CompletedProcess) -> str:
    return f"{what} exited {r.returncode}\n--- stdout (end)\n{r.stdout[-4000:]}\n--- stderr (end)\n{r.stderr[-4000:]}"


def test_the_docs_have_blocks_of_each_kind():
    """The extraction sees the docs: the README's and getting started's commands and snippets."""
    kinds = {(b.path, b.kind) for b in ALL}
    assert {("README.md", "shell"), ("README.md", "python"), ("docs/getting-started.md", "shell"),
            ("docs/getting-started.md", "python")} <= kinds, kinds
    assert len([b for b in ALL if b.path == "README.md" and b.kind == "python"]) >= 7
    empty = [str(b) for b in ALL if not b.mark and not (commands(b) if b.kind == "shell" else b.code.strip())
             and not (b.kind == "shell" and installs(b))]
    assert not empty, f"blocks with nothing to run: {empty}"


@pytest.mark.parametrize("block", SHELL_RUNS)
def test_shell_block_runs(block: Block, tmp_path):
    work = _checkout(tmp_path / "checkout")
    script = "set -e\n" + "\n".join(commands(block)) + "\n"
    r = subprocess.run(["bash", "-c", script], cwd=work, env=_environment(tmp_path), capture_output=True,
                       text=True, timeout=1500 if block.mark == "slow" else 600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, _failed(f"{block}:\n{script}", r)


DRIVER = """
import json, sys
namespace = {"__name__": "__main__"}
for b in json.load(open(sys.argv[1])):
    # padded so that a traceback gives the line of the Markdown file; the docs' own code, not user input
    exec(compile("\\n" * b["line"] + b["code"], b["path"], "exec"), namespace)
check = sys.argv[2] if len(sys.argv) > 2 else ""
if check:
    exec(compile(check, "the check after the blocks", "exec"), namespace)
"""

#: what the README's last snippets claim, checked in their namespace: 100 instances, all status 0
AFTERWARDS = {"README.md": "assert ev.batch(stacked).status.tolist() == [0] * 100, ev.batch(stacked).status"}


@pytest.mark.parametrize("path", PYTHON_RUNS)
def test_python_blocks_run_in_one_namespace(path: str, tmp_path):
    todo = [{"path": b.path, "line": b.line, "code": b.code} for b in ALL
            if b.path == path and b.kind == "python" and b.mark != "skip"]
    (tmp_path / "blocks.json").write_text(json.dumps(todo))
    (tmp_path / "run").mkdir()
    r = subprocess.run([sys.executable, "-c", DRIVER, str(tmp_path / "blocks.json"), AFTERWARDS.get(path, "")],
                       cwd=tmp_path / "run", env=_environment(tmp_path), capture_output=True, text=True,
                       timeout=1500, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, _failed(f"the Python blocks of {path}", r)


# -- what is left out, and the synopses --------------------------------------------------------------
def left_out() -> list[tuple[str, str]]:
    """(block, reason) for every block not run in the default tier."""
    return [(str(b), f"{b.mark}: {b.why}" if b.mark else f"skip: {INSTALLS}") for b in ALL
            if b.mark or b.kind == "shell" and not commands(b) and installs(b)]  # in the order of the files


def test_the_blocks_left_out_and_why(capsys):
    """Each block not run by default has its reason beside it; printed for the record."""
    listed = left_out()
    with capsys.disabled():
        print("\nsnippets left out of the default tier:")
        for block, why in listed:
            print(f"  {block}: {why}")
    assert all(why.split(": ", 1)[1] for _, why in listed), listed
    assert any(INSTALLS in why for _, why in listed)  # the install blocks are seen as such


def stray_markers(path: Path) -> list[str]:
    """The comments that mention a snippet but are no marker of the block below them."""
    bad, tokens = [], _tokens(path)
    for token, following in itertools.zip_longest(tokens, tokens[1:]):
        if token.type == "html_block" and "snippet" in token.content:
            if not MARK.fullmatch(token.content.strip()) or following is None or following.type != "fence" \
                    or following.map[0] != token.map[1]:
                bad.append(f"{_name(path)}:{token.map[0] + 1}: {token.content.strip()}")
    return bad


def test_every_marker_stands_right_before_a_block():
    """A marker with a typo, or a blank line between it and its fence, would run the block
    (or leave it out) unseen: each is refused here."""
    bad = [line for path in SOURCES for line in stray_markers(path)]
    assert not bad, bad


CRAFTED = """# A page

<!-- snippet: skip (a reason (with parentheses)) -->
```sh
never run
```

<!-- snippet: slow (a minute) -->
```bash
pip install . && fundamental example precision-grasp
pip install '.[test]'
make -C gen \\
    check
```

<!-- snippet: skp (a typo) -->
```
echo typo
```

<!-- snippet: skip (a blank line below) -->

```console
$ echo one
one
$ pip install x
```

```python
x = 1
```

```text
not a snippet
```
"""


def test_the_extraction_on_a_page_made_for_it(tmp_path):
    """The reading of markers, prompts, continuations and installs, on a page whose answer is known."""
    page = tmp_path / "page.md"
    page.write_text(CRAFTED)
    found = blocks(page)
    assert [(b.line, b.kind, b.lang, b.mark, b.why) for b in found] == [
        (4, "shell", "sh", "skip", "a reason (with parentheses)"), (9, "shell", "bash", "slow", "a minute"),
        (17, "shell", "", None, ""), (23, "shell", "console", None, ""), (29, "python", "python", None, "")]
    assert commands(found[1]) == ["fundamental example precision-grasp", "make -C gen      check"]
    assert installs(found[1]) and not installs(found[2]) and commands(found[3]) == ["echo one"]
    assert stray_markers(page) == ["page.md:16: <!-- snippet: skp (a typo) -->",
                                   "page.md:21: <!-- snippet: skip (a blank line below) -->"]


def test_no_indented_code_block():
    """Code is fenced, so that this test sees it: an indented block would hold commands never run."""
    indented = [f"{p.relative_to(ROOT)}:{t.map[0] + 1}" for p in SOURCES for t in _tokens(p) if t.type == "code_block"]
    assert not indented, indented


PLACEHOLDERS = {"EXAMPLE": "precision-grasp", "DIR": "out", "FILE": "out.tex", "N": "2", "NAME": "half_sitting",
                "MU": "0.5", "K": "4"}


def _synopsis_lines(block: Block) -> list[str]:
    """A synopsis's commands: a line that starts with spaces continues the one above; ', ' parts."""
    joined = []
    for line in block.code.splitlines():
        line = line.split("  #", 1)[0].rstrip()
        if line.startswith(" ") and joined:
            joined[-1] += " " + line.strip()
        elif line.strip():
            joined.append(line.strip())
    return [part for line in joined for part in line.split(", ")]


def _expansions(line: str) -> list[tuple[list[str], list[str]]]:
    """(argv, optional flags) for each choice of the alternatives a|b in ``line``'s words: the
    bracketed parts are optional (their flags listed), CAPITALS are placeholders."""
    optional = re.findall(r"\[([^\]]*)\]", line)
    words = shlex.split(re.sub(r"\[[^\]]*\]", " ", line))
    choices = [w.split("|") if "|" in w and not w.startswith("-") and "=" not in w else [w] for w in words]
    flags = [g.split()[0] for g in optional if g.startswith("--")]
    return [([PLACEHOLDERS.get(w, w) for w in argv[1:]], flags) for argv in itertools.product(*choices)]


SYNOPSES = [b for b in ALL if b.mark == "skip" and b.why.startswith("synopsis")]


@pytest.mark.parametrize("block", [pytest.param(b, id=str(b)) for b in SYNOPSES])
def test_a_synopsis_parses(block: Block):
    """Each command a synopsis shows, with each choice of its alternatives, is accepted by the
    command line's own parser, and each optional flag it shows is one that command has."""
    from fundamental.cli import parser

    top, wrong = parser(), []
    for line in _synopsis_lines(block):
        assert line.startswith("fundamental "), line
        for argv, flags in _expansions(line):
            try:
                top.parse_args(argv)
            except SystemExit:
                wrong.append(f"{' '.join(argv)}: refused by the parser")
                continue
            command = top._subparsers._group_actions[0].choices[argv[0]]
            wrong += [f"{' '.join(argv)}: no flag {f}" for f in flags if f not in command._option_string_actions]
    assert not wrong, wrong
