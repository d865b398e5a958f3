"""A generated folder is a trust boundary: what is written there, and what is believed when it is
read back.

Writing: every file is rendered first and written into a temporary sibling folder; only when all
of them are written are they moved into place (one atomic rename each), the manifest last. The
output folder must not be a symbolic link, nor any file the generator replaces; only the files a
manifest records (and build products) are ever replaced, and a folder holding others is refused
unless forced.

Reading: the manifest is checked for its fields and types (names must be C identifiers, files
plain names inside the folder) and against the SHA-256 of every file it records; a mismatch is
refused with the file named. Editing generated code is not supported: regenerate instead.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

from fundamental.checks import IDENTIFIER, arguments, path_text, reading_file
from fundamental.errors import ParameterError

from .forces import vendored_names

MANIFEST = ".fundamental-codegen.json"
MANIFEST_VERSION = 4  # 3: the host entry points (raw inputs checked in C) and raw_work_size; 4: the
#                       accuracy estimate (code 5, the batch's accuracy argument, the factors' names)
FILE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
LIBRARY = re.compile(r"lib(?P<name>[A-Za-z][A-Za-z0-9_]*)-[0-9a-f]{12}\.so")


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _is_build_product(p: Path) -> bool:
    return p.suffix in (".so", ".o") or p.name in ("build", "test_runner", "mcu") or p.name.startswith(".lib")


def check_out_dir(out_dir, force: bool, writes=()) -> Path:
    """The output folder, refused if it is a symbolic link, not a folder, or (unless ``force``)
    holds files the generator did not write. Forced, the generator writes beside such files,
    never over them: one of ``writes`` (the names it is about to write) that is there and was not
    written by it (not in the folder's manifest) is refused too."""
    if out_dir is None:
        raise ParameterError("out_dir is required: the generator writes only where it is asked to")
    out = path_text(out_dir, "out_dir")
    if out.is_symlink():
        raise ParameterError(f"output directory {out} is a symbolic link; give the real folder")
    if out.exists() and not out.is_dir():
        raise ParameterError(f"output directory {out} exists and is not a directory")
    if out.exists() and force:
        ours = set(recorded_files(out)) | {MANIFEST}
        clash = sorted(n for n in writes if n not in ours and (out / n).exists())
        if clash:
            raise ParameterError(f"output directory {out} holds {clash}, which the generator did not write and would "
                                 f"replace; force writes beside other files, never over them: move them or choose "
                                 f"another directory")
    if out.exists() and not force:
        ours = set(recorded_files(out)) | {MANIFEST}
        # the programs make builds from recorded sources (test_NAME, bench_NAME) are build products too
        foreign = sorted(p.name for p in out.iterdir() if p.name not in ours and not _is_build_product(p)
                         and f"{p.name}.c" not in ours)
        if foreign:
            raise ParameterError(f"output directory {out} holds files the generator did not write: "
                                 f"{foreign[:5]}{' ...' if len(foreign) > 5 else ''}; choose an empty directory "
                                 f"or pass force=True (--force)")
    return out


def recorded_files(out: Path) -> list:
    """The files an existing manifest in ``out`` records (none if there is no readable one)."""
    path = out / MANIFEST
    if not path.is_file() or path.is_symlink():
        return []
    try:
        files = json.loads(path.read_text()).get("files", [])
    except (ValueError, AttributeError, UnicodeDecodeError):
        return []
    return [f for f in files if isinstance(f, str) and FILE_NAME.fullmatch(f)]


def write_atomically(out: Path, rendered: dict, manifest: dict) -> Path:
    """Write ``rendered`` (file name -> text) and the manifest (with every file's hash) into
    ``out``: all into a temporary sibling first, then each moved into place, the manifest last.

    A failure while writing leaves ``out`` as it was. A file in ``out`` that would be replaced
    must not be a symbolic link. Files the folder's previous manifest recorded and this one does
    not (DAQP's sources, when a pyramid stage is regenerated with exact cones) are removed after
    the manifest is in place: left, they would be files the generator did not write.
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    for name in (*rendered, MANIFEST):  # every target checked before anything moves
        target = out / name
        if target.is_symlink():
            raise ParameterError(f"{target} is a symbolic link; the generator does not write through links")
        if target.exists() and not target.is_file():
            raise ParameterError(f"{target} exists and is not a regular file; remove it or choose another folder")
    if out.exists() and not os.access(out, os.W_OK | os.X_OK):
        raise ParameterError(f"output directory {out} is not writable")
    stale = sorted(set(recorded_files(out)) - set(rendered) - {MANIFEST}) if out.exists() else []
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        for name, text in rendered.items():
            (tmp / name).write_text(text)
        manifest = dict(manifest, hashes={name: sha256(tmp / name) for name in rendered})
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        out.mkdir(exist_ok=True)
        for name in (*rendered, MANIFEST):  # the manifest last: it vouches for what is in place
            os.replace(tmp / name, out / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for name in stale:  # a link is removed itself, never followed
        if (out / name).is_symlink() or (out / name).is_file():
            (out / name).unlink()
    return out


@arguments()
def read_manifest(out_dir) -> dict:
    """The manifest of a generated folder, its fields checked (not yet its hashes)."""
    out = Path(out_dir)
    if out.is_symlink():  # the folder trusted is the one named, not another one a link leads to
        raise ParameterError(f"out_dir {out}: is a symbolic link; load the real folder")
    path = out / MANIFEST
    if not path.exists():
        raise ParameterError(f"{out_dir} holds no generated evaluator (no {MANIFEST})")
    if path.is_symlink():
        raise ParameterError(f"{path} is a symbolic link; refusing to trust it")
    reading_file(path, "out_dir: the manifest", max_bytes=1 << 24)  # a FIFO would block the read
    try:
        meta = json.loads(path.read_text())
    except RecursionError:
        raise ParameterError(f"{path} is not a readable manifest (nested too deep); regenerate the evaluator") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ParameterError(f"{path} is not a readable manifest ({e}); regenerate the evaluator") from None
    _check_manifest(meta, path)
    return meta


def _field(meta, key, kind, path):
    if not isinstance(meta, dict) or key not in meta or not isinstance(meta[key], kind) or isinstance(meta[key], bool):
        raise ParameterError(f"{path}: field {key!r} is missing or not a {getattr(kind, '__name__', kind)}; "
                             f"regenerate the evaluator")
    return meta[key]


def _check_manifest(meta, path):
    if _field(meta, "version", int, path) != MANIFEST_VERSION:
        raise ParameterError(f"{path}: manifest version {meta.get('version')} is not {MANIFEST_VERSION}; "
                             f"regenerate the evaluator with this version of fundamental")
    name = _field(meta, "name", str, path)
    if not IDENTIFIER.fullmatch(name):
        raise ParameterError(f"{path}: name {name!r} is not a C identifier; regenerate the evaluator")
    for f in _field(meta, "files", list, path):
        if not isinstance(f, str) or not FILE_NAME.fullmatch(f):
            raise ParameterError(f"{path}: file {f!r} is not a plain file name in the folder; regenerate")
    hashes = _field(meta, "hashes", dict, path)
    if set(hashes) != set(meta["files"]):
        raise ParameterError(f"{path}: the hashes do not cover the files; regenerate the evaluator")
    _field(meta, "work_size", int, path)
    _field(meta, "raw_work_size", int, path)
    _field(meta, "accuracy_rtol", float, path)
    for f in _field(meta, "factors", list, path):
        if not isinstance(f, str):
            raise ParameterError(f"{path}: factor name {f!r} is not text; regenerate the evaluator")
    if "forces" not in meta and f"{meta.get('name')}_forces.h" in meta["files"]:
        raise ParameterError(f"{path}: records {meta.get('name')}_forces.h but no force stage; regenerate the evaluator")
    if "forces" in meta:  # a force stage: its sources are recorded vendored files, its sizes positive
        stage = _field(meta, "forces", dict, path)
        for f in _field(stage, "sources", list, path):
            if f not in meta["files"] or not f.endswith(".c") or f not in vendored_names():
                raise ParameterError(f"{path}: force-stage source {f!r} is not a recorded vendored C file; "
                                     f"regenerate")
        for key in ("n_f", "n_q", "n_w", "rows"):
            if _field(stage, key, int, path) <= 0:
                raise ParameterError(f"{path}: forces {key} must be positive; regenerate the evaluator")
        _field(stage, "R_f", str, path)
        _field(stage, "G_b", str, path)
    for key in ("inputs", "outputs"):
        for item in _field(meta, key, list, path):
            n = _field(item, "name", str, path)
            if not IDENTIFIER.fullmatch(n):
                raise ParameterError(f"{path}: {key[:-1]} name {n!r} is not a C identifier; regenerate")
            for dim in ("rows", "cols"):
                if _field(item, dim, int, path) <= 0:
                    raise ParameterError(f"{path}: {key[:-1]} {n}: {dim} must be positive; regenerate")
            q = item.get("quaternion")
            if q is not None and not (isinstance(q, list) and len(q) == 2 and all(type(v) is int for v in q)
                                      and 0 <= q[0] < q[1] <= item["rows"]):
                raise ParameterError(f"{path}: {key[:-1]} {n}: quaternion {q!r} is not a range of its rows; regenerate")


def verify(out_dir, meta: dict):
    """Every recorded file is there and has the recorded hash; refuse the first that does not."""
    out = Path(out_dir)
    for f in meta["files"]:
        p = out / f
        if p.is_symlink() or not p.is_file():
            raise ParameterError(f"{p} is missing or not a regular file; regenerate the evaluator")
        if sha256(p) != meta["hashes"][f]:
            raise ParameterError(f"{p} differs from what the generator wrote (SHA-256 mismatch): editing generated "
                                 f"code is not supported; regenerate with: {meta.get('command', 'codegen.generate')}")
