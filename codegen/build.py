"""Compile a generated evaluator and call it from Python (ctypes), with the same ``params``
dict as ``CanonicalForm.evaluate`` and the same ``map`` / ``named`` answers."""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from fundamental.core.params import check_spd, check_values, real_array
from fundamental.core.tolerance import STRUCTURE_RTOL, SYMMETRY_RTOL, TINY
from fundamental.errors import NonFiniteResult, ParameterError, SingularPivot

from .emit import pack_stack
from .folder import LIBRARY, read_manifest, verify
from .graph import InputSpec

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CODES = {1: "a pivot block is singular", 2: "an output is not finite", 3: "the numerical core failed"}


def compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on the PATH."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise ParameterError("no C compiler found (set CC)")
    return cc


def compile_library(out_dir, flags=None, meta=None) -> Path:
    """lib<name>-<hash of the source>.so in ``out_dir``, built once per source.

    The hash in the name matters: a process that loads an evaluator, regenerates it in the
    same folder and loads it again must not be handed the first library by the dynamic
    loader, which caches libraries by path. The library is compiled to a temporary name and
    renamed into place, so a concurrent load never sees a half-written file and a failed
    compile leaves the previous library; older libraries of the same evaluator are removed only
    after the new one is in place.
    """
    out = Path(out_dir)
    meta = meta or read_manifest(out)
    src = out / f"{meta['name']}.c"
    digest = hashlib.sha256(src.read_bytes() + " ".join(flags or CFLAGS).encode()).hexdigest()[:12]
    lib = out / f"lib{meta['name']}-{digest}.so"
    if lib.is_symlink():
        raise ParameterError(f"{lib} is a symbolic link; refusing to load it")
    if not lib.exists():
        fd, tmp = tempfile.mkstemp(prefix=f".lib{meta['name']}-", suffix=".so", dir=out)
        os.close(fd)
        try:
            cmd = [compiler(), *(flags or CFLAGS), "-fPIC", "-shared", "-o", tmp, str(src), "-lm"]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode:
                raise RuntimeError(f"compiling {src} failed:\n{r.stderr}")
            os.replace(tmp, lib)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        for old in out.iterdir():
            m = LIBRARY.fullmatch(old.name)
            if m and m.group("name") == meta["name"] and old != lib and not old.is_symlink():
                old.unlink(missing_ok=True)
    return lib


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


ERR_INPUT = 4  # set on the Python side only: an instance whose values fail the validation


