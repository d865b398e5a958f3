"""Compile a generated evaluator and call it from Python (ctypes), with the same ``params``
dict as ``CanonicalForm.evaluate`` and the same ``map`` / ``named`` answers.

Three ways in, one set of checks. ``ev(params)`` and ``ev.batch(stacks)`` hand float64
row-major arrays as they are to the C host entry points, which check them (finite, declared
structure, stiffnesses symmetric positive definite) and pack them there: the Python side only
looks up names and shapes. Anything else (lists, integers, other layouts, declared-zero inputs
given) takes the Python path, which converts and checks in numpy. Either way a bad input is
refused with the field named: when the C refuses one, the Python checks run on it to say why.
``ev.prepare(params)`` binds buffers once for a loop: each call is one C call on them.
ctypes releases the GIL in every C call, so ``batch`` runs its chunks on threads.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from fundamental.checks import MAX_MAGNITUDE, arguments
from fundamental.core.params import check_count, check_spd, check_values, real_array
from fundamental.core.tolerance import STRUCTURE_RTOL, SYMMETRY_RTOL, TINY
from fundamental.errors import AccuracyWarning, NonFiniteResult, ParameterError, SingularPivot

from .emit import C_MIN_MAGNITUDE, pack_stack
from .folder import LIBRARY, read_manifest, verify
from .force_call import ForceStep
from .graph import InputSpec
from .lanes import compile_lanes
from .posture import QUATERNION_MIN
from .toolchain import build_once, cflags, compiler

CODES = {1: "a pivot block is singular", 2: "an output is not finite", 3: "the numerical core failed",
         5: "the outputs may be inaccurate"}
INACCURATE = 5  # the C's code for outputs written whose estimated error exceeds its ACCURACY_RTOL


@dataclass(frozen=True)
class EvaluatorAccuracy:
    """What a generated evaluator says about the accuracy of one call's outputs (its header,
    Accuracy): ``error_estimate`` of their relative error, ``condition`` the largest estimated
    kappa_1 of its scaled pivot blocks, ``conditions`` each one's (factorization name -> kappa_1),
    ``rtol`` the threshold past which the C returned code 5."""

    error_estimate: float
    condition: float
    conditions: dict
    rtol: float

    def __str__(self):
        worst = max(self.conditions, key=self.conditions.get) if self.conditions else None
        where = f", condition {self.condition:.1e} of {worst}" if worst else ""
        return f"estimated relative error {self.error_estimate:.1e}{where}"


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
    sources = [src] + ([out / f"{meta['name']}_forces.c", *(out / f for f in meta["forces"]["sources"])]
                       if "forces" in meta else [])
    flags = flags or cflags(meta.get("shape", "mx"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources) + " ".join(flags).encode()).hexdigest()[:12]
    lib = out / f"lib{meta['name']}-{digest}.so"
    fresh = not lib.exists()
    error = build_once(lib, lambda tmp: [compiler(), *flags, "-fPIC", "-shared", "-o", tmp, *map(str, sources), "-lm"])
    if error:
        raise RuntimeError(f"compiling {src} failed:\n{error}")
    if fresh:
        for old in out.iterdir():
            m = LIBRARY.fullmatch(old.name)
            if m and m.group("name") == meta["name"] and old != lib and not old.is_symlink():
                old.unlink(missing_ok=True)
    return lib


def output_index(meta) -> tuple:
    """(pair -> output name, physical name -> pair) of an evaluator's outputs, made once."""
    return ({(o["out"], o["inp"]): o["name"] for o in meta["outputs"]},
            {o["physical"]: (o["out"], o["inp"]) for o in meta["outputs"] if o["physical"]})


HOST_SOURCE = Path(__file__).with_name("host.c")


