"""Exact (SymPy) values given by a user: numbers and SymPy expressions only, never text.

SymPy's ``Matrix`` and ``sympify`` turn a string into an expression by evaluating it as Python;
a matrix entry given as text could therefore run code. Here every entry must already be a number
(integers, rationals, floats) or a SymPy object; text is refused with the field named.
"""

from __future__ import annotations

import numbers

import numpy as np
import sympy as sp

from ..errors import ParameterError


def exact_entry(x, what: str):
    """One entry as a SymPy number or expression (text and other objects refused)."""
    if isinstance(x, (str, bytes)) or isinstance(x, np.str_):
        raise ParameterError(f"{what}: entries must be numbers or SymPy expressions, got the text {x!r} "
                             f"(build symbols with sympy.symbols(...); text is never evaluated)")
    if isinstance(x, (bool, np.bool_)):
        raise ParameterError(f"{what}: entries must be numbers or SymPy expressions, got the boolean {x!r}")
    if isinstance(x, (numbers.Number, np.number)) and not isinstance(x, sp.Basic):
        x = sp.sympify(x, strict=True)
    if not isinstance(x, sp.Basic):
        raise ParameterError(f"{what}: entries must be numbers or SymPy expressions, got {type(x).__name__}")
    if not isinstance(x, sp.Expr):  # sympy.true, a relation (k > 0), a set: no arithmetic takes them
        got = f"the boolean {x}" if isinstance(x, sp.logic.boolalg.Boolean) else f"{x} ({type(x).__name__})"
        raise ParameterError(f"{what}: entries must be numbers or SymPy expressions, got {got}")
    if x.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
        raise ParameterError(f"{what}: entries must be finite real numbers or expressions, got {x}")
    if x.has(sp.I) or x.is_real is False:
        raise ParameterError(f"{what}: entries must be finite real numbers or expressions, got {x}")
    return x


def exact_matrix(value, what: str) -> sp.Matrix:
    """A user's matrix (SymPy Matrix, nested lists or an array) as a SymPy Matrix, entry by entry."""
    if isinstance(value, sp.MatrixBase):
        rows = [[value[i, j] for j in range(value.cols)] for i in range(value.rows)]
    else:
        a = np.asarray(value, dtype=object)
        if a.ndim != 2:
            raise ParameterError(f"{what}: expected a 2-D matrix, got {a.ndim}-D shape {a.shape}")
        rows = a.tolist()
    return sp.Matrix([[exact_entry(x, f"{what}[{i}, {j}]") for j, x in enumerate(r)] for i, r in enumerate(rows)])


def is_exact(value) -> bool:
    """Whether a value asks for exact arithmetic: a SymPy matrix, an integer array, or an object
    array (anything that is not floating point)."""
    if isinstance(value, sp.MatrixBase):
        return True
    a = np.asarray(value) if not isinstance(value, (str, bytes)) else np.asarray([value])
    return a.dtype.kind in "iuOUS"
