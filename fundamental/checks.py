"""The one vocabulary of input checks: every public function and every command-line flag passes
its arguments through these before any work.

Each check returns the value in the form the toolkit uses (a float array, a float, an int, a
``Path``) or raises a ``ParameterError`` whose message starts with the parameter's name (a
Python argument such as ``mu`` or a flag such as ``--mu``) and says what was expected and what
was given, with shapes. Nothing is converted silently: booleans are not numbers, complex numbers
are not real, text is not a number, and nothing is broadcast or truncated.

Writing paths are checked by ``fundamental.files`` (the one writer), which builds on these.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import stat
from pathlib import Path

import numpy as np

from .errors import ParameterError

#: the longest count any loop or allocation of the toolkit accepts unless a check says less:
#: beyond it a run would not end or not fit in memory on any machine this runs on
MAX_COUNT = 10**9
#: C identifiers the toolkit writes (evaluator names, file stems) stay well under file-name limits
MAX_IDENTIFIER = 64
MAX_FILE_NAME = 255  # bytes: the limit of every common file system
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

_KINDS = {"b": "booleans", "c": "complex numbers", "U": "text", "S": "bytes", "O": "objects", "M": "dates",
          "m": "time spans", "V": "raw records"}


def _shown(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


#: the deepest nesting of lists ``real_array`` walks for booleans (no array of the toolkit has more)
_MAX_DEPTH = 8
#: seeds are what numpy's generators take without folding: non-negative integers below 2^63
MAX_SEED = 2**63 - 1
#: the largest length (a size, a coordinate) taken: far beyond any object in any unit, and small
#: enough that squares and products of lengths stay finite in double precision
MAX_LENGTH = 1e100
#: a rotation is orthonormal to this (a pose computed in double precision, not an approximate one)
RIGID_TOL = 1e-9


def _no_booleans(value, name: str, depth: int = 0):
    """Refuse a boolean anywhere in nested lists: numpy turns [True, 0.5] into [1.0, 0.5], a
    float array whose dtype no longer shows it."""
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected real numbers, got booleans ({value!r})")
    if isinstance(value, (list, tuple)):
        if depth >= _MAX_DEPTH:
            raise ParameterError(f"{name}: expected an array of real numbers, got lists nested deeper than "
                                 f"{_MAX_DEPTH}")
        for item in value:
            _no_booleans(item, name, depth + 1)


def real_array(value, name: str, shape=None, finite: bool = True, ndim=None) -> np.ndarray:
    """``value`` as a float array of real numbers.

    Args:
        value: nested sequences or an array of real numbers (ints or floats).
        name: the parameter's name, for the message.
        shape: the expected shape, a tuple whose entries are ints or None (any length); None
            checks no shape.
        finite: refuse NaN and infinities.
        ndim: the expected number of dimensions, or a tuple of allowed ones (when ``shape`` is
            not given).

    Raises:
        ParameterError: booleans, complex numbers, text, objects or a ragged nesting; a shape
            other than ``shape``; a non-finite entry (naming its index).
    """
    if isinstance(value, (str, bytes)):
        raise ParameterError(f"{name}: expected real numbers, got text {_shown(value)}")
    if value is None:
        raise ParameterError(f"{name}: expected real numbers, got None")
    _no_booleans(value, name)
    try:
        a = np.asarray(value)
    except (ValueError, TypeError):  # a ragged nesting of lists
        raise ParameterError(f"{name}: expected a rectangular array of real numbers (rows of equal length)") from None
    if a.dtype.kind not in "iuf":
        kind = _KINDS.get(a.dtype.kind, str(a.dtype))
        raise ParameterError(f"{name}: expected real numbers, got {kind} (dtype {a.dtype})")
    a = a.astype(float)
    if shape is not None:
        shape = tuple(shape)
        if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True)):
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
            raise ParameterError(f"{name}: expected shape {want}, got {a.shape}")
    elif ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if a.ndim not in allowed:
            raise ParameterError(f"{name}: expected an array of {' or '.join(map(str, allowed))} dimensions, "
                                 f"got shape {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise ParameterError(f"{name}: non-finite value {a[bad]} at index {bad}")
    return a


def real_scalar(value, name: str, low=None, high=None, low_open: bool = False, high_open: bool = False,
                finite: bool = True) -> float:
    """``value`` as a float in [low, high] (an open end with ``low_open`` / ``high_open``).

    Raises:
        ParameterError: a bool, a complex number, text, an array, NaN or infinity (unless
            ``finite=False``), or a value outside the range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise ParameterError(f"{name}: expected a real number, got {type(value).__name__} {_shown(value)}")
    try:
        x = float(value)
    except OverflowError:  # an int beyond a float's range
        raise ParameterError(f"{name}: expected a finite number, got an integer beyond a float's range") from None
    if math.isnan(x) or (finite and math.isinf(x)):
        raise ParameterError(f"{name}: expected a finite number, got {x}")
    below = low is not None and (x <= low if low_open else x < low)
    above = high is not None and (x >= high if high_open else x > high)
    if below or above:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        interval = f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"
        raise ParameterError(f"{name}: expected a number in {interval}, got {x:g}")
    return x