def compile_host(out_dir):
    """The CPython host module (``codegen/host.c``) built in ``out_dir`` and loaded, or None
    where Python's headers are missing (the loader then calls through ctypes). It takes the
    inputs from the params dict by the buffer protocol, so a call converts nothing in Python."""
    import importlib.machinery
    import importlib.util
    import sysconfig

    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        return None
    flags = ["-O2", "-fPIC", "-shared", f"-I{include}"]
    digest = hashlib.sha256(HOST_SOURCE.read_bytes() + " ".join(flags).encode()).hexdigest()[:12]
    lib = Path(out_dir) / f"_host-{digest}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
    if build_once(lib, lambda tmp: [compiler(), *flags, "-o", tmp, str(HOST_SOURCE)]):
        return None  # no usable compiler for extensions: the ctypes path serves
    spec = importlib.util.spec_from_file_location(
        "_fundamental_host", lib, loader=importlib.machinery.ExtensionFileLoader("_fundamental_host", str(lib)))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Outputs:
    """The generated maps on numbers: ``map(out, inp)`` and ``named(name)``, arrays (with a
    leading batch axis for ``Evaluator.batch``). ``arrays`` may be a callable (name -> array):
    the views of a flat buffer are then made when asked for."""

    def __init__(self, meta, arrays, index=None):
        self._pairs, self._named = index or output_index(meta)
        self._arrays = arrays
        self.status, self.problems = None, {}
        self._accuracy = None  # a value, or a callable making it when asked for (a prepared call)
        self.forces = None  # a prepared call's force stage answer (force_call.Forces), if it has one

    @property
    def accuracy(self):
        """One call: its ``EvaluatorAccuracy``; a batch: each instance's estimate of the relative
        error of its outputs (NaN where the instance was refused)."""
        return self._accuracy() if callable(self._accuracy) else self._accuracy

    @accuracy.setter
    def accuracy(self, value):
        self._accuracy = value

    @property
    def arrays(self) -> dict:
        """Output name -> array."""
        if callable(self._arrays):
            self._arrays = {n: self._arrays(n) for n in self._pairs.values()}
        return self._arrays

    def map(self, out, inp):
        """The generated M[out, inp] on these numbers."""
        if (out, inp) not in self._pairs:
            raise ParameterError(f"M[{out}, {inp}] was not generated; generated: {sorted(self._pairs)}")
        name = self._pairs[out, inp]
        return self._arrays(name) if callable(self._arrays) else self._arrays[name]

    def named(self, name):
        """A generated named block (``grasp_compliance``, ...) on these numbers."""
        if name not in self._named:
            raise ParameterError(f"{name!r} was not generated; generated named blocks: {sorted(self._named)}")
        return self.map(*self._named[name])

    def block(self, name):
        """A block computed from the posture (``G``, ``J``, ...), output by a posture evaluator."""
        if (name, "") not in self._pairs:
            raise ParameterError(f"block {name!r} was not generated; generated blocks: "
                                 f"{sorted(o for o, i in self._pairs if not i)}")
        return self.map(name, "")

    def pairs(self):
        """The (output, input) pairs that were generated."""
        return list(self._pairs)


ERR_INPUT = 4  # an instance whose values fail the validation (the C's BAD_* codes map here)
BAD = {14: "a pose's quaternion that is (near) zero", 10: "non-finite values or values out of range (MIN/MAX_MAGNITUDE)", 11: "values off its declared structure", 12: "a stiffness that is not symmetric",
       13: "a stiffness that is not positive definite"}  # the host entry points' input codes
F64 = np.dtype(np.float64)
CHUNK = 512  # instances per thread task of a batch: large enough that a task outweighs its dispatch


