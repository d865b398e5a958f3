"""Compile a generated evaluator and call it from Python (ctypes), with the same ``params``
dict as ``CanonicalForm.evaluate`` and the same ``map`` / ``named`` answers."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from fundamental.core.tolerance import STRUCTURE_RTOL, TINY
from fundamental.errors import ParameterError, SingularPivot

from .emit import MANIFEST, pack_stack
from .graph import InputSpec

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CODES = {1: "a pivot block is singular", 2: "an output is not finite", 3: "the numerical core failed"}


def compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on the PATH."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise ParameterError("no C compiler found (set CC)")
    return cc


def compile_library(out_dir, flags=None) -> Path:
    """lib<name>-<hash of the source>.so in ``out_dir``, built once per source.

    The hash in the name matters: a process that loads an evaluator, regenerates it in the
    same folder and loads it again must not be handed the first library by the dynamic
    loader, which caches libraries by path.
    """
    out = Path(out_dir)
    meta = read_manifest(out)
    src = out / f"{meta['name']}.c"
    digest = hashlib.sha256(src.read_bytes() + " ".join(flags or CFLAGS).encode()).hexdigest()[:12]
    lib = out / f"lib{meta['name']}-{digest}.so"
    if not lib.exists():
        for old in out.glob(f"lib{meta['name']}-*.so"):
            old.unlink()
        cmd = [compiler(), *(flags or CFLAGS), "-fPIC", "-shared", "-o", str(lib), str(src), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode:
            raise RuntimeError(f"compiling {src} failed:\n{r.stderr}")
    return lib


def read_manifest(out_dir) -> dict:
    """The manifest the generator wrote in ``out_dir`` (what ``load`` needs)."""
    path = Path(out_dir) / MANIFEST
    if not path.exists():
        raise ParameterError(f"{out_dir} holds no generated evaluator (no {MANIFEST})")
    return json.loads(path.read_text())


class Outputs:
    """The generated maps on numbers: ``map(out, inp)`` and ``named(name)``, arrays (with a
    leading batch axis for ``Evaluator.batch``)."""

    def __init__(self, meta, arrays):
        self._by_pair = {(o["out"], o["inp"]): arrays[o["name"]] for o in meta["outputs"]}
        self._named = {o["physical"]: (o["out"], o["inp"]) for o in meta["outputs"] if o["physical"]}
        self.arrays = arrays

    def map(self, out, inp):
        """The generated M[out, inp] on these numbers."""
        if (out, inp) not in self._by_pair:
            raise ParameterError(f"M[{out}, {inp}] was not generated; generated: {sorted(self._by_pair)}")
        return self._by_pair[out, inp]

    def named(self, name):
        """A generated named block (``grasp_compliance``, ...) on these numbers."""
        if name not in self._named:
            raise ParameterError(f"{name!r} was not generated; generated named blocks: {sorted(self._named)}")
        return self.map(*self._named[name])

    def pairs(self):
        """The (output, input) pairs that were generated."""
        return list(self._by_pair)


class CompiledEvaluator:
    """A compiled evaluator: ``ev(params)`` -> Outputs; ``ev.batch(params)`` for stacks."""

    def __init__(self, out_dir):
        self.meta = read_manifest(out_dir)
        self.lib = ctypes.CDLL(str(compile_library(out_dir)))
        self.inputs = [InputSpec(d["name"], d["rows"], d["cols"], d["structure"], "") for d in self.meta["inputs"]]
        self.name = self.meta["name"]
        n_args = len(self.inputs) + len(self.meta["outputs"])
        self._eval = getattr(self.lib, f"{self.name}_eval")
        self._eval.argtypes = [ctypes.c_void_p] * (n_args + 1)
        self._eval.restype = ctypes.c_int
        self._batch = getattr(self.lib, f"{self.name}_eval_batch")
        self._batch.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * (n_args + 2)
        self._batch.restype = ctypes.c_long
        self.work_size = self._work_size(out_dir)

    def _work_size(self, out_dir) -> int:
        header = (Path(out_dir) / f"{self.name}.h").read_text()
        token = f"#define {self.name.upper()}_WORK_SIZE "
        return int(next(line for line in header.splitlines() if line.startswith(token)).split()[-1])

    def _packed(self, params: dict, batch: int | None):
        unknown = sorted(set(params) - {i.name for i in self.inputs} - set(self._zero_inputs()))
        missing = sorted({i.name for i in self.inputs} - set(params))
        if unknown or missing:
            raise ParameterError(f"evaluator {self.name} takes {[i.name for i in self.inputs]}; "
                                 f"unknown {unknown}, missing {missing}")
        for name in self._zero_inputs():
            if name in params and np.any(np.asarray(params[name])):
                raise ParameterError(f"{name} was declared zero at generation but is not zero here")
        out = []
        for i in self.inputs:
            a = np.asarray(params[i.name], dtype=float)
            want = (i.rows, i.cols) if batch is None else (batch, i.rows, i.cols)
            if a.shape != want:
                raise ParameterError(f"{i.name}: expected shape {want}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"{i.name}: non-finite values")
            stack = a[None] if batch is None else a
            _check_structure(i, stack)
            out.append(np.ascontiguousarray(pack_stack(i, stack).ravel()))
        return out

    def _zero_inputs(self):
        """Parameters declared zero: accepted (as cf.evaluate takes them) if they are zero."""
        return self.meta.get("zero", [])

    def _call(self, params, batch):
        count = 1 if batch is None else batch
        ins = self._packed(params, batch)
        outs = {o["name"]: np.zeros(count * o["rows"] * o["cols"]) for o in self.meta["outputs"]}
        work = np.zeros(self.work_size)
        ptr = [a.ctypes.data for a in ins] + [a.ctypes.data for a in outs.values()] + [work.ctypes.data]
        if batch is None:
            rc = self._eval(*ptr)
            if rc:
                raise SingularPivot(f"evaluator {self.name}: {CODES.get(rc, 'error')} (code {rc})", rank=None)
            status = None
        else:
            status = np.zeros(count, dtype=np.intc)
            self._batch(count, *ptr, status.ctypes.data)
        arrays = {}
        for o in self.meta["outputs"]:
            a = outs[o["name"]].reshape(count, o["cols"], o["rows"]).transpose(0, 2, 1)  # column-major
            arrays[o["name"]] = a[0].copy() if batch is None else a.copy()
        result = Outputs(self.meta, arrays)
        result.status = status
        return result

    def __call__(self, params: dict) -> Outputs:
        """One instance; raises SingularPivot on a non-zero return code."""
        return self._call(params, None)

    def batch(self, params: dict) -> Outputs:
        """Many instances: every array with a leading batch axis; ``.status`` per instance."""
        sizes = {np.asarray(v).shape[0] for v in params.values() if np.ndim(v) == 3}
        if len(sizes) != 1 or any(np.ndim(v) != 3 for v in params.values()):
            raise ParameterError("batch: every parameter needs the same leading batch axis (3-D arrays)")
        return self._call(params, sizes.pop())


def _check_structure(i: InputSpec, a: np.ndarray):
    """Nothing is silently truncated: a declared pattern must hold what it drops (a: a stack)."""
    at = np.swapaxes(a, 1, 2)
    if i.structure == "diagonal" and np.any(a * (1 - np.eye(i.rows))):
        raise ParameterError(f"{i.name} was declared diagonal but has off-diagonal entries")
    if i.structure == "symmetric" and np.abs(a - at).max() > STRUCTURE_RTOL * max(np.abs(a).max(), TINY):
        raise ParameterError(f"{i.name} was declared symmetric but is not")


def load(out_dir) -> CompiledEvaluator:
    """Compile (if needed) and load the evaluator generated in ``out_dir``."""
    return CompiledEvaluator(out_dir)