class CompiledEvaluator:
    """A compiled evaluator: ``ev(params)`` -> Outputs; ``ev.batch(params)`` for stacks.

    The folder is checked first (manifest fields, every file's hash, the header against the
    manifest), then compiled if needed and loaded. Inputs are validated as ``cf.evaluate``
    validates them (``fundamental.core.params``): names, real numbers, shapes, finiteness, and
    stiffnesses symmetric positive definite; a single call refuses bad values with the field
    named, a batch flags each bad instance in ``status`` (and ``problems``) and goes on.
    """

    def __init__(self, out_dir):
        self.meta = read_manifest(out_dir)
        verify(out_dir, self.meta)
        self.name = self.meta["name"]
        self._check_header(Path(out_dir))
        self.lib = ctypes.CDLL(str(compile_library(out_dir, meta=self.meta)))
        self.inputs = [InputSpec(d["name"], d["rows"], d["cols"], d["structure"], "") for d in self.meta["inputs"]]
        self.spd = {d["name"] for d in self.meta["inputs"] if d.get("spd")}
        n_args = len(self.inputs) + len(self.meta["outputs"])
        self._eval = getattr(self.lib, f"{self.name}_eval")
        self._eval.argtypes = [ctypes.c_void_p] * (n_args + 1)
        self._eval.restype = ctypes.c_int
        self._batch = getattr(self.lib, f"{self.name}_eval_batch")
        self._batch.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * (n_args + 2)
        self._batch.restype = ctypes.c_long
        self.work_size = self.meta["work_size"]

    def _check_header(self, out: Path):
        """The header's sizes are the manifest's (both hashed already: this catches a generator bug)."""
        defines = dict(re.findall(rf"^#define {self.name.upper()}_(\w+) (\d+)", (out / f"{self.name}.h").read_text(),
                                  flags=re.M))
        want = {"WORK_SIZE": self.meta["work_size"],
                **{f"{o['name'].upper()}_SIZE": o["rows"] * o["cols"] for o in self.meta["outputs"]}}
        for key, value in want.items():
            if int(defines.get(key, -1)) != value:
                raise ParameterError(f"{out / (self.name + '.h')}: {key} is {defines.get(key)} but the manifest says "
                                     f"{value}; regenerate the evaluator")

    def _zero_inputs(self) -> dict:
        """Parameters declared zero (name -> shape): accepted, as cf.evaluate takes them, if zero."""
        return self.meta.get("zero_shapes", {})

    def _packed(self, params: dict, batch: int | None):
        """The packed inputs and, for a batch, the problems found per instance."""
        if not isinstance(params, dict):
            raise ParameterError(f"params must be a dict from names to arrays, got {type(params).__name__}")
        names = [i.name for i in self.inputs]
        unknown = sorted(set(params) - set(names) - set(self._zero_inputs()))
        missing = sorted(set(names) - set(params))
        if unknown or missing:
            raise ParameterError(f"evaluator {self.name} takes {names}; unknown {unknown}, missing {missing}")
        problems = {}
        for name, shape in self._zero_inputs().items():
            if name in params:
                a = real_array(params[name], name)
                want = tuple(shape) if batch is None else (batch, *shape)
                if a.shape != want or np.any(a):
                    raise ParameterError(f"{name} was declared zero at generation (shape {want}); got shape "
                                         f"{a.shape}{', not zero' if a.shape == want else ''}")
        out = []
        for i in self.inputs:
            a = real_array(params[i.name], i.name)
            want = (i.rows, i.cols) if batch is None else (batch, i.rows, i.cols)
            if a.shape != want:
                raise ParameterError(f"{i.name}: expected shape {want}, got {a.shape}")
            if batch is None:
                check_values(i.name, a, False)  # finite first: a NaN is named as such
                _check_structure(i, a[None])
                diagonal = i.structure == "diagonal"  # then SPD is a positive diagonal: no factorization
                if i.name in self.spd and not diagonal:
                    check_spd(i.name, a)
                if diagonal and i.name in self.spd and not np.all(np.diagonal(a) > 0):
                    raise ParameterError(f"{i.name}: a stiffness must be positive definite; smallest diagonal "
                                         f"entry {np.diagonal(a).min():.3g}")
            else:
                for k, why in _instance_problems(i, a, i.name in self.spd).items():
                    problems.setdefault(k, why)
            stack = a[None] if batch is None else a
            out.append(np.ascontiguousarray(pack_stack(i, np.nan_to_num(stack) if batch else stack).ravel()))
        return out, problems

    def _call(self, params, batch):
        count = 1 if batch is None else batch
        ins, problems = self._packed(params, batch)
        outs = {o["name"]: np.zeros(count * o["rows"] * o["cols"]) for o in self.meta["outputs"]}
        work = np.zeros(self.work_size)
        ptr = [a.ctypes.data for a in ins] + [a.ctypes.data for a in outs.values()] + [work.ctypes.data]
        if batch is None:
            rc = self._eval(*ptr)
            if rc == 1:
                raise SingularPivot(f"evaluator {self.name}: {CODES[1]} (code 1)")
            if rc:
                raise NonFiniteResult(f"evaluator {self.name}: {CODES.get(rc, 'error')} (code {rc})")
            status = None
        else:
            status = np.zeros(count, dtype=np.intc)
            self._batch(count, *ptr, status.ctypes.data)
        arrays = {}
        for o in self.meta["outputs"]:
            a = outs[o["name"]].reshape(count, o["cols"], o["rows"]).transpose(0, 2, 1)  # column-major
            arrays[o["name"]] = a[0].copy() if batch is None else a.copy()
        for k, why in problems.items():  # flagged, not computed from: NaN outputs, the reason kept
            status[k] = 2 if "non-finite" in why else ERR_INPUT
            for a in arrays.values():
                a[k] = np.nan
        result = Outputs(self.meta, arrays)
        result.status, result.problems = status, problems
        return result

    def __call__(self, params: dict) -> Outputs:
        """One instance; ParameterError on bad input, SingularPivot (code 1), NonFiniteResult (code 2)."""
        return self._call(params, None)

    def batch(self, params: dict) -> Outputs:
        """Many instances: every array with a leading batch axis; ``.status`` per instance (0, or the
        C's code, or 2 / 4 for an instance whose values are non-finite / invalid, ``.problems``
        saying why), never the whole batch refused for one instance."""
        if not isinstance(params, dict) or not params:
            raise ParameterError("batch: params must be a non-empty dict from names to stacks of arrays")
        sizes = {np.shape(v)[0] for v in params.values() if np.ndim(v) == 3}
        if len(sizes) != 1 or any(np.ndim(v) != 3 for v in params.values()):
            raise ParameterError("batch: every parameter needs the same leading batch axis (3-D arrays); got shapes "
                                 + ", ".join(f"{k} {np.shape(v)}" for k, v in params.items()))
        count = sizes.pop()
        if count == 0:
            raise ParameterError("batch: no instance (the leading axis is empty)")
        return self._call(params, count)


def _instance_problems(i: InputSpec, a: np.ndarray, spd: bool) -> dict:
    """Instance index -> what is wrong with input ``i`` there (a: a stack), vectorized."""
    out = {}
    finite = np.all(np.isfinite(a), axis=(1, 2))
    for k in np.flatnonzero(~finite):
        out[int(k)] = f"instance {k}: {i.name} has non-finite values"
    ok = np.flatnonzero(finite)
    b = a[ok]
    if i.structure == "diagonal":
        off = np.any(b * (1 - np.eye(i.rows)), axis=(1, 2))
        for k in ok[off]:
            out.setdefault(int(k), f"instance {k}: {i.name} was declared diagonal but has off-diagonal entries")
    if spd or i.structure == "symmetric":
        scale = np.maximum(np.abs(b).max(axis=(1, 2)), TINY)
        asym = np.abs(b - np.swapaxes(b, 1, 2)).max(axis=(1, 2)) / scale
        rtol = SYMMETRY_RTOL if spd else STRUCTURE_RTOL
        for k in ok[asym > rtol]:
            out.setdefault(int(k), f"instance {k}: {i.name} is not symmetric")
    if spd and len(b):
        low = np.linalg.eigvalsh((b + np.swapaxes(b, 1, 2)) / 2)[:, 0]
        for k in ok[low <= 0]:
            out.setdefault(int(k), f"instance {k}: {i.name} is not positive definite (smallest eigenvalue "
                                   f"{low[list(ok).index(k)]:.3g})")
    return out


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