@arguments()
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
        library = compile_library(out_dir, meta=self.meta)
        try:
            self.lib = ctypes.CDLL(str(library))
        except OSError as e:  # a library that is not one (truncated, foreign): named, not raw
            raise ParameterError(f"out_dir {out_dir}: its library {Path(library).name} does not load ({e}); "
                                 f"regenerate the evaluator") from None
        self.inputs = [InputSpec(d["name"], d["rows"], d["cols"], d["structure"], "",
                                 tuple(d["quaternion"]) if d.get("quaternion") else None) for d in self.meta["inputs"]]
        self.spd = {d["name"] for d in self.meta["inputs"] if d.get("spd")}
        n_args = len(self.inputs) + len(self.meta["outputs"])
        self._eval = getattr(self.lib, f"{self.name}_eval")
        self._eval.argtypes = [ctypes.c_void_p] * (n_args + 1)
        self._eval.restype = ctypes.c_int
        self._batch = getattr(self.lib, f"{self.name}_eval_batch")
        self._batch.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * (n_args + 2)
        self._batch.restype = ctypes.c_long
        self.work_size = self.meta["work_size"]
        self.raw_work_size = self.meta["raw_work_size"]
        self._raw = getattr(self.lib, f"{self.name}_eval_raw")
        self._raw.argtypes, self._raw.restype = [ctypes.c_void_p] * 4, ctypes.c_int
        self._batch_raw = getattr(self.lib, f"{self.name}_eval_batch_raw")
        self._batch_raw.argtypes = [ctypes.c_long, ctypes.c_long] + [ctypes.c_void_p] * 5
        self._batch_raw.restype = ctypes.c_long
        self._layout = [(i.name, (i.rows, i.cols)) for i in self.inputs]
        self._InPtrs = ctypes.c_void_p * len(self.inputs)
        self._OutPtrs = ctypes.c_void_p * len(self.meta["outputs"])
        sizes = [o["rows"] * o["cols"] for o in self.meta["outputs"]]
        self._out_offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int).tolist()
        self._local = threading.local()
        self._index = output_index(self.meta)
        self._slots = {o["name"]: (start, o["rows"], o["cols"])
                       for o, start in zip(self.meta["outputs"], self._out_offsets, strict=False)}
        self._host = compile_host(out_dir)
        self.out_dir, self._lanes = Path(out_dir), None
        self._address = ctypes.cast(self._raw, ctypes.c_void_p).value
        self._host_args = (tuple(n for n, _ in self._layout),
                           tuple(s for _, s in self._layout) + (tuple(self._out_offsets[:-1]),))

    def _check_header(self, out: Path):
        """The manifest against the header (both hashed already; the header is what the C was
        compiled with): every size the loader allocates by (work, raw work, inputs, outputs,
        factors) and every output's map and physical name. A manifest edited to disagree would
        have a call write past its buffers, or hand one block out under another's name."""
        text = (out / f"{self.name}.h").read_text()
        defines = dict(re.findall(rf"^#define {self.name.upper()}_(\w+) (\d+)", text, flags=re.M))
        sizes = {i["name"]: InputSpec(i["name"], i["rows"], i["cols"], i["structure"], "").nnz for i in self.meta["inputs"]}
        want = {"WORK_SIZE": self.meta["work_size"], "RAW_WORK_SIZE": self.meta["raw_work_size"],
                "FACTORS": len(self.meta["factors"]), **{f"{n.upper()}_SIZE": v for n, v in sizes.items()},
                **{f"{o['name'].upper()}_SIZE": o["rows"] * o["cols"] for o in self.meta["outputs"]}}
        for key, value in want.items():
            if key == "FACTORS" and key not in defines and not value:
                continue
            if int(defines.get(key, -1)) != value:
                raise ParameterError(f"{out / (self.name + '.h')}: {key} is {defines.get(key)} but the manifest says "
                                     f"{value}; regenerate the evaluator")
        if "forces" in self.meta:
            check_force_header(out, self.name, self.meta["forces"])
        documented = re.findall(r"^     (\w+) +(\d+) x (\d+): (?:M\[(\w+), (\w+)\] = d \w+ / d \w+(?:, (.+))?|the block (\w+) )",
                                text, flags=re.M)
        said = [(name, int(r), int(c), out_ or block, inp, physical.replace(" ", "_"))
                for name, r, c, out_, inp, physical, block in documented]
        have = [(o["name"], o["rows"], o["cols"], o["out"], o["inp"], o["physical"] if o["inp"] else "")
                for o in self.meta["outputs"]]
        if said[:len(have)] != have:
            raise ParameterError(f"{out / (self.name + '.h')}: its outputs are {[s[0] for s in said]} "
                                 f"{[s[5] for s in said]}, the manifest's {[h[0] for h in have]} {[h[5] for h in have]}; "
                                 f"regenerate the evaluator")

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
                check_c_range(i.name, a)
                check_quaternion(i, a)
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
        status, estimates = np.zeros(count, dtype=np.intc), np.full(count, np.nan)
        sizes = [i.nnz for i in self.inputs] + [o["rows"] * o["cols"] for o in self.meta["outputs"]]
        bases = [a.ctypes.data for a in ins] + [a.ctypes.data for a in outs.values()]
        for n in range(count):  # one instance at a time: each one's estimate is in work[0] after it
            status[n] = self._eval(*[b + 8 * n * k for b, k in zip(bases, sizes, strict=True)], work.ctypes.data)
            estimates[n] = work[0]
        arrays = {}
        for o in self.meta["outputs"]:
            a = outs[o["name"]].reshape(count, o["cols"], o["rows"]).transpose(0, 2, 1)  # column-major
            arrays[o["name"]] = a[0].copy() if batch is None else a.copy()
        if batch is None:
            rc = int(status[0])
            if rc not in (0, INACCURATE):
                self._raise(rc, -1, params)
            return self._single(arrays, work, rc)
        return self._flagged(arrays, status, problems, estimates)

    def _fast(self, params):
        """The inputs if the C host entry point can take them once copied into the bound buffers:
        float64 arrays of the generated shapes in any memory layout (a transpose, a slice),
        exactly the generated inputs (else None: the Python path converts and checks)."""
        if type(params) is not dict or len(params) != len(self._layout):
            return None
        arrays = []
        for name, shape in self._layout:
            a = params.get(name)
            if type(a) is not np.ndarray or a.dtype != F64 or a.shape != shape:
                return None
            arrays.append(a)
        return arrays

    def _view(self, buf: np.ndarray, name: str) -> np.ndarray:
        """Output ``name`` of one instance as a (rows, cols) view of its column-major values."""
        start, r, c = self._slots[name]
        return buf[start:start + r * c].reshape(c, r).T

    def _views(self, buf: np.ndarray, count: int | None) -> dict:
        """Each output as a (rows, cols) view (or (count, rows, cols)) of its column-major values."""
        if count is None:
            return {name: self._view(buf, name) for name in self._slots}
        return {name: buf[count * start:count * (start + r * c)].reshape(count, c, r).transpose(0, 2, 1)
                for name, (start, r, c) in self._slots.items()}

    def _accuracy(self, work: np.ndarray) -> EvaluatorAccuracy:
        """The accuracy the C left in its work buffer (work[0] the estimate, then the kappas)."""
        names = self.meta["factors"]
        kappas = [float(k) for k in work[1:1 + len(names)]]
        return EvaluatorAccuracy(float(work[0]), max(kappas, default=1.0), dict(zip(names, kappas, strict=True)),
                                 self.meta["accuracy_rtol"])

    def _single(self, arrays, work: np.ndarray, rc: int) -> Outputs:
        """One call's Outputs with its accuracy; an AccuracyWarning where the C returned code 5."""
        result = Outputs(self.meta, arrays, self._index)
        result.accuracy = self._accuracy(work)
        if rc == INACCURATE:
            warnings.warn(f"evaluator {self.name}: the outputs may be inaccurate on these numbers (code 5): "
                          f"{result.accuracy}, above {result.accuracy.rtol:g}", AccuracyWarning, stacklevel=3)
        return result

    def _raise(self, rc: int, which: int, params):
        """A failed C call as the error of the family: an input refused in C is checked again in
        Python, whose message names the field and says why."""
        if rc in BAD:
            self._packed(params, None)  # raises the precise ParameterError
            raise ParameterError(f"{self.inputs[which].name}: {BAD[rc]} (refused by the evaluator's checks)")
        if rc == 1:
            raise SingularPivot(f"evaluator {self.name}: {CODES[1]} (code 1); the whole FGE may still be well posed "
                                f"(the blocks' elimination passes through that pivot): "
                                f"fundamental.numeric_canonical_form solves it densely")
        raise NonFiniteResult(f"evaluator {self.name}: {CODES.get(rc, 'error')} (code {rc})")

    def __call__(self, params: dict) -> Outputs:
        """One instance; ParameterError on bad input, SingularPivot (code 1), NonFiniteResult (code 2).
        The result's ``accuracy`` (an ``EvaluatorAccuracy``) is the C's estimate of its relative
        error; past the C's ACCURACY_RTOL (code 5) the outputs come with an AccuracyWarning."""
        bound = getattr(self._local, "bound", None)
        if bound is None:  # one set of buffers per thread: calls from several threads do not meet
            bound = self._local.bound = Bound(self)
        rc = -1
        if self._host is not None and type(params) is dict:
            buf = np.empty(self._out_offsets[-1])
            rc = self._host.call(self._address, params, *self._host_args, buf, bound.work)
            if rc and rc != -1:
                if rc[0] != INACCURATE:
                    self._raise(*rc, params)
                rc = INACCURATE
        if rc == -1:  # the host module did not take these inputs: the ctypes path, or Python's
            arrays = self._fast(params)
            if arrays is None:
                return self._call(params, None)
            for dst, src in zip(bound.buffers, arrays, strict=True):
                np.copyto(dst, src)
            rc = bound.run(params)
            buf = bound.out.copy()
        return self._single(lambda name: self._view(buf, name), bound.work, rc)  # views made when asked for

    def prepare(self, params: dict) -> "Prepared":
        """Buffers for a loop: ``call = ev.prepare(params)`` checks ``params`` once, copies them into
        input buffers (``call.inputs[name]``, row-major, to write new values into) and allocates
        the outputs and the work once; ``call()`` evaluates in one C call and returns the same
        Outputs, whose arrays are views of the output buffers (copy what must outlive the next
        call). The C checks the inputs at every call, so a value written that is not finite or
        not positive definite is still refused, with the field named."""
        return Prepared(self, params)

    def batch(self, params: dict, threads: int | None = None, simd: bool = False) -> Outputs:
        """Many instances: every array with a leading batch axis; ``.status`` per instance (0, or the
        C's code, or 2 / 4 for an instance whose values are non-finite / invalid, ``.problems``
        saying why), never the whole batch refused for one instance. ``.accuracy`` holds each
        instance's error estimate; status 5 marks one above the C's ACCURACY_RTOL (its outputs
        kept, the estimate in ``.problems``, one AccuracyWarning for the batch). The instances run in chunks
        on ``threads`` threads (default: every core), each C call releasing the GIL.

        ``simd=True`` runs them LANES at a time across SIMD lanes (``codegen.lanes``: the same
        bits, 2-3x faster at Allegro size), built for this host on first use, which takes the
        compiler as long as the evaluator's own build or longer (16 s for the Allegro grasp with
        preload); an evaluator without a flattened core warns and runs the scalar batch."""
        if not isinstance(params, dict) or not params:
            raise ParameterError("batch: params must be a non-empty dict from names to stacks of arrays")
        sizes = {np.shape(v)[0] for v in params.values() if np.ndim(v) == 3}
        if len(sizes) != 1 or any(np.ndim(v) != 3 for v in params.values()):
            raise ParameterError("batch: every parameter needs the same leading batch axis (3-D arrays); got shapes "
                                 + ", ".join(f"{k} {np.shape(v)}" for k, v in params.items()))
        count = sizes.pop()
        if count == 0:
            raise ParameterError("batch: no instance (the leading axis is empty)")
        if threads is not None:
            check_count(threads, "batch: threads", types=int)
        if not isinstance(simd, bool):
            raise ParameterError(f"batch: simd must be True or False, got {simd!r}")
        if set(params) & set(self._zero_inputs()):
            if simd:
                warnings.warn(f"batch: declared-zero inputs of {self.name} were given, which the Python path "
                              "checks; it ran instead of the SIMD lanes", stacklevel=2)
            return self._call(params, count)  # declared-zero inputs given: the Python path checks them
        return self._batch_host(params, count, threads or os.cpu_count() or 1, simd)

    def lanes(self):
        """The SIMD batch entry point (``codegen.lanes``), built on first use for this host, or
        None where the core is not flattened SX code or the compiler cannot build it."""
        if self._lanes is None:
            lib = compile_lanes(self.out_dir, self.meta)
            fn = False
            if lib is not None:
                fn = getattr(ctypes.CDLL(str(lib)), f"{self.name}_eval_batch_lanes")
                fn.argtypes = [ctypes.c_long, ctypes.c_long] + [ctypes.c_void_p] * 5
                fn.restype = ctypes.c_long
            self._lanes = fn
        return self._lanes or None

    def _batch_host(self, params: dict, count: int, threads: int, simd: bool = False) -> Outputs:
        """``batch`` through the C host entry point, in chunks on threads."""
        names = [n for n, _ in self._layout]
        unknown, missing = sorted(set(params) - set(names)), sorted(set(names) - set(params))
        if unknown or missing:
            raise ParameterError(f"evaluator {self.name} takes {names}; unknown {unknown}, missing {missing}")
        stacks = []
        for name, shape in self._layout:
            a = params[name]  # read only: a float64 stack is used as it is, anything else converted
            a = np.ascontiguousarray(a if isinstance(a, np.ndarray) and a.dtype == F64 else real_array(a, name))
            if a.shape != (count, *shape):
                raise ParameterError(f"{name}: expected shape {(count, *shape)}, got {a.shape}")
            stacks.append(a)
        buf = np.empty(count * self._out_offsets[-1])
        status, estimates = np.zeros(count, dtype=np.intc), np.full(count, np.nan)
        ins = self._InPtrs(*[a.ctypes.data for a in stacks])
        entry = (self.lanes() if simd else None) or self._batch_raw
        if simd and entry is self._batch_raw:
            warnings.warn(f"batch: evaluator {self.name} has no SIMD lane core (its core is not flattened SX "
                          f"code, or the compiler could not build it); the scalar batch ran", stacklevel=3)
        outs = self._OutPtrs(*[buf.ctypes.data + 8 * count * k for k in self._out_offsets[:-1]])

        def run(first: int):
            n = min(CHUNK, count - first)
            work = np.empty(self.raw_work_size)
            if entry(first, n, ins, outs, work.ctypes.data, status.ctypes.data, estimates.ctypes.data) < 0:
                raise MemoryError(f"batch: the SIMD entry point of {self.name} could not allocate its buffers")
        starts = range(0, count, CHUNK)
        if threads == 1 or len(starts) == 1:
            for s in starts:
                run(s)
        else:
            with ThreadPoolExecutor(max_workers=min(threads, len(starts))) as pool:
                list(pool.map(run, starts))
        arrays = self._views(buf, count)
        problems = self._problems(stacks, np.flatnonzero(status >= 10))
        return self._flagged(arrays, status, problems, estimates)

    def _flagged(self, arrays: dict, status, problems: dict, estimates: np.ndarray) -> Outputs:
        """The batch's Outputs, each refused instance flagged: NaN outputs, its status, its reason;
        each instance the C found inaccurate (code 5) keeps its outputs, with its estimate in
        ``accuracy`` and ``problems``, and one AccuracyWarning says how many there are."""
        for k, why in problems.items():
            status[k] = 2 if "non-finite" in why else ERR_INPUT
            estimates[k] = np.nan
            for a in arrays.values():
                a[k] = np.nan
        rtol = self.meta["accuracy_rtol"]
        inaccurate = np.flatnonzero(status == INACCURATE)
        for k in inaccurate.tolist():
            problems[k] = (f"instance {k}: the outputs may be inaccurate (code 5): estimated relative error "
                           f"{estimates[k]:.1e}, above {rtol:g}")
        if inaccurate.size:
            warnings.warn(f"batch: evaluator {self.name}: {inaccurate.size} of {status.size} instances may be "
                          f"inaccurate (status 5, estimated relative error above {rtol:g}; see .problems, "
                          f".accuracy)", AccuracyWarning, stacklevel=3)
        result = Outputs(self.meta, arrays)
        result.status, result.problems, result.accuracy = status, problems, estimates
        return result

    def _problems(self, stacks: list, flagged: np.ndarray) -> dict:
        """Why each instance the C refused was refused (the Python checks, on those instances only)."""
        out = {}
        if not flagged.size:
            return out
        for i, a in zip(self.inputs, stacks, strict=True):
            for k, why in _instance_problems(i, a[flagged], i.name in self.spd).items():
                g = int(flagged[k])
                out.setdefault(g, why.replace(f"instance {k}:", f"instance {g}:", 1))
        for g in flagged.tolist():
            out.setdefault(int(g), f"instance {g}: refused by the evaluator's input checks")
        return out


