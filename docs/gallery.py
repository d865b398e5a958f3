"""The gallery: every figure the toolkit's commands write, drawn when the site is built.

``COMMANDS`` lists each figure-writing command on its built-in example, DIR standing for a
folder and FILE for a file; tests/test_figures_review.py runs the same list through the figure
review, so a command added here is reviewed, and a figure command missing here fails there.

A Sphinx extension (docs/conf.py adds it): ``draw``, on the ``builder-inited`` event, runs
the commands in the build's source folder (docs/build.py assembles it in a temporary folder),
their figures into ``_gallery/``, and writes ``_gallery/figures.md``, which docs/gallery.md
includes: one figure per file, captioned with the command that made it. A command that fails
fails the build.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

#: (section, command): every command that writes figures, on its built-in example; the sweeps
#: run serially (no Dask cluster during a build), each of the three figures a sweep draws once
COMMANDS = (
    ("Grasp examples", "example precision-grasp --out DIR"),
    ("Grasp examples", "example power-grasp --out DIR"),
    ("Grasp examples", "example allegro-sphere --out DIR"),
    ("Grasp examples", "example paradigmatic-hand --out DIR"),
    ("Grasp synthesis", "grasp-plan allegro cylinder --samples 3 --out DIR"),
    ("Tasks and designs", "taxonomy precision-grasp --plot FILE"),
    ("Tasks and designs", "design --plot FILE"),
    ("Humanoids", "humanoid push --out DIR"),
    ("Humanoids", "humanoid slope --out DIR"),
    ("Humanoids", "humanoid controllability --out DIR"),
    ("The equilibrium manifold", "manifold precision-grasp path --out DIR"),
    ("The equilibrium manifold", "manifold precision-grasp regulation --out DIR"),
    ("The equilibrium manifold", "manifold precision-grasp plan --out DIR"),
    ("Sweeps", "sweep allegro-compliance --grid k_c=200:2000:3 --grid k_q=0.5:2:3 --scheduler serial --out DIR"),
    ("Sweeps", "sweep talos-push --grid mu=0.1:0.8:4 --scheduler serial --out DIR"),
    ("Sweeps", "sweep precision-tasks --random n_s=0.6:4.4 --samples 12 --scheduler serial --out DIR"),
)
#: the figures' suffix: what a command writes that the gallery shows
FIGURE = ".png"
#: where the figures and their page go, in the build's source folder
FOLDER = "_gallery"


def slug(command: str) -> str:
    """A folder name for a command: its words up to the first flag, joined by '-'."""
    words = []
    for word in command.split():
        if word.startswith("--"):
            break
        words.append(re.sub(r"[^A-Za-z0-9_.-]", "-", word))
    return "-".join(words)


def argv(command: str, target: Path) -> list:
    """The command's arguments with DIR or FILE replaced by ``target`` (FILE: ``target`` with
    the figure's suffix)."""
    out = []
    for word in command.split():
        out.append(str(target) if word == "DIR" else str(target.with_suffix(FIGURE)) if word == "FILE" else word)
    return out


def run(command: str, target: Path) -> list:
    """Run one command of ``COMMANDS`` in this process into ``target``; returns the figures it
    wrote (sorted paths). Raises RuntimeError with its last output when it fails."""
    from fundamental.cli import main

    said = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(said):
        code = main(argv(command, target))
    if code != 0:
        raise RuntimeError(f"the gallery's command `fundamental {command}` failed ({code}): {said.getvalue()[-2000:]}")
    made = sorted(target.rglob(f"*{FIGURE}")) if target.is_dir() else []
    return made or [p for p in [target.with_suffix(FIGURE)] if p.is_file()]


def page(entries) -> str:
    """The gallery's figures as Markdown: a section per group, a figure per file, captioned with
    the command. ``entries``: (section, command, [(path relative to the source folder, name)])."""
    lines, section = [], None
    for group, command, images in entries:
        if group != section:
            lines += [f"## {group}", ""]
            section = group
        for rel, name in images:
            what = "FILE" if "FILE" in command.split() else f"`{name}`"
            lines += [f"```{{figure}} {rel}", f":alt: {name}, written by fundamental {command}", ":width: 100%", "",
                      f"`fundamental {command}` writes {what}", "```", ""]
    return "\n".join(lines)


def draw(app) -> None:
    """Sphinx's ``builder-inited``: run every command into ``_gallery/`` of the source folder
    and write its page there (through the toolkit's one writer)."""
    from fundamental import files

    src = Path(app.srcdir)
    root = src / FOLDER
    if root.exists():  # a build in the source tree itself: a second one would mix two runs' figures
        raise RuntimeError(f"{root} exists: the gallery is drawn into a new folder; remove it, or build with "
                           "docs/build.py (a fresh temporary folder each time)")
    files.folder(root, FOLDER)
    entries = []
    for n, (group, command) in enumerate(COMMANDS, 1):
        target = root / f"{n:02d}-{slug(command)}"
        made = run(command, target)
        if not made:
            raise RuntimeError(f"the gallery's command `fundamental {command}` wrote no figure")
        entries.append((group, command, [(p.relative_to(src).as_posix(), p.name) for p in made]))
    files.write(root / "figures.md", page(entries), "the gallery's page")


def setup(app) -> dict:
    """The extension: ``draw`` when the builder starts."""
    app.connect("builder-inited", draw)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
