"""The one writer: every file the toolkit writes (reports, LaTeX, figures, sweeps, the docs site)
goes through ``write``, every folder through ``folder``, and every target the user names is
checked by ``target`` / ``out_folder`` before any work.

The rules, the same everywhere:

* a temporary file is created exclusively (``O_CREAT | O_EXCL``, a random name) in the target's
  own folder, written, flushed to disk, and renamed over the target in one atomic step: a reader
  sees the old file or the new one, never half of it, and an interrupted run leaves the target
  as it was;
* nothing is opened through a symbolic link: the target and its folder must not be links;
* a target must be absent or a regular file, never a link, a device, a FIFO, a socket or a
  folder (renaming over ``/dev/null`` as root would replace the system's null device);
* one ``force`` rule: an existing file, or a non-empty folder, is written over only with
  ``force``; a folder is never emptied (the toolkit replaces only the files it writes).
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from .checks import kind_of, path_text
from .errors import FundamentalError


def _read_umask() -> int:
    mask = os.umask(0)  # the only way to read it is to set it: done once, at import, not per write
    os.umask(mask)
    return mask


#: the process's umask, read at import: reading it per write would set it to 0 for an instant,
#: and a file another thread made then would be world-writable
_UMASK = _read_umask()


def _reason(e: OSError) -> str:
    return (e.strerror or str(e)).lower()


def _refuse_kind(p: Path, name: str, allowed: str):
    """Refuse ``p`` unless it is absent or of the ``allowed`` kind ('a file' or 'a folder')."""
    kind = kind_of(p)
    if kind not in (None, allowed):
        raise FundamentalError(f"{name} {p}: is {kind}; {'give a file path' if allowed == 'a file' else 'give a folder'}"
                               + ("; refusing to write through it" if kind == "a symbolic link" else ""))
    return kind


def _parent(p: Path, name: str) -> Path:
    parent = p.parent
    kind = kind_of(parent) if str(parent) not in ("", ".") else "a folder"
    if kind is None:
        raise FundamentalError(f"{name} {p}: the folder {parent} does not exist")
    if kind != "a folder":
        raise FundamentalError(f"{name} {p}: its folder {parent} is {kind}; give a path in a real folder")
    return parent


def _writable(folder: Path, name: str, p: Path):
    if not os.access(folder, os.W_OK | os.X_OK):
        raise FundamentalError(f"{name} {p}: the folder {folder} is not writable")


def target(path, name: str, force: bool = False) -> Path:
    """``path`` checked as a file to write, before any work.

    Raises:
        FundamentalError: the path is a link, a folder, a device, a FIFO or another non-regular
            file; its folder is missing, a link or not writable; it exists and ``force`` is off.
    """
    p = path_text(path, name)
    existing = _refuse_kind(p, name, "a file")
    _writable(_parent(p, name), name, p)
    if existing and not force:
        raise FundamentalError(f"{name} {p}: the file exists; remove it or pass --force")
    return p


def _only_files_and_folders(p: Path, name: str, subfolders) -> None:
    """Refuse a link, a device, a FIFO or a socket in ``p`` or in any of its ``subfolders`` (names
    relative to ``p``; a missing one is skipped): what the toolkit writes or removes there could
    land elsewhere, or on a device."""
    for sub in (None, *subfolders):
        here = p if sub is None else p / sub
        kind = kind_of(here)
        if sub is not None and kind is None:
            continue
        if kind != "a folder":
            raise FundamentalError(f"{name} {p}: {sub} is {kind}; the toolkit writes only regular files, "
                                   "never through links or devices")
        try:
            with os.scandir(here) as entries:
                odd = sorted(e.name for e in entries if kind_of(Path(e.path)) not in ("a file", "a folder"))
        except OSError as e:
            raise FundamentalError(f"{name} {p}: {sub or '.'}: {_reason(e)}") from None
        if odd:
            shown = odd[0] if sub is None else f"{sub}/{odd[0]}"
            raise FundamentalError(f"{name} {p}: holds {kind_of(here / odd[0])} {shown!r}; the toolkit writes only "
                                   f"regular files, never through links or devices")


def out_folder(path, name: str = "--out", force: bool = False, subfolders=()) -> Path:
    """``path`` checked as a folder to write into, before any work (it is made by ``folder``).

    ``subfolders``: the folders inside ``path`` (relative names) the caller writes into or removes
    files from; each one there is checked like ``path`` itself (a folder, holding no link, device,
    FIFO or socket), so that a forced run refuses before any work, not at its first write.

    Raises:
        FundamentalError: the path is a link or not a folder; it holds something and ``force``
            is off; it or one of ``subfolders`` holds something that is not a regular file or a
            folder; the nearest existing folder on its way is not writable.
    """
    p = path_text(path, name)
    if _refuse_kind(p, name, "a folder"):
        try:
            full = any(os.scandir(p))
        except OSError as e:
            raise FundamentalError(f"{name} {p}: {_reason(e)}") from None
        if full and not force:
            raise FundamentalError(f"{name} {p}: the folder is not empty; choose an empty or new one, or pass --force")
        _only_files_and_folders(p, name, subfolders)
        _writable(p, name, p)
        for sub in subfolders:
            if kind_of(p / sub) is not None:
                _writable(p / sub, name, p / sub)
        return p
    ancestor = next((q for q in p.absolute().parents if kind_of(q) is not None), Path("/"))
    if kind_of(ancestor) != "a folder":
        raise FundamentalError(f"{name} {p}: {ancestor} is {kind_of(ancestor)}, not a folder")
    _writable(ancestor, name, p)
    return p


def folder(path, name: str = "folder") -> Path:
    """``path`` as a folder to write into, made (with its parents) if missing.

    Raises:
        FundamentalError: ``path`` or a folder made on the way is a symbolic link or not a
            folder, or it cannot be made.
    """
    p = path_text(path, name)
    missing = []
    existing = p
    while kind_of(existing) is None and existing != existing.parent:
        missing.append(existing)
        existing = existing.parent
    for q in (existing, *reversed(missing)):
        if q in missing:
            try:
                q.mkdir()
            except FileExistsError:
                pass  # made meanwhile: its kind is checked below
            except OSError as e:
                raise FundamentalError(f"{name} {p}: cannot make {q}: {_reason(e)}") from None
        kind = kind_of(q)
        if kind != "a folder" and (q in missing or q == p or q == existing):
            raise FundamentalError(f"{name} {p}: {q} is {kind}; refusing to write through it")
    if str(p.parent) not in ("", ".") and kind_of(p.parent) != "a folder":
        raise FundamentalError(f"{name} {p}: {p.parent} is {kind_of(p.parent)}; refusing to write through it")
    return p


def write(path, data, what: str = "") -> Path:
    """Write ``data`` (text, bytes, or a callable that writes to a given path) to ``path``,
    atomically, replacing a regular file there.

    The caller has checked the user's target (``target`` / ``out_folder``, with their ``force``
    rule); this refuses, whatever the caller did, a target that is not absent or a regular file
    and a folder that is a link.

    Raises:
        FundamentalError: the target or its folder is of the wrong kind, or the write failed
            (the target is then untouched and no temporary file is left).
    """
    p = path_text(path, what or "file")
    label = what or p.name
    _refuse_kind(p, f"writing {label} to", "a file")
    parent = _parent(p, f"writing {label} to")
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{p.name[:64]}.", suffix=".tmp")
    except OSError as e:
        raise FundamentalError(f"writing {label} to {p}: {_reason(e)}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            if isinstance(data, bytes):
                fh.write(data)
            elif isinstance(data, str):
                fh.write(data.encode())
        if callable(data):
            data(tmp)
        if not stat.S_ISREG(os.lstat(tmp).st_mode):
            raise FundamentalError(f"writing {label} to {p}: the temporary file was replaced meanwhile")
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        _refuse_kind(p, f"writing {label} to", "a file")  # again: the target may have changed meanwhile
        os.replace(tmp, p)
    except OSError as e:
        raise FundamentalError(f"writing {label} to {p}: {_reason(e)}") from None
    finally:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
    return p


def remove(path, what: str = "") -> bool:
    """Remove ``path`` if it is a regular file the caller wrote; never a link, a folder or any
    other kind (those are left alone). Returns whether a file was removed.

    Raises:
        FundamentalError: the file could not be removed.
    """
    p = path_text(path, what or "file")
    if kind_of(p) != "a file":
        return False
    try:
        os.unlink(p)
    except FileNotFoundError:
        return False
    except OSError as e:
        raise FundamentalError(f"removing {what or p.name} {p}: {_reason(e)}") from None
    return True