def positive(value, name: str, high=None) -> float:
    """A finite number > 0 (a stiffness, a size, a step), at most ``high``."""
    return real_scalar(value, name, low=0.0, low_open=True, high=high)


def length(value, name: str) -> float:
    """A length (a radius, a side, a height): a finite real number in (0, ``MAX_LENGTH``]."""
    return positive(value, name, high=MAX_LENGTH)


def point(value, name: str, dims: int = 3) -> np.ndarray:
    """A point of ``dims`` finite coordinates, each at most ``MAX_LENGTH`` in magnitude."""
    p = real_array(value, name, shape=(dims,))
    if np.abs(p).max(initial=0.0) > MAX_LENGTH:
        raise ParameterError(f"{name}: coordinates of at most {MAX_LENGTH:g} in magnitude, got {np.abs(p).max():g}")
    return p


def rigid_transform(value, name: str, atol: float = RIGID_TOL) -> np.ndarray:
    """A 4 x 4 rigid transformation: finite, coordinates at most ``MAX_LENGTH``, a rotation
    orthonormal to ``atol`` with determinant +1 (a reflection would mirror what it places), and
    the last row (0, 0, 0, 1).

    Raises:
        ParameterError: naming ``name``, with the shape or the defect.
    """
    g = real_array(value, name, shape=(4, 4))
    if np.abs(g).max() > MAX_LENGTH:
        raise ParameterError(f"{name}: coordinates of at most {MAX_LENGTH:g} in magnitude, got {np.abs(g).max():g}")
    if np.abs(g[3] - [0.0, 0.0, 0.0, 1.0]).max() > atol:
        raise ParameterError(f"{name}: a rigid transformation ends with the row (0, 0, 0, 1), got {g[3].tolist()}")
    defect = _rotation_defect(g[:3, :3], atol)
    if defect:
        raise ParameterError(f"{name}: {defect}: not a rigid pose")
    return g


def _rotation_defect(R: np.ndarray, atol: float) -> str | None:
    """What keeps the finite 3 x 3 ``R`` from being a rotation (None if nothing): not orthonormal to
    ``atol``, or a reflection (a reflection would turn a right hand into a left one)."""
    off = float(np.abs(R.T @ R - np.eye(3)).max())
    if off > atol:
        return f"the rotation is not orthonormal (R^T R - I off by {off:.1e})"
    if np.linalg.det(R) < 0:
        return "the rotation has determinant -1 (a reflection)"
    return None


def rotation(value, name: str, atol: float = RIGID_TOL) -> np.ndarray:
    """A 3 x 3 rotation matrix: finite, orthonormal to ``atol``, determinant +1 (a reflection would
    turn a right hand into a left one).

    Raises:
        ParameterError: naming ``name``, with the shape or the defect.
    """
    R = real_array(value, name, shape=(3, 3))
    defect = _rotation_defect(R, atol)
    if defect:
        raise ParameterError(f"{name}: {defect}, not a rotation")
    return R


def placement(value, name: str) -> np.ndarray:
    """A rigid placement as a 4 x 4 transformation: a position (3 values) or a rigid transform."""
    g = real_array(value, name, ndim=(1, 2))
    if g.shape == (3,):
        out = np.eye(4)
        out[:3, 3] = point(g, name)
        return out
    if g.shape != (4, 4):
        raise ParameterError(f"{name}: expected a position (3,) or a 4 x 4 rigid transformation, got shape {g.shape}")
    return rigid_transform(g, name)


#: an integer in text: ASCII digits with an optional sign ('²'.isdigit() is True, and int()
#: reads '٣' and '1_0': none of them is a number a user types)
INTEGER_TEXT = re.compile(r"[+-]?[0-9]+")