def check_force_header(out: Path, name: str, stage: dict):
    """The manifest's force stage against NAME_forces.h (the sizes the loader allocates the
    forces by, the cone and the output read): a manifest edited to disagree is refused."""
    path = out / f"{name}_forces.h"
    text = path.read_text()
    defines = dict(re.findall(rf"^#define {name.upper()}_FORCES_(\w+) (\d+)", text, flags=re.M))
    said = re.search(r"^/\* stage: objective (\w+), cone (\w+), reads the output (\w+) \*/$", text, flags=re.M)
    block = re.search(r"^/\* equilibrium: the output (\w+), N_W x N_F \*/$", text, flags=re.M)
    want = {"N_F": stage.get("n_f"), "N_Q": stage.get("n_q"), "N_W": stage.get("n_w"), "ROWS": stage.get("rows"),
            "FACETS": stage.get("facets")}
    bad = [k for k, v in want.items() if defines.get(k) is None or int(defines[k]) != v]
    if said is None or said.groups() != (stage.get("objective"), stage.get("cone"), stage.get("R_f")):
        bad.append("objective, cone, R_f")
    if block is None or block.group(1) != stage.get("G_b"):
        bad.append("G_b")
    if len(stage.get("margins", [])) != stage.get("rows"):
        bad.append("margins")
    if bad:
        raise ParameterError(f"{path}: the manifest's force stage disagrees with the header on {bad}; regenerate the "
                             f"evaluator")


