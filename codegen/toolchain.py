"""The host C compiler and the one way this package builds a shared library next to an
evaluator: once per digest of what went into it, to a temporary name renamed into place (a
concurrent load never sees a half-written file, a failed build leaves the previous one), and
never through a symbolic link.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from fundamental.errors import ParameterError

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
# Flattened scalar code (shape sx) is straight-line: gcc -O1 runs it as fast as -O2 and compiles
# it three times faster (Allegro posture evaluator 18.7 / 18.1 us, 6.4 / 18.3 s; TALOS 127 /
# 127 us, 50 / 72 s). Kernel calls (shape mx) loop, and need -O2 (TALOS 609 / 335 us). The
# loop kernels of fixed sizes (shape kernel) are vectorized at -O3 (gcc's -O2 vectorizes only
# loops without a remainder): benchmarks/evaluate.py.
OPT = {"sx": "-O1", "mx": "-O2", "kernel": "-O3"}


def cflags(shape: str) -> list:
    """The compiler flags of an evaluator of this code shape."""
    return [OPT.get(shape, "-O2") if f == "-O2" else f for f in CFLAGS]


def compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on the PATH."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise ParameterError("no C compiler found (set CC)")
    return cc


def build_once(lib: Path, command, source: str | None = None) -> str | None:
    """Build ``lib`` unless it exists: ``command(tmp)`` is the compiler's argument list writing
    ``tmp`` (reading ``source`` on its standard input if given, so that no source file is
    written). Returns None when built (or there already), else the compiler's error output."""
    if lib.is_symlink():
        raise ParameterError(f"{lib} is a symbolic link; refusing to load it")
    if lib.exists():
        return None
    fd, tmp = tempfile.mkstemp(prefix=f".{lib.stem}-", suffix=lib.suffix or ".so", dir=lib.parent)
    os.close(fd)
    try:
        r = subprocess.run(command(tmp), input=source, capture_output=True, text=True)
        if r.returncode:
            return r.stderr or f"the compiler exited with {r.returncode}"
        os.replace(tmp, lib)
        return None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