def number_text(value, name: str, kind=float):
    """The int or float (``kind``) that text spells (the command line's and a sweep's numbers):
    an int only from ASCII digits with an optional sign (``INTEGER_TEXT``), a float only from
    ASCII text without '_' (Python's float() also reads other scripts' digits and digit groups).
    Surrounding blanks are allowed; the value's range is the caller's to check.

    Raises:
        ParameterError: naming ``name``: not text, or text that is not such a number.
    """
    if not isinstance(value, str):
        raise ParameterError(f"{name}: expected text, got {type(value).__name__} {_shown(value)}")
    t = value.strip()
    if kind is int:
        if INTEGER_TEXT.fullmatch(t):
            return int(t)
        raise ParameterError(f"{name}: expected an integer (ASCII digits), got {_shown(value)}")
    if t.isascii() and "_" not in t:
        try:
            return float(t)
        except ValueError:
            pass
    raise ParameterError(f"{name}: expected a number, got {_shown(value)}")


def seed(value, name: str = "seed") -> int:
    """A random generator's seed: an integer from 0 to 2^63 - 1 (a bool or a float is refused)."""
    return count(value, name, least=0, most=MAX_SEED)


def count(value, name: str, least: int = 1, most: int = MAX_COUNT) -> int:
    """``value`` as an int in [least, most]; a bool, a float (even 3.0) or text is refused.

    Raises:
        ParameterError: naming ``name``, the bounds and the value.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}: expected an integer, got {type(value).__name__} {_shown(value)}")
    n = int(value)
    if n < least or n > most:
        raise ParameterError(f"{name}: expected an integer from {least} to {most}, got {n}")
    return n


def flag(value, name: str) -> bool:
    """``value`` as a bool: True or False only (1, 'yes' and None are refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected True or False, got {type(value).__name__} {_shown(value)}")
    return bool(value)


def text(value, name: str, max_len: int = 4096) -> str:
    """``value`` as a non-empty string of at most ``max_len`` characters, without NUL bytes."""
    if not isinstance(value, str):
        raise ParameterError(f"{name}: expected text, got {type(value).__name__} {_shown(value)}")
    if not value.strip():
        raise ParameterError(f"{name}: empty")
    if len(value) > max_len or "\0" in value:
        raise ParameterError(f"{name}: expected at most {max_len} characters without NUL bytes, got {len(value)}")
    return value


def choice(value, name: str, known) -> str:
    """``value`` if it is one of ``known``; else an error listing them, with the closest."""
    import difflib

    known = list(known)
    if not isinstance(value, str) or value not in known:
        close = difflib.get_close_matches(value, known, n=3) if isinstance(value, str) else []
        raise ParameterError(f"{name}: unknown {_shown(value)}; known: {sorted(known)}"
                             + (f" (closest: {close})" if close else ""))
    return value


def identifier(value, name: str, max_len: int = MAX_IDENTIFIER) -> str:
    """A C identifier (a letter, then letters, digits, underscores) of at most ``max_len``."""
    if not isinstance(value, str) or not IDENTIFIER.match(value) or len(value) > max_len:
        raise ParameterError(f"{name}: expected a C identifier (a letter, then letters, digits or _) of at most "
                             f"{max_len} characters, got {_shown(value)}")
    return value


def file_name(value, name: str) -> str:
    """A plain file name: no folder separator, not '.' or '..', at most 255 bytes."""
    if (not isinstance(value, str) or not value or "/" in value or "\0" in value or value in (".", "..")
            or (os.sep != "/" and os.sep in value) or len(value.encode()) > MAX_FILE_NAME):
        raise ParameterError(f"{name}: expected a plain file name of at most {MAX_FILE_NAME} bytes, "
                             f"got {_shown(value)}")
    return value


def path_text(value, name: str) -> Path:
    """``value`` (a str or an ``os.PathLike``) as a ``Path``; empty text and NUL bytes are refused."""
    if isinstance(value, bytes) or not isinstance(value, (str, os.PathLike)):
        raise ParameterError(f"{name}: expected a path, got {type(value).__name__} {_shown(value)}")
    s = os.fspath(value)
    if not isinstance(s, str) or not s.strip() or "\0" in s:
        raise ParameterError(f"{name}: expected a path, got {_shown(value)}")
    return Path(s)


def _kind(mode: int) -> str:
    for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISREG, "a file"), (stat.S_ISLNK, "a symbolic link"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "a special file"


def kind_of(path: Path) -> str | None:
    """What ``path`` is, not following a link ('a file', 'a folder', 'a symbolic link', 'a FIFO',
    ...), or None if it does not exist."""
    path = path_text(path, "path")
    try:
        return _kind(os.lstat(path).st_mode)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise ParameterError(f"{path}: {e.strerror}") from None


def reading_file(value, name: str, max_bytes: int = 1 << 30) -> Path:
    """A file to read: it exists and is a regular file (a link to one is read, a device, FIFO or
    folder is refused), readable, at most ``max_bytes``."""
    p = path_text(value, name)
    try:
        st = os.stat(p)
    except OSError as e:
        raise ParameterError(f"{name} {p}: {e.strerror.lower() if e.strerror else 'cannot be read'}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{name} {p}: is {_kind(st.st_mode)}, not a file")
    if st.st_size > max_bytes:
        raise ParameterError(f"{name} {p}: {st.st_size} bytes, more than the {max_bytes} this reads")
    if not os.access(p, os.R_OK):
        raise ParameterError(f"{name} {p}: not readable")
    return p


def reading_folder(value, name: str) -> Path:
    """A folder to read from: it exists and is a folder (not a link to one)."""
    p = path_text(value, name)
    kind = kind_of(p)
    if kind is None:
        raise ParameterError(f"{name} {p}: does not exist")
    if kind != "a folder":
        raise ParameterError(f"{name} {p}: is {kind}, not a folder")
    return p


#: the largest magnitude a number given to a keyword of the API may have: past it a square or
#: a product of two such numbers overflows double precision, so no result could be trusted
MAX_MAGNITUDE = 1e100


def _number(value, name: str):
    if isinstance(value, (bool, np.bool_, str, bytes, complex, np.complexfloating)):
        raise ParameterError(f"{name}: expected a real number, got {type(value).__name__} {_shown(value)}")
    if isinstance(value, (numbers.Real, np.floating, np.integer)):
        return real_scalar(value, name, -MAX_MAGNITUDE, MAX_MAGNITUDE)
    if isinstance(value, (list, tuple, np.ndarray)):  # a number's place may take a vector or a matrix
        a = real_array(value, name)
        if np.any(np.abs(a) > MAX_MAGNITUDE):
            raise ParameterError(f"{name}: values beyond {MAX_MAGNITUDE:g} in magnitude")
        return value
    raise ParameterError(f"{name}: expected a real number, got {type(value).__name__} {_shown(value)}")


def _by_default(value, name: str, default):
    """The check a parameter's default implies (see ``arguments``)."""
    if isinstance(default, bool):
        return flag(value, name)
    if isinstance(default, (int, float)):
        if value is None:
            raise ParameterError(f"{name}: expected a number, got None")
        return _number(value, name)
    if isinstance(default, str):  # a name, or (where the function says so) a list of names
        if type(value).__module__.startswith("sympy."):  # a size given as a symbol or an expression
            return value
        items = value if isinstance(value, (list, tuple)) else [value]  # a list may be empty (no levels)
        if not all(isinstance(v, str) for v in items):
            raise ParameterError(f"{name}: expected text, got {type(value).__name__} {_shown(value)}")
        if default:
            for v in items:
                text(v, name)
        return value
    if default is None and value is not None:  # many kinds: refuse what none admits
        if isinstance(value, (complex, np.complexfloating)):
            raise ParameterError(f"{name}: expected a real value, got {_shown(value)}")
        if isinstance(value, (float, np.floating)) and not math.isfinite(value):
            raise ParameterError(f"{name}: expected a finite number, got {value}")
    return value


#: what a parameter's name means across the toolkit (names from the theory): the blocks and
#: vectors are finite real arrays; the models are instances of these classes (named, so that this
#: module, at the bottom of the layers, imports none of them)
ARRAY_NAMES = frozenset({"G", "J", "S", "A", "B", "R", "E", "K_q", "K_c", "K_sigma", "C_s", "S_a", "C_a", "S_human",
                         "points", "normal", "v", "direction", "sigma", "q"})
PATH_NAMES = frozenset({"out_dir"})  # not "path": a manifold's Path record goes by that name too
#: a model passed by what it has, not by its class (the force tests hand a namespace for a stance)
DUCK_NAMES = {"stance": ("n_c", "G_b", "contacts")}
TYPE_NAMES = {"system": "BlockSystem", "grasp": "Grasp", "cf": "CanonicalForm", "eqs": "EquilibriumEquations",
              "design": "Design", "params": "dict", "grasp_cf": "CanonicalForm",
              "humanoid_cf": "CanonicalForm"}
_ANNOTATED = {"float": "real", "int": "int", "bool": "bool", "str": "str", "np.ndarray": "array",
              "numpy.ndarray": "array", "dict": "dict"}


def _is(value, type_name: str) -> bool:
    return any(c.__name__ == type_name for c in type(value).__mro__)


def _kind_of_parameter(p, reals, arrays, types, paths=(), has=None) -> tuple:
    """(kind, None allowed) of a parameter: explicit, then a simple annotation, then its default,
    then its theory name."""
    import inspect

    ann = p.annotation if isinstance(p.annotation, str) else getattr(p.annotation, "__name__", "")
    parts = [t.strip() for t in (ann or "").split("|")] if p.annotation is not inspect.Parameter.empty else []
    optional = "None" in parts or p.default is None
    parts = [t for t in parts if t != "None"]
    if p.name in arrays:
        return "array", optional
    if has and p.name in has:
        return ("has", tuple(has[p.name])), optional
    if types and p.name in types:
        return ("type", types[p.name]), optional
    if p.name in reals:
        return "real", optional
    if p.name in paths:
        return "path", optional
    if len(parts) == 1 and parts[0] in _ANNOTATED:
        return _ANNOTATED[parts[0]], optional
    if p.default not in (inspect.Parameter.empty, None):  # the default tells
        return None, optional
    if p.name in TYPE_NAMES:  # a model by its theory name, whatever class an annotation names
        return ("type", TYPE_NAMES[p.name]), optional
    if p.name in DUCK_NAMES:
        return ("has", DUCK_NAMES[p.name]), optional
    if parts:
        return None, optional
    if p.name in ARRAY_NAMES:
        return "array", optional
    if p.name in PATH_NAMES:
        return "path", optional
    return None, optional


def _by_kind(value, name: str, kind, optional: bool):
    if value is None and optional:
        return value
    if kind == "real":
        return real_scalar(value, name, -MAX_MAGNITUDE, MAX_MAGNITUDE)
    if kind == "int":
        return count(value, name, -MAX_COUNT, MAX_COUNT)
    if kind == "bool":
        return flag(value, name)
    if kind == "str":
        return text(value, name)
    if kind == "path":
        path_text(value, name)
        return value
    if kind == "array":
        if isinstance(value, (str, bytes)) or value is None:
            raise ParameterError(f"{name}: expected an array of real numbers, got {_shown(value)}")
        real_array(value, name)
        return value
    if isinstance(kind, tuple) and kind[0] == "has":
        missing = [a for a in kind[1] if not hasattr(value, a)]
        if missing:
            raise ParameterError(f"{name}: expected a {name} (with {', '.join(kind[1])}), got {type(value).__name__} "
                                 f"{_shown(value)}")
        return value
    want = "dict" if kind == "dict" else kind[1]
    if want == "dict" and isinstance(value, dict):
        return value
    if not _is(value, want):
        raise ParameterError(f"{name}: expected a {want}, got {type(value).__name__} {_shown(value)}")
    return value


def arguments(counts: dict | None = None, reals=(), arrays=(), types: dict | None = None, paths=(),
              has: dict | None = None):
    """Decorate a public function so that its arguments pass the vocabulary on every call, the
    refusal naming the parameter, before the function runs.

    By default (the defaults tell): a float default takes a real, finite number of magnitude at
    most ``MAX_MAGNITUDE`` (or a real array, where a number's place takes one), never a bool,
    text, a complex number or None; an int default a count from 0 to ``MAX_COUNT``; a bool default
    True or False only; a text default text (not empty, if the default is not); a None default
    anything but a complex number, NaN or an infinity. Explicitly: ``counts`` (name -> (least,
    most)) integers in that range; ``reals`` int-default names that take any real; ``arrays``
    names of finite real arrays (their shapes are the function's to check); ``paths`` names of
    file paths (text or os.PathLike, not empty); ``types`` (name ->
    a class name) instances of that class; ``has`` (name -> attribute names) a result or a model
    passed by what it has (a figure's analysis, a look-alike of a record). Without those, a parameter's annotation (float, int,
    bool, str, np.ndarray, dict; ``| None`` admits None) or its name (``ARRAY_NAMES``,
    ``TYPE_NAMES``, ``PATH_NAMES``) tells; a class named in an annotation is not enforced, since
    the toolkit passes look-alikes (a generated evaluator's outputs for a ``NumericForm``). On a
    class, its constructor is checked. The contract test (tests/contract) reads ``__checked__``.

    Example:
        >>> @arguments(counts={"steps": (1, 1000)})
        ... def close(radius=1.0, steps=100):
        ...     return radius * steps
        >>> close(radius=float("nan"))
        Traceback (most recent call last):
        ...
        fundamental.errors.ParameterError: radius: expected a finite number, got nan
    """
    import functools
    import inspect

    def wrap(fn):
        sig = inspect.signature(fn)
        spec = dict(counts or {})
        for p in sig.parameters.values():
            if type(p.default) is int and p.name not in reals:  # a seed goes as far as numpy's generators
                spec.setdefault(p.name, (0, MAX_SEED) if p.name == "seed" else (min(0, p.default), MAX_COUNT))
        unknown = (set(spec) | set(reals) | set(arrays) | set(types or {}) | set(paths) | set(has or {})) \
            - set(sig.parameters)
        if unknown:
            raise TypeError(f"arguments: {fn.__qualname__} has no parameters {sorted(unknown)}")
        defaults = {p.name: p.default for p in sig.parameters.values() if p.default is not inspect.Parameter.empty}

        kinds = {p.name: _kind_of_parameter(p, reals, arrays, types, paths, has) for p in sig.parameters.values()}

        def check(name, value):
            if name in spec:
                return count(value, name, *spec[name])
            kind, optional = kinds[name]
            if kind is not None and not (name in defaults and value is defaults[name]):
                return _by_kind(value, name, kind, optional)
            return _by_default(value, name, defaults[name]) if name in defaults else value

        @functools.wraps(fn)
        def checked(*args, **kwargs):
            try:
                bound = sig.bind(*args, **kwargs)
            except TypeError as e:
                raise ParameterError(f"{fn.__name__}: {e}") from None
            for name, value in bound.arguments.items():
                if sig.parameters[name].kind not in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD):
                    bound.arguments[name] = check(name, value)
            return fn(*bound.args, **bound.kwargs)

        checked.__checked__ = {"counts": spec, "reals": tuple(reals), "arrays": tuple(arrays),
                               "types": dict(types or {}), "has": dict(has or {})}
        return checked

    def wrap_any(obj):
        if isinstance(obj, type):  # a class: its constructor is checked (put this above @dataclass)
            obj.__init__ = wrap(obj.__init__)
            return obj
        return wrap(obj)

    return wrap_any