def check_quaternion(i: InputSpec, a: np.ndarray):
    """A pose input's quaternion longer than ``posture.QUATERNION_MIN`` (the C normalizes it)."""
    if i.quaternion and not np.linalg.norm(a.ravel()[slice(*i.quaternion)]) > QUATERNION_MIN:
        raise ParameterError(f"{i.name}: the quaternion {a.ravel()[slice(*i.quaternion)].tolist()} (entries "
                             f"{i.quaternion[0]} to {i.quaternion[1] - 1}) is (near) zero: no rotation")


def check_c_range(name: str, a: np.ndarray):
    """Nonzero values at least ``C_MIN_MAGNITUDE`` in magnitude: below it the C's products
    underflow (the Python paths scale their units; the C does not)."""
    tiny = (a != 0) & (np.abs(a) < C_MIN_MAGNITUDE)
    if np.any(tiny):
        bad = tuple(int(j) for j in np.argwhere(tiny)[0])
        raise ParameterError(f"{name}: value {a[bad]:g} at index {bad} is below {C_MIN_MAGNITUDE:g} in magnitude: the "
                             f"generated C's products would underflow; scale the units (cf.evaluate takes it)")


def _instance_problems(i: InputSpec, a: np.ndarray, spd: bool) -> dict:
    """Instance index -> what is wrong with input ``i`` there (a: a stack), vectorized."""
    out = {}
    finite = np.all(np.isfinite(a), axis=(1, 2))
    for k in np.flatnonzero(~finite):
        out[int(k)] = f"instance {k}: {i.name} has non-finite values"
    huge = finite & (np.abs(np.where(np.isfinite(a), a, 0.0)).max(axis=(1, 2), initial=0.0) > MAX_MAGNITUDE)
    for k in np.flatnonzero(huge):
        out[int(k)] = f"instance {k}: {i.name} has values beyond {MAX_MAGNITUDE:g} in magnitude"
    finite = finite & ~huge
    tiny = finite & np.any((a != 0) & (np.abs(np.where(np.isfinite(a), a, 1.0)) < C_MIN_MAGNITUDE), axis=(1, 2))
    for k in np.flatnonzero(tiny):
        out[int(k)] = f"instance {k}: {i.name} has nonzero values below {C_MIN_MAGNITUDE:g} in magnitude"
    finite = finite & ~tiny
    if i.quaternion:
        flat = a.reshape(a.shape[0], -1)[:, slice(*i.quaternion)]
        short = finite & ~(np.linalg.norm(np.where(np.isfinite(flat), flat, 1.0), axis=1) > QUATERNION_MIN)
        for k in np.flatnonzero(short):
            out[int(k)] = f"instance {k}: {i.name} has a (near) zero quaternion"
        finite = finite & ~short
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


