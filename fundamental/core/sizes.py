"""Block sizes: symbols such as n_c, n_q, n_s (or integers a model fixed), and their values.

A size is a SymPy expression in positive integer symbols. Equality of sizes is decided
symbolically (``same_size``); numbers bind them (``dim``, ``size_values``).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .. import checks
from ..errors import FundamentalError, ModelError, ParameterError


def size(value, what: str = "a size"):
    """A size given as a symbol name, a SymPy symbol or a positive integer."""
    if isinstance(value, str):
        return sp.Symbol(value, integer=True, positive=True)
    if isinstance(value, int) and value <= 0:
        raise ModelError(f"size {what} must be a positive integer, got {value}")
    return value


def same_size(a, b) -> bool:
    """True when two (possibly symbolic) sizes are provably equal."""
    return a == b or sp.expand(sp.sympify(a) - sp.sympify(b)) == 0


def dim(expr, sizes: dict) -> int:
    """The integer value of a size expression once its symbols are bound by ``sizes``."""
    return int(sp.sympify(expr).subs(sizes))


def size_values(system, sizes: dict) -> dict:
    """Sizes by symbol from a dict keyed by symbol or by name; every size symbol required."""
    by_name = {str(k): v for k, v in sizes.items()}
    out = {}
    for s in system.size_symbols():
        if str(s) not in by_name:
            raise ParameterError(f"size {s} is not given; {system.title} needs "
                                 f"{sorted(str(x) for x in system.size_symbols())}")
        v = by_name[str(s)]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v <= 0:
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
    """The integer shape of a parameter (anything with ``rows`` and ``cols``) at ``sizes``."""
    return tuple(dim(d, sizes) for d in (p.rows, p.cols))


#: the largest integer block size a model takes: a dense block of 10^5 x 10^5 doubles is 80 GB,
#: beyond any machine this runs on (symbolic sizes have no bound: they are bound to numbers later)
MAX_SIZE = 10**5


def block_size(value, what: str):
    """A block size: a positive integer up to ``MAX_SIZE``, a symbol name (an identifier such as
    ``n_c``; text that is a number is refused), or a SymPy integer, symbol or expression that is
    not provably non-positive or non-integer.

    Raises:
        ModelError: starting with ``what``; a bool, a float, a complex number, None, a list, text
            that is not an identifier, a SymPy number that is not a positive integer.
    """
    if isinstance(value, str):
        try:
            checks.identifier(value, what)
        except FundamentalError:
            raise ModelError(f"{what}: a size given as text is a symbol name (a letter, then letters, digits or _), "
                             f"got {value!r}") from None
        return sp.Symbol(value, integer=True, positive=True)
    if isinstance(value, (sp.Integer, np.integer)) and not isinstance(value, np.bool_):
        value = int(value)
    if isinstance(value, (int, sp.Basic)) and not isinstance(value, bool):
        if isinstance(value, int):
            if not 1 <= value <= MAX_SIZE:
                raise ModelError(f"{what}: size {what.split()[0]} must be a positive integer up to {MAX_SIZE}, "
                                 f"got {value}")
            return value
        if isinstance(value, sp.Expr) and value.free_symbols and value.is_integer is not False \
                and value.is_positive is not False:
            return value
    raise ModelError(f"{what}: size {what.split()[0]} must be a positive integer up to {MAX_SIZE}, a symbol name or "
                     f"a SymPy size expression, got {type(value).__name__} {value!r}")