def figure_format(value, name: str) -> str:
    """The format matplotlib writes a figure to ``value`` in, from the file's suffix (no suffix:
    png), before any drawing: 'x.txt' or 'x.docx' is refused here, not by ``savefig`` after the
    work. The suffix is read in any case ('x.PDF' is a PDF).

    Raises:
        ParameterError: naming ``name``: not a path, or a suffix matplotlib cannot write (the
            message lists those it can).
    """
    p = path_text(value, name)
    fmt = p.suffix.lstrip(".").lower() or "png"
    from matplotlib.backend_bases import FigureCanvasBase  # not pyplot: no backend is chosen here

    known = FigureCanvasBase.get_supported_filetypes()
    if fmt not in known:
        raise ParameterError(f"{name} {p}: matplotlib cannot write a figure in the format {fmt!r} (the suffix "
                             f"chooses it); give a file ending in one of {', '.join('.' + k for k in sorted(known))}")
    return fmt


def bounded_array(value, name: str, shape=None, ndim=None, bound: float = MAX_MAGNITUDE) -> np.ndarray:
    """``real_array`` with every entry at most ``bound`` in magnitude (``MAX_MAGNITUDE`` by
    default: a posture, a vector of numbers the API takes, whose squares must stay finite).

    Raises:
        ParameterError: what ``real_array`` refuses, or an entry past ``bound`` (naming its index).
    """
    a = real_array(value, name, shape=shape, ndim=ndim)
    if a.size and np.abs(a).max() > bound:
        bad = tuple(int(i) for i in np.argwhere(np.abs(a) > bound)[0])
        raise ParameterError(f"{name}: values of at most {bound:g} in magnitude, got {a[bad]:g} at index {bad}")
    return a


