"""Input checks the analyses, the robots and the studies share, on top of ``fundamental.checks``.

``reals`` is ``checks.real_array`` that also refuses a boolean inside nested lists: numpy turns
``[True, 0.5]`` into ``[1.0, 0.5]`` (a float array) before ``checks.real_array`` sees a dtype,
so a boolean mixed with numbers would pass it as a one. ``pose`` is a rigid placement (a position
or a 4 x 4 transformation), ``seed`` a random generator's seed.
"""

from __future__ import annotations

import numpy as np

from .. import checks
from ..errors import ParameterError

#: the largest nesting ``reals`` walks looking for booleans (deeper is refused: no array here has it)
_MAX_DEPTH = 8
#: seeds are what numpy's generators take without folding: non-negative integers below 2^63
MAX_SEED = 2**63 - 1
#: the largest length (a size, a coordinate) taken: far beyond any object in any unit, and small
#: enough that squares and products of lengths stay finite in double precision
MAX_LENGTH = 1e100
#: a rotation is orthonormal to this (a pose computed in double precision, not an approximate one)
ROTATION_ATOL = 1e-9


def _booleans(value, name: str, depth: int = 0):
    if isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected real numbers, got the boolean {value!r}")
    if isinstance(value, (list, tuple)):
        if depth >= _MAX_DEPTH:
            raise ParameterError(f"{name}: expected an array of real numbers, got lists nested deeper than "
                                 f"{_MAX_DEPTH}")
        for item in value:
            _booleans(item, name, depth + 1)
    elif isinstance(value, np.ndarray) and value.dtype == object:
        for item in value.ravel():
            _booleans(item, name, depth + 1)


def reals(value, name: str, shape=None, finite: bool = True, ndim=None) -> np.ndarray:
    """``checks.real_array``, refusing booleans also when mixed with numbers in nested lists.

    Raises:
        ParameterError: naming ``name``: a boolean anywhere, complex numbers, text, objects, a
            ragged nesting, a shape other than ``shape``, a non-finite entry.
    """
    if value is None:
        raise ParameterError(f"{name}: expected real numbers, got None")
    _booleans(value, name)
    return checks.real_array(value, name, shape=shape, finite=finite, ndim=ndim)


def pose(value, name: str) -> np.ndarray:
    """A rigid placement as a 4 x 4 transformation: a position (3 values) or a 4 x 4 matrix whose
    rotation is orthonormal with determinant +1 and whose last row is (0, 0, 0, 1).

    Raises:
        ParameterError: naming ``name``, with the shape or the defect.
    """
    g = reals(value, name, ndim=(1, 2))
    if np.abs(g).max(initial=0.0) > MAX_LENGTH:
        raise ParameterError(f"{name}: coordinates of at most {MAX_LENGTH:g} in magnitude, got {np.abs(g).max():g}")
    if g.shape == (3,):
        out = np.eye(4)
        out[:3, 3] = g
        return out
    if g.shape != (4, 4):
        raise ParameterError(f"{name}: expected a position (3,) or a 4 x 4 rigid transformation, got shape {g.shape}")
    R = g[:3, :3]
    if (not np.allclose(R @ R.T, np.eye(3), atol=ROTATION_ATOL) or np.linalg.det(R) < 0
            or not np.array_equal(g[3], [0.0, 0.0, 0.0, 1.0])):
        raise ParameterError(f"{name}: a 4 x 4 rigid transformation has an orthonormal rotation of determinant +1 "
                             f"(a reflection would mirror what it places) and the last row (0, 0, 0, 1)")
    return g


def length(value, name: str) -> float:
    """A length (a radius, a side, a height): a finite real number in (0, ``MAX_LENGTH``]."""
    return checks.positive(value, name, high=MAX_LENGTH)


def point(value, name: str, dims: int = 3) -> np.ndarray:
    """A point of ``dims`` finite coordinates, each at most ``MAX_LENGTH`` in magnitude."""
    p = reals(value, name, shape=(dims,))
    if np.abs(p).max() > MAX_LENGTH:
        raise ParameterError(f"{name}: coordinates of at most {MAX_LENGTH:g} in magnitude, got {np.abs(p).max():g}")
    return p


def seed(value, name: str = "seed") -> int:
    """A random generator's seed: an integer from 0 to 2^63 - 1 (a bool or a float is refused)."""
    return checks.count(value, name, least=0, most=MAX_SEED)
