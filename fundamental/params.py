"""Numeric parameters of a BlockSystem: validation, size binding, random instances.

``bind`` is the single gate numbers pass before any work: it names the parameter at fault and
the shapes involved, and binds every size symbol (n_c, n_q, ...) from the arrays.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .errors import ParameterError

SYMMETRY_RTOL = 1e-10


def _dims(p):
    return (p.rows, p.cols)


def bind(system, params: dict) -> tuple[dict, dict]:
    """Validate ``params`` against ``system``; return (sizes: Symbol -> int, arrays)."""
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
        a = np.asarray(params[name], dtype=float)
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
        if not np.all(np.isfinite(a)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
            raise ParameterError(f"{name}: non-finite value {a[bad]} at index {bad}")
        if p.structure == "spd":
            _check_spd(name, a)
        arrays[name] = a
    for s in system.size_symbols() - set(sizes):
        raise ParameterError(f"size {s} is not fixed by any parameter of {system.title}")
    return sizes, arrays


def _check_spd(name: str, a: np.ndarray):
    if a.shape[0] != a.shape[1]:
        raise ParameterError(f"{name}: a stiffness must be square (SPD), got shape {a.shape}")
    asym = np.linalg.norm(a - a.T) / max(np.linalg.norm(a), 1e-300)
    if asym > SYMMETRY_RTOL:
        raise ParameterError(f"{name}: a stiffness must be symmetric (SPD); relative asymmetry {asym:.2e}")
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        w = np.linalg.eigvalsh(a)
        raise ParameterError(f"{name}: a stiffness must be positive definite; smallest eigenvalue {w[0]:.3g}") from None


def size_values(system, sizes: dict) -> dict:
    """Sizes by symbol from a dict keyed by symbol or by name; every size symbol required."""
    by_name = {str(k): v for k, v in sizes.items()}
    out = {}
    for s in system.size_symbols():
        if str(s) not in by_name:
            raise ParameterError(f"size {s} is not given; {system.title} needs "
                                 f"{sorted(str(x) for x in system.size_symbols())}")
        v = by_name[str(s)]
        if not isinstance(v, (int, np.integer)) or v <= 0:
            raise ParameterError(f"size {s} must be a positive integer, got {v!r}")
        out[s] = int(v)
    for name, v in system.fixed_sizes.items():
        if name in by_name and by_name[name] != v:
            raise ParameterError(f"size {name} is fixed to {v} by {system.title}, got {by_name[name]}")
    extra = set(by_name) - {str(s) for s in system.size_symbols()} - set(system.fixed_sizes)
    if extra:
        raise ParameterError(f"unknown size(s) {sorted(extra)}; {system.title} has "
                             f"{sorted(str(x) for x in system.size_symbols())}")
    return out


def shape_of(p, sizes: dict) -> tuple:
    return tuple(int(sp.sympify(d).subs(sizes)) for d in _dims(p))


def random_params(system, sizes: dict, rng: np.random.Generator, preload_scale=0.3) -> dict:
    """A random admissible instance: SPD stiffnesses, generic G, J, S, modest preload terms."""
    sizes = size_values(system, sizes)
    out = {}
    for name, p in system.parameters.items():
        r, c = shape_of(p, sizes)
        if p.structure == "spd":
            a = rng.standard_normal((r, r))
            out[name] = a @ a.T / r + np.eye(r)
        elif name in ("Q", "U", "Sigma", "Q_b", "U_b"):
            out[name] = preload_scale * rng.standard_normal((r, c))
        else:
            out[name] = rng.standard_normal((r, c))
    return out


def parse_sizes(text: str) -> dict:
    """'n_c=9,n_q=8' -> {'n_c': 9, 'n_q': 8} (for the command line)."""
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not value.strip().lstrip("-").isdigit():
            raise ParameterError(f"--sizes: expected name=integer items, got {item!r}")
        out[key.strip()] = int(value)
    return out