#: the largest friction coefficient a contact's cone takes (rubber on rubber is about 1; past 10
#: a friction cone is a half-space to half a percent, and a pyramid's facets are nearly parallel)
MAX_CONTACT_FRICTION = 10.0


def friction(value, name: str) -> float:
    """A contact's friction coefficient mu: a finite real number in (0, ``MAX_CONTACT_FRICTION``]
    (no friction is a contact model, ``frictionless``, not a coefficient of 0).

    Raises:
        ParameterError: naming ``name``: a bool, text, NaN, an infinity, a value <= 0 or past
            ``MAX_CONTACT_FRICTION``.
    """
    return real_scalar(value, name, low=0.0, high=MAX_CONTACT_FRICTION, low_open=True)


#: the commands a symbol's LaTeX may use: math alphabets and accents (each takes one argument),
#: Greek letters and a few symbols. An allow-list, not a deny-list: TeX builds a command from
#: characters (``\csname input\endcsname``, ``^^5cinput``, ``\scantokens``), engines and packages
#: add readers (``\pdffiledump``, ``\lstinputlisting``), so no list of what is dangerous is ever
#: complete, while what names a symbol is small and known. All are LaTeX's, amsmath's or amssymb's.
LATEX_ARGUMENT_COMMANDS = frozenset(
    "mathbf mathrm mathit mathsf mathtt mathcal mathfrak mathbb mathnormal boldsymbol operatorname "
    "hat widehat tilde widetilde bar overline underline vec dot ddot check breve acute grave mathring".split())