class Bound:
    """Input, output and work buffers bound once to a C call of the host entry point: the
    pointers are made once, so a call costs one foreign call (no argument conversion)."""

    def __init__(self, ev: CompiledEvaluator):
        self.ev = ev
        self.buffers = [np.zeros(shape) for _, shape in ev._layout]  # row-major, as the C reads them
        self.out = np.empty(ev._out_offsets[-1])
        self.work = np.empty(ev.raw_work_size)
        self.which = ctypes.c_int(-1)
        base = self.out.ctypes.data
        self.args = (ev._InPtrs(*[b.ctypes.data for b in self.buffers]),
                     ev._OutPtrs(*[base + 8 * k for k in ev._out_offsets[:-1]]),
                     ctypes.c_void_p(self.work.ctypes.data), ctypes.byref(self.which))
        self.fn = ev.lib[f"{ev.name}_eval_raw"]  # a handle of its own: no argtypes, the objects as they are
        self.fn.restype = ctypes.c_int
        # the same pointers as integers, for the host module's call_bound
        self.addresses = (ev._address, ctypes.addressof(self.args[0]), ctypes.addressof(self.args[1]),
                          self.work.ctypes.data, ctypes.addressof(self.which))

    def run(self, params) -> int:
        """Evaluate what the buffers hold; a failure raises (``params``: what to name in it).
        Returns 0, or INACCURATE (the outputs are written; work[0] holds the estimate)."""
        rc = self.fn(*self.args)
        if rc and rc != INACCURATE:
            self.ev._raise(rc, self.which.value, dict(params))
        return rc


