"""The command line's contract, for every subcommand and every flag, read from the argparse tree
(a flag added tomorrow is covered the day it lands): a hostile value is refused with exit 2, one
line on stderr and no traceback, before any work (within a time bound), and nothing is written.

Numeric flags are fed values no documented range admits (NaN, infinities, 1e308, a 20-digit
integer, text, a complex number, nothing); free-text flags values no flag admits; path flags a
symbolic link, a device, a FIFO, a non-empty folder, a file where a folder is expected, a folder
that cannot be made. Exemptions are in ALLOWED, each with its reason.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from fundamental.cli import parser

#: a valid command line per subcommand: the flag under test is appended to it
BASE = {
    "derive": ["derive", "grasp"],
    "compare": ["compare", "grasp", "--random", "1"],
    "codegen": ["codegen", "grasp", "--levels", "rigid", "--no-preload", "--sizes", "n_c=2,n_q=2", "--out", "gen"],
    "example": ["example", "precision-grasp"],
    "tasks": ["tasks", "precision-grasp"],
    "taxonomy": ["taxonomy", "precision-grasp"],
    "design": ["design"],
    "humanoid": ["humanoid", "stance"],
    "quality": ["quality", "precision-grasp"],
    "manifold": ["manifold", "precision-grasp", "equilibrium"],
    "sweep": ["sweep", "precision-tasks", "--scheduler", "serial"],
    "grasp-plan": ["grasp-plan", "allegro", "sphere", "--samples", "1"],
}
#: the positionals, in BASE's order, that the flag test replaces
POSITIONAL_AT = {"model": 1, "name": 1, "example": 1, "problem": 1, "action": 2, "hand": 1, "object": 2}
PATH_FLAGS = {"--out", "--latex", "--markdown", "--plot", "--evaluator"}
NUMERIC_HOSTILE = ["nan", "inf", "-inf", "1e308", "99999999999999999999", "-99999999999999999999", "abc", "", "1+2j"]
TEXT_HOSTILE = ["", ",", "nan", "x" * 300, "1e999"]
PATH_HOSTILE = ["link", "device", "fifo", "full", "file", "unmakeable"]
#: (subcommand, flag, value): why the value is accepted there
ALLOWED = {
    ("codegen", "--name", "nan"): "a valid C identifier",
}
TIME_BOUND = 60  # seconds: a refusal comes before any work


def _actions():
    subs = parser()._subparsers._group_actions[0].choices
    for command, p in subs.items():
        for a in p._actions:
            if a.dest != "help" and a.nargs != 0:  # store_true flags take no value
                yield command, a


def _cases():
    for command, a in _actions():
        flag = a.option_strings[0] if a.option_strings else a.dest
        if flag in PATH_FLAGS:
            values = PATH_HOSTILE
        elif getattr(a.type, "kind", None) == "number":
            values = NUMERIC_HOSTILE
        else:
            values = TEXT_HOSTILE
        for v in values:
            if (command, flag, v) not in ALLOWED:
                yield pytest.param(command, flag, v, id=f"{command} {flag} {v[:12]!r}")


def test_every_flag_passes_the_vocabulary_of_checks():
    """A flag takes a choice, or a type from fundamental.cli.common (numbers or checked text)."""
    unchecked = [(c, a.dest) for c, a in _actions() if a.choices is None and getattr(a.type, "kind", None) is None]
    assert not unchecked


def test_every_subcommand_has_a_base_command_line():
    assert set(parser()._subparsers._group_actions[0].choices) == set(BASE)


def _path(kind: str, root: Path) -> str:
    """A hostile path of ``kind`` inside ``root``."""
    if kind == "link":
        (root / "victim").write_text("keep")
        os.symlink(root / "victim", root / "link")
        return str(root / "link")
    if kind == "device":
        return os.devnull
    if kind == "fifo":
        os.mkfifo(root / "fifo")
        return str(root / "fifo")
    if kind == "full":
        (root / "full").mkdir()
        (root / "full" / "mine.txt").write_text("the user's")
        return str(root / "full")
    if kind == "file":
        (root / "file").write_text("the user's")
        return str(root / "file")
    return "/proc/fundamental-contract/out"  # a folder that cannot be made


def _snapshot(root: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            st = os.lstat(p)
            out[str(p.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns)
    return out


def _argv(command: str, flag: str, value: str) -> list:
    argv = list(BASE[command])
    if not flag.startswith("-"):
        argv[POSITIONAL_AT[flag]] = value
        return argv
    if flag in argv:  # a flag of the base line: its value is replaced
        argv[argv.index(flag) + 1] = value
        return argv
    return [*argv, f"{flag}={value}"]  # '=' keeps a value that starts with '-' a value


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout


@pytest.mark.parametrize("command, flag, value", list(_cases()))
def test_hostile_value_is_refused(command, flag, value, tmp_path, monkeypatch, capsys):
    from fundamental.cli import main

    monkeypatch.chdir(tmp_path)
    if flag in PATH_FLAGS:
        value = _path(value, tmp_path)
    before = _snapshot(tmp_path)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(TIME_BOUND)
    try:
        code = main(_argv(command, flag, value))
    except _Timeout:
        pytest.fail(f"no answer within {TIME_BOUND} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    err = capsys.readouterr().err
    assert code == 2, f"exit {code}; stderr {err[-300:]!r}"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in err, err[-500:]
    assert _snapshot(tmp_path) == before, "the refusal wrote or changed files"
    if flag in PATH_FLAGS and (tmp_path / "victim").exists():
        assert (tmp_path / "victim").read_text() == "keep"