LATEX_GREEK = frozenset(
    "alpha beta gamma delta epsilon varepsilon zeta eta theta vartheta iota kappa varkappa lambda mu nu xi pi "
    "varpi rho varrho sigma varsigma tau upsilon phi varphi chi psi omega Gamma Delta Theta Lambda Xi Pi Sigma "
    "Upsilon Phi Psi Omega varGamma varDelta varTheta varLambda varXi varPi varSigma varUpsilon varPhi varPsi "
    "varOmega".split())
LATEX_SYMBOL_COMMANDS = LATEX_GREEK | frozenset(
    "prime star ast dagger ddagger ell hbar imath jmath infty nabla partial top bot perp circ bullet "
    "cdot times sharp flat natural aleph Re Im emptyset varnothing".split())
#: commands refused with the reason that they read or write files, run programs or redefine TeX
LATEX_DANGEROUS = re.compile(
    r"input|include|write|openin|openout|read|immediate|catcode|def|let|csname|expandafter|scantokens|special|"
    r"directlua|luaexec|usepackage|RequirePackage|documentclass|newcommand|renewcommand|providecommand|"
    r"lccode|uccode|mathcode|file|ShellEscape|shipout|output|every|newread|newwrite|begin|end|import|verbatim|"
    r"listing|minted|jobname|pdf|latelua|loop|global|aftergroup|afterassignment|lowercase|uppercase")