class Prepared:
    """An evaluator bound to buffers for a loop (``CompiledEvaluator.prepare``). With a force
    stage (``codegen.generate(..., forces=...)``) each call also sets ``outputs.forces`` (a
    ``force_call.Forces``: status, f, z, margin), warm-started from the previous call."""

    def __init__(self, ev: CompiledEvaluator, params: dict):
        ev(params)  # every check once, with the Python messages for what is wrong
        self.ev, self._bound = ev, Bound(ev)
        # read-only: the C reads these very buffers, so an array put in their place would be ignored
        self.inputs = MappingProxyType({name: buf for (name, _), buf in zip(ev._layout, self._bound.buffers,
                                                                            strict=True)})
        self.update(**{name: params[name] for name in self.inputs})
        self.outputs = Outputs(ev.meta, ev._views(self._bound.out, None))
        self.outputs.accuracy = lambda: ev._accuracy(self._bound.work)  # the last call's, when asked for
        self._forces = None
        if "forces" in ev.meta:  # the force stage, warm-started from call to call (its state is this call's)
            stage, base = ev.meta["forces"], self._bound.out.ctypes.data
            self._forces = ForceStep(ev.lib, ev.name, stage)
            self._force_args = (self.inputs["f_0"].ctypes.data, base + 8 * ev._slots[stage["R_f"]][0],
                                base + 8 * ev._slots[stage["G_b"]][0])

    def update(self, **values):
        """Copy new values into the input buffers (names and shapes checked; values at the call)."""
        for name, v in values.items():
            if name not in self.inputs:
                raise ParameterError(f"prepare: {self.ev.name} takes {list(self.inputs)}; unknown {name!r}")
            a = real_array(v, name)
            if a.shape != self.inputs[name].shape:
                raise ParameterError(f"{name}: expected shape {self.inputs[name].shape}, got {a.shape}")
            self.inputs[name][...] = a

    def __call__(self) -> Outputs:
        """Evaluate the bound inputs: the same Outputs object each time, its arrays refilled."""
        ev, b = self.ev, self._bound
        if ev._host is not None:  # the pointers were made once: the host module passes them on
            rc = ev._host.call_bound(*b.addresses)
            if rc and rc != INACCURATE:
                ev._raise(rc, b.which.value, dict(self.inputs))
        else:
            rc = b.run(self.inputs)
        if rc == INACCURATE:
            warnings.warn(f"evaluator {ev.name}: the outputs may be inaccurate on these numbers (code 5): "
                          f"{self.outputs.accuracy}, above {ev.meta['accuracy_rtol']:g}", AccuracyWarning, stacklevel=2)
        if self._forces is not None:
            self.outputs.forces = self._forces(*self._force_args)
            if rc == INACCURATE and self.outputs.forces.ok:  # forces from blocks that may be inaccurate
                self.outputs.forces.status, self.outputs.forces.code = "inaccurate", 5
        return self.outputs


@arguments()
def load(out_dir) -> CompiledEvaluator:
    """Compile (if needed) and load the evaluator generated in ``out_dir``."""
    return CompiledEvaluator(out_dir)
