"""Files written where the user asked: atomically (a temporary file beside the target, then one
rename), never through a symbolic link, never over a folder; folders made inside the one the
user gave are never links either."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import FundamentalError


def _checked(path) -> Path:
    p = Path(path)
    if p.is_symlink():
        raise FundamentalError(f"{p}: is a symbolic link; refusing to write through it")
    if p.is_dir():
        raise FundamentalError(f"{p}: is a folder; give a file path")
    return p


def write(path, data, what: str = "") -> Path:
    """Write ``data`` (text, bytes, or a callable that writes to a given path) to ``path``.

    Raises:
        FundamentalError: the target is a link or a folder, or the write failed (the target is
            then untouched).
    """
    p = _checked(path)
    tmp = p.with_name(f".{p.name}.tmp")
    try:
        if callable(data):
            data(tmp)
        elif isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data)
        os.replace(tmp, p)
    except OSError as e:
        raise FundamentalError(f"writing {what or p.name} to {p}: {e.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)
    return p


def folder(path) -> Path:
    """``path`` as a folder to write into, made (with its parents) if missing.

    Raises:
        FundamentalError: ``path`` is a symbolic link (what is written there would land elsewhere).
    """
    p = Path(path)
    if p.is_symlink():
        raise FundamentalError(f"{p}: is a symbolic link; refusing to write through it")
    p.mkdir(parents=True, exist_ok=True)
    return p