_LATEX_CHARACTERS = re.compile(r"[A-Za-z0-9 \\{}_^'()\[\]+\-*/,.;:!?|=]*")
_LATEX_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|.", re.S)
MAX_LATEX_SYMBOL = 200  # characters: the longest symbol a paper writes, with its alphabets and accents


def _latex_tokens(value: str, name: str) -> list:
    """The tokens of ``value`` (commands, control symbols, characters), each command allowed."""
    tokens = _LATEX_TOKEN.findall(value)
    for t in tokens:
        if t.startswith("\\") and t[1:] not in LATEX_ARGUMENT_COMMANDS | LATEX_SYMBOL_COMMANDS | {",", ";", ":", "!", " "}:
            if LATEX_DANGEROUS.search(t[1:]):
                raise ParameterError(f"{name}: {t} could read or write files, run programs or redefine TeX; refused")
            others = sorted(LATEX_SYMBOL_COMMANDS - LATEX_GREEK)
            raise ParameterError(f"{name}: {t} is not a command a symbol's LaTeX may use; the allowed are the "
                                 f"alphabets and accents {' '.join(sorted(LATEX_ARGUMENT_COMMANDS))}, the Greek "
                                 f"letters, and {' '.join(others)}")
    return [t for t in tokens if t != " "]


