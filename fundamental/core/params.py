"""Numeric parameters of a BlockSystem: validation, size binding, random instances.

``bind`` is the single gate numbers pass before any work: it names the parameter at fault and
the shapes involved, and binds every size symbol (n_c, n_q, ...) from the arrays.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .. import checks
from ..checks import arguments
from ..errors import ParameterError
from .sizes import shape_of, size_values
from .tolerance import SYMMETRY_RTOL, TINY, frobenius


def _dims(p):
    return (p.rows, p.cols)


def bind(system, params: dict) -> tuple[dict, dict]:
    """Validate ``params`` against ``system`` and bind its sizes.

    Returns:
        (sizes, arrays): every size symbol -> int, every parameter name -> float 2-D array.

    Raises:
        ParameterError: a parameter is unknown, missing, not 2-D, of the wrong shape, in size
            conflict with another, non-finite, beyond ``checks.MAX_MAGNITUDE`` in magnitude, or
            (declared SPD) not symmetric positive definite.
    """
    if not isinstance(params, dict):
        raise ParameterError(f"params must be a dict from symbol names to arrays, got {type(params).__name__}")
    expected = system.parameters
    unknown = sorted(set(params) - set(expected))
    missing = sorted(set(expected) - set(params))
    if unknown:
        raise ParameterError(f"unknown parameter(s) {unknown}; {system.title} takes {sorted(expected)}")
    if missing:
        raise ParameterError(f"missing parameter(s) {missing}; {system.title} takes {sorted(expected)}")
    arrays, sizes, source = {}, {}, {}
    for name, p in expected.items():
        a = real_array(params[name], name)
        if a.ndim != 2:
            raise ParameterError(f"{name}: expected a 2-D array of shape {_dims(p)}, got {a.ndim}-D shape {a.shape}")
        for axis, dim in enumerate(_dims(p)):
            dim = sp.sympify(dim)
            got = a.shape[axis]
            if dim.is_Integer:
                if int(dim) != got:
                    raise ParameterError(f"{name}: expected shape {_dims(p)}, got {a.shape}")
            elif dim.is_Symbol:
                if dim in sizes and sizes[dim] != got:
                    first = source[dim]
                    raise ParameterError(
                        f"size conflict on {dim}: {first} {arrays[first].shape} (expected "
                        f"{_dims(expected[first])}) gives {dim} = {sizes[dim]}, but {name} {a.shape} "
                        f"(expected {_dims(p)}) gives {dim} = {got}")
                sizes.setdefault(dim, got)
                source.setdefault(dim, name)
        check_values(name, a, p.structure == "spd")
        arrays[name] = a
    for s in system.size_symbols() - set(sizes):
        raise ParameterError(f"size {s} is not fixed by any parameter of {system.title}")
    for name, p in expected.items():  # compound sizes (n_f + n_h) once every symbol is bound
        if shape_of(p, sizes) != arrays[name].shape:
            raise ParameterError(f"{name}: expected shape {_dims(p)} = {shape_of(p, sizes)}, got {arrays[name].shape}")
    return sizes, arrays


def check_values(name: str, a: np.ndarray, spd: bool):
    """Finite values of magnitude at most ``checks.MAX_MAGNITUDE`` (past it a product of two
    overflows), and for a stiffness (``spd``) a symmetric positive definite matrix: the one check
    of values every numeric path (closed forms, dense solve, generated C) makes."""
    if not np.all(np.isfinite(a)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise ParameterError(f"{name}: non-finite value {a[bad]} at index {bad}")
    if a.size and np.abs(a).max() > checks.MAX_MAGNITUDE:
        bad = tuple(int(i) for i in np.unravel_index(np.argmax(np.abs(a)), a.shape))
        raise ParameterError(f"{name}: value {a[bad]:g} at index {bad} is beyond {checks.MAX_MAGNITUDE:g} in magnitude: "
                             f"no result could be trusted in such units")
    if spd:
        check_spd(name, a)


def check_count(value, what: str, least: int = 1, types=(int, np.integer), most: int = checks.MAX_COUNT) -> int:
    """``value`` as a count from ``least`` to ``most`` (``fundamental.checks.count``; ``types``
    is kept for callers that pass it: floats and booleans are never counts)."""
    return checks.count(value, what, least=least, most=most)


def real_array(value, what: str) -> np.ndarray:
    """A float array from real numbers only (``fundamental.checks.real_array``, non-finite values
    allowed: callers check them with the block named)."""
    return checks.real_array(value, what, finite=False)


def stiffness_matrix(value, n: int, what: str) -> np.ndarray:
    """A stiffness given as a number, n values (a diagonal) or an n x n matrix, checked finite,
    symmetric and positive definite."""
    a = real_array(value, what)
    if a.ndim == 0:
        a = a * np.eye(n)
    elif a.ndim == 1 and a.shape == (n,):
        a = np.diag(a)
    if a.shape != (n, n):
        raise ParameterError(f"{what}: expected a number, {n} values or a {n} x {n} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{what}: non-finite value")
    if np.abs(a).max(initial=0.0) > checks.MAX_MAGNITUDE:  # its products with lengths and forces would overflow
        raise ParameterError(f"{what}: entries of at most {checks.MAX_MAGNITUDE:g} in magnitude, got {np.abs(a).max():g}")
    check_spd(what, a)
    return a


def check_spd(name: str, a: np.ndarray):
    """Refuse a matrix that is not square, symmetric (to ``SYMMETRY_RTOL``) and positive definite."""
    if a.shape[0] != a.shape[1]:
        raise ParameterError(f"{name}: a stiffness must be square (SPD), got shape {a.shape}")
    asym = frobenius(a - a.T) / max(frobenius(a), TINY)
    if asym > SYMMETRY_RTOL:
        raise ParameterError(f"{name}: a stiffness must be symmetric (SPD); relative asymmetry {asym:.2e}")
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        w = np.linalg.eigvalsh(a)
        raise ParameterError(f"{name}: a stiffness must be positive definite; smallest eigenvalue {w[0]:.3g}") from None


#: the most entries a random instance holds (about 0.8 GB of doubles)
MAX_ENTRIES = 10**8


@arguments()
def random_params(system, sizes: dict, rng: np.random.Generator, preload_scale=0.3) -> dict:
    """A random admissible instance of ``system`` at ``sizes``.

    Stiffnesses (SPD parameters) are A A^T / n + I, preload parameters (``Parameter.preload``)
    standard normal times ``preload_scale`` (``deficient`` ones of half rank), every other
    parameter standard normal: generic,
    so that a singular instance has probability zero.

    Args:
        system: the BlockSystem.
        sizes: a value for every size symbol, keyed by symbol or by name.
        rng: the random generator (the instance is a function of its state).
        preload_scale: the scale of the preload terms against unit stiffnesses.

    Returns:
        The ``params`` dict: parameter name -> 2-D array.

    Raises:
        ParameterError: a size is missing, unknown, not a positive integer, or conflicts with a
            size the model fixed.

    Example:
        >>> import fundamental as F
        >>> p = F.random_params(F.models.grasp("elastic"), {"n_c": 6, "n_q": 4}, np.random.default_rng(0))
        >>> p["K_c"].shape
        (6, 6)
    """
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(f"rng: expected a numpy Generator (np.random.default_rng(seed)), got {type(rng).__name__}")
    sizes = size_values(system, sizes)
    shapes = {name: shape_of(p, sizes) for name, p in system.parameters.items()}
    entries = sum(int(r) * int(c) for r, c in shapes.values())
    if entries > MAX_ENTRIES:  # sized before anything is drawn: a huge instance is refused, not a MemoryError
        raise ParameterError(f"sizes: an instance of {entries:.3g} entries ({8 * entries / 2**30:.3g} GiB) is more "
                             f"than the {MAX_ENTRIES:.0e} a random instance is made of")
    out = {}
    for name, p in system.parameters.items():
        r, c = shapes[name]
        if p.structure == "spd":
            a = rng.standard_normal((r, r))
            out[name] = a @ a.T / r + np.eye(r)
        elif p.structure == "deficient":  # generic among the rank-deficient: rank r // 2
            k = r // 2
            out[name] = preload_scale * rng.standard_normal((r, k)) @ rng.standard_normal((k, c))
        elif p.preload:
            out[name] = preload_scale * rng.standard_normal((r, c))
        else:
            out[name] = rng.standard_normal((r, c))
    return out
