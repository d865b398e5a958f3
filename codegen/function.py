"""A CasADi function compiled to C and called from Python: CasADi's own code generator writes
the C (``<name>.c`` in a work folder, for reading), the toolchain builds it once per digest of
that source and the flags (``lib<name>-<digest>.so``, its SHA-256 recorded beside it), and
``CompiledFunction`` calls it through ctypes on buffers bound once, so that a call costs one
foreign call and the copies of its arguments and results.

This is for functions that are not canonical forms (``codegen.generate``'s evaluators are): the
equilibrium manifold's constraint in the planner's coordinates, whose residual (the springs'
deflection between hand and object contact frames at a posture away from the reference) no
canonical form's blocks express.
"""

from __future__ import annotations

import ctypes
import hashlib
from pathlib import Path

import casadi as ca
import numpy as np

from fundamental import files
from fundamental.checks import IDENTIFIER, arguments
from fundamental.errors import NonFiniteResult, ParameterError

from .toolchain import build_once, cflags, compiler

# CasADi's code leaves the work arguments of a function that needs none unused; the rest of the
# project's warnings stay errors
FLAGS = [*cflags("sx"), "-Wno-unused-parameter"]


def _dense(fn: ca.Function) -> ca.Function:
    """``fn`` with dense outputs (the C then writes every entry, column-major)."""
    if all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
        return fn
    args = fn.mx_in()
    return ca.Function(fn.name(), args, [ca.densify(o) for o in fn.call(args)], fn.name_in(), fn.name_out())


def source_of(fn: ca.Function) -> str:
    """The C of ``fn`` by CasADi's ``CodeGenerator`` (no header, no main)."""
    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    cg.add(fn)
    return cg.dump()


@arguments(paths=("work_dir",))
def compile_function(fn, work_dir) -> "CompiledFunction":
    """``fn`` (a ``casadi.Function`` whose name is a C identifier) compiled in ``work_dir`` (a
    folder, made if missing, kept as a cache: a later call with the same function reuses the
    library) and loaded. A source that differs from the folder's (a stale or edited ``.c``) is
    written again and built under its own digest; a library whose bytes differ from the SHA-256
    recorded when it was built is refused.

    Raises:
        ParameterError: ``fn`` not a CasADi function or its name not an identifier; a library
            in ``work_dir`` that was changed after it was built, or that does not load.
        FundamentalError: ``work_dir`` not a folder that can be written (``files.folder``).
        RuntimeError: the compiler failed (its output).
    """
    if not isinstance(fn, ca.Function):
        raise ParameterError(f"fn: expected a casadi.Function, got {type(fn).__name__} {fn!r:.60}")
    if not IDENTIFIER.match(fn.name()):
        raise ParameterError(f"fn: its name {fn.name()!r} is not a C identifier")
    folder = files.folder(work_dir, "work_dir")
    fn = _dense(fn)
    source = source_of(fn)
    src = folder / f"{fn.name()}.c"
    if not (src.is_file() and not src.is_symlink() and src.read_text() == source):
        files.write(src, source, f"{fn.name()}.c")
    digest = hashlib.sha256(source.encode() + " ".join(FLAGS).encode()).hexdigest()[:12]
    lib = folder / f"lib{fn.name()}-{digest}.so"
    record = lib.with_suffix(".sha256")
    if not lib.exists():
        error = build_once(lib, lambda tmp: [compiler(), *FLAGS, "-fPIC", "-shared", "-o", tmp, "-x", "c", "-", "-lm"],
                           source)  # from the source in memory: what is built is what was generated
        if error:
            raise RuntimeError(f"compiling {src} failed:\n{error}")
        files.write(record, _sha256(lib), record.name)
        _remove_older(folder, fn.name(), lib)
    elif not (record.is_file() and record.read_text() == _sha256(lib)):
        raise ParameterError(f"work_dir: {lib} is not the library built from {src.name} (its SHA-256 differs from "
                             f"the one recorded at the build, or none was); remove it to build it again")
    return CompiledFunction(lib, fn)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _remove_older(folder: Path, name: str, lib: Path):
    """The libraries of older sources of the same function, and their records."""
    for old in folder.glob(f"lib{name}-*"):
        if old.stem != lib.stem and old.suffix in (".so", ".sha256"):
            files.remove(old)


class CompiledFunction:
    """A compiled CasADi function: ``f(*inputs)`` returns its outputs as numpy arrays (vectors
    1-D, matrices 2-D), copies. ``name`` is the function's. Its buffers are its own: one object
    serves one thread at a time."""

    def __init__(self, lib: Path, fn: ca.Function):
        self.name = fn.name()
        try:
            self.lib = ctypes.CDLL(str(lib))
        except OSError as e:  # truncated or foreign: named, not raw
            raise ParameterError(f"work_dir: {lib.name} does not load ({e}); remove it to build it again") from None
        if getattr(self.lib, f"{self.name}_casadi_int_size")() != 8:  # the work sizes below are int64
            raise ParameterError(f"{lib.name}: casadi_int is not 64 bits wide")
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(self.lib, f"{self.name}_work")(*map(ctypes.byref, sizes))
        n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
        self.inputs = [(fn.name_in(i), (fn.size1_in(i), fn.size2_in(i))) for i in range(fn.n_in())]
        self.outputs = [(fn.name_out(i), (fn.size1_out(i), fn.size2_out(i))) for i in range(fn.n_out())]
        self._in = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._out = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        pointers = [b.ctypes.data for b in self._in]
        self._arg = (ctypes.c_void_p * max(n_arg, 1))(*pointers, *[None] * (n_arg - len(pointers)))
        pointers = [b.ctypes.data for b in self._out]
        self._res = (ctypes.c_void_p * max(n_res, 1))(*pointers, *[None] * (n_res - len(pointers)))
        self._iw, self._w = np.zeros(max(n_iw, 1), dtype=np.int64), np.zeros(max(n_w, 1))
        self._call = getattr(self.lib, self.name)
        self._call.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        self._call.restype = ctypes.c_int
        self._args = (self._arg, self._res, self._iw.ctypes.data, self._w.ctypes.data, 0)

    def __call__(self, *args):
        """The outputs at ``args`` (one array per input, of its shape; a column also 1-D)."""
        if len(args) != len(self.inputs):
            raise ParameterError(f"{self.name}: takes {len(self.inputs)} inputs {[n for n, _ in self.inputs]}, "
                                 f"got {len(args)}")
        for buf, a, (name, shape) in zip(self._in, args, self.inputs, strict=True):
            a = np.asarray(a, dtype=float)
            if a.shape != shape and not (shape[1] == 1 and a.shape == shape[:1]):
                raise ParameterError(f"{self.name}: input {name}: expected shape {shape}, got {a.shape}")
            buf[:] = a.ravel(order="F")
        if self._call(*self._args):
            raise NonFiniteResult(f"{self.name}: the compiled function returned an error")
        return tuple(b.copy() if shape[1] == 1 else b.reshape(shape, order="F").copy()
                     for b, (_, shape) in zip(self._out, self.outputs, strict=True))


__all__ = ["compile_function"]