def latex_math(value, name: str, max_len: int = MAX_LATEX_SYMBOL) -> str:
    r"""A symbol in LaTeX math, as a paper writes one (``\mathbf{K}_{\mathrm{c}}``,
    ``\mathcal{C}``, ``\tilde{\sigma}'``), safe to print inside any formula: ASCII letters,
    digits and ``{}_^'()[]+-*/,.;:!?|=``; only the commands ``LATEX_ARGUMENT_COMMANDS`` (each
    with its argument) and ``LATEX_SYMBOL_COMMANDS``; braces balanced; every ``_`` and ``^``
    with its argument, at most one of each per base (TeX refuses a double subscript); at least
    one letter, digit or symbol shown.

    Raises:
        ParameterError: naming ``name``: not text, empty, longer than ``max_len``, a character
            outside that set (``%`` would comment the rest of the formula out, ``$`` and ``&``
            leave math or the alignment, ``^^`` spells any character), unbalanced braces, or a
            command outside the lists (one that reads or writes files or runs programs is named so).
    """
    text(value, name, max_len)
    if not _LATEX_CHARACTERS.fullmatch(value):
        bad = next(c for c in value if not _LATEX_CHARACTERS.fullmatch(c))
        raise ParameterError(f"{name}: the character {bad!r} is not one a symbol's LaTeX may hold (ASCII letters, "
                             "digits, spaces and {}_^'()[]+-*/,.;:!?|= only; write \\kappa for a Greek letter)")
    if "^^" in value:
        raise ParameterError(f"{name}: '^^' spells a character by its code in TeX (^^5c is a backslash); refused")
    tokens = _latex_tokens(value, name)
    groups, i = [(set(), False)], 0  # per open group: the scripts its current base has, whether it is an argument
    while i < len(tokens):
        t, (scripts, _) = tokens[i], groups[-1]
        if t == "{":
            groups.append((set(), i > 0 and (tokens[i - 1] in "_^" or tokens[i - 1][1:] in LATEX_ARGUMENT_COMMANDS)))
        elif t == "}":
            if len(groups) == 1:
                raise ParameterError(f"{name}: unbalanced braces in {_shown(value)} (a '}}' closes nothing)")
            _, argument = groups.pop()
            if not argument:
                groups[-1][0].clear()  # a group of its own is a new base
        elif t in "_^'":
            if t in scripts or (t == "'" and "^" in scripts):
                raise ParameterError(f"{name}: a double {'subscript' if t == '_' else 'superscript'} in "
                                     f"{_shown(value)}; group the base in braces")
            if t != "'" and (i + 1 == len(tokens) or tokens[i + 1] in ("_", "^", "}", "'")):
                raise ParameterError(f"{name}: {t!r} without its argument in {_shown(value)}")
            scripts.add(t)
            if t != "'" and tokens[i + 1] != "{":
                i += 1  # a one-token argument
        else:
            if t[1:] in LATEX_ARGUMENT_COMMANDS and (i + 1 == len(tokens) or tokens[i + 1] in ("_", "^", "}", "'")):
                raise ParameterError(f"{name}: {t} without its argument in {_shown(value)}")
            scripts.clear()
        i += 1
    depth = len(groups) - 1
    if depth:
        raise ParameterError(f"{name}: unbalanced braces in {_shown(value)} ({depth} '{{' not closed)")
    if not any(t.isalnum() or t[1:] in LATEX_SYMBOL_COMMANDS for t in tokens):  # '\,' or '\mathbf{}' alone
        raise ParameterError(f"{name}: {_shown(value)} shows no letter, digit or symbol")
    return value


#: a symbol's name in plain text: a letter, then letters, digits or '_', then primes (the
#: plain-text formulas separate symbols by spaces and operators, so a name holds neither)
SYMBOL_TEXT = re.compile(r"[^\W\d_]\w*'*\Z")


def symbol_text(value, name: str, max_len: int = 64) -> str:
    """A symbol's name in plain-text formulas (``K_c``, ``Kc``, ``κ_c``, ``C'``).

    Raises:
        ParameterError: naming ``name``: not text, empty, longer than ``max_len``, or not a
            letter followed by letters, digits, underscores and primes.
    """
    text(value, name, max_len)
    if not SYMBOL_TEXT.match(value):
        raise ParameterError(f"{name}: expected a symbol's name in plain text (a letter, then letters, digits or _, "
                             f"then primes), got {_shown(value)}")


def _silent(line: str) -> None:
    """The progress of a caller that did not ask for it."""


def progress(value, name: str = "progress"):
    """The one way the toolkit tells the named stages of a long computation: a function that can
    run for seconds takes ``progress=None`` or a callable of one line of text (``print``; the
    command line's prints each line on standard error), and calls it as each stage begins, once
    its arguments are checked, so that a refusal comes before any stage. Returns the callable to
    call: ``value`` itself, or for None one that does nothing (the library prints nothing unless
    asked).

    Raises:
        ParameterError: naming ``name``: anything but None or a callable (True, a number, text),
            or a callable that cannot take one argument (``lambda: None``).

    Example:
        >>> say = progress(print)
        >>> say("pivot order 1 of 4")
        pivot order 1 of 4
        >>> progress(None)("nothing is printed")
        >>> progress(float("nan"))
        Traceback (most recent call last):
        ...
        fundamental.errors.ParameterError: progress: expected None or a callable taking one line of text (print), got float nan
    """
    if value is None:
        return _silent
    if not callable(value):
        raise ParameterError(f"{name}: expected None or a callable taking one line of text (print), got "
                             f"{type(value).__name__} {_shown(value)}")
    import inspect

    try:
        inspect.signature(value).bind("a line")
    except TypeError:  # refused now, not at the first stage, after the work has begun
        raise ParameterError(f"{name}: expected a callable taking one line of text (print), got {_shown(value)}, "
                             f"which cannot take one argument") from None
    except ValueError:  # a builtin without a signature (print has one): taken as it is
        pass
    return value
