"""What a sweep runs: a design over a problem's named parameters, as a list of instances.

A design is a grid (the Cartesian product of each grid axis's values, in the order given),
times ``samples`` random draws of the random axes (uniform on each range) at every grid
point, with the other parameters at their defaults or fixed. Instance ``k`` draws its random
values (and any randomness of the problem itself, such as a random synergy matrix) from
``numpy.random.default_rng([seed, k])``: the table is the same whatever the chunking and the
number of workers.

Bounds, checked when the design is made (before anything is allocated from its size):

* a grid axis holds at most ``MAX_AXIS`` (10^6) values, ``linspace`` included;
* ``samples`` is at most ``checks.MAX_COUNT`` (10^9), ``seed`` in numpy's range 0 .. 2^32 - 1;
* the number of instances is computed from the axes' lengths, never by listing them, and
  instance ``k`` is found from ``k`` alone: a design of 10^12 instances costs nothing until it
  is run, and ``fundamental.sweeps.sweep`` refuses one above its ``max_instances`` (default
  ``MAX_INSTANCES``, 10^6) before anything is written.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ParameterError

#: the most values one grid axis holds (a tuple of 10^6 floats is about 32 MB)
MAX_AXIS = 10**6
#: the default largest design ``sweep`` runs (its ``max_instances``): a table of about 10^6 rows
MAX_INSTANCES = 10**6
#: the largest seed: numpy's legacy range (what ``fundamental sweep --seed`` accepts)
MAX_SEED = 2**32 - 1
#: the most instances ``Design.instances`` lists at once (a sweep asks for one chunk at a time)
MAX_LISTED = MAX_INSTANCES


def _number(name: str, v) -> float:
    """A finite real number; a bool, a complex number, text (even "100": the command line reads
    its text into numbers itself, the API converts nothing) or NaN / infinity is refused."""
    if isinstance(v, (str, bytes)):
        raise ParameterError(f"{name}: expected a number, got text {v!r} (give the number itself)")
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 2**1023:  # float() would overflow
        raise ParameterError(f"{name}: an integer of {len(str(abs(v)))} digits is not a finite number "
                             "(beyond a float's range)")
    try:
        return checks.real_scalar(v, name)
    except ParameterError as e:
        if "finite" in str(e):
            raise ParameterError(f"{name}: {v!r} is not a finite number") from None
        raise ParameterError(f"{name}: expected a number, got {type(v).__name__} {v!r}") from None


@arguments()
def linspace(name: str, start, stop, num) -> tuple:
    """``num`` values from ``start`` to ``stop`` (both included), checked.

    Raises:
        ParameterError: naming ``name``: a bound that is not a finite number, ``num`` not an
            integer from 1 to ``MAX_AXIS``, or several values of an empty range.
    """
    a, b = _number(f"{name} start", start), _number(f"{name} stop", stop)
    num = checks.count(num, f"{name}: the number of values", most=MAX_AXIS)  # before any allocation
    if num > 1 and a == b:
        raise ParameterError(f"{name}: an empty range ({a:g} to {b:g}) with {num} values")
    if not math.isfinite(b - a):  # the steps would overflow
        raise ParameterError(f"{name}: the range {a:g} to {b:g} is wider than a float holds")
    return tuple(float(x) for x in np.linspace(a, b, num))


def _mapping(value, kind: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise ParameterError(f"{kind}: expected a mapping of parameter names, got {type(value).__name__}")
    return value


@arguments()
@dataclass(frozen=True)
class Design:
    """A sweep design over the parameters of ``problem`` (``sweeps.problems.PROBLEMS``).

    Args:
        problem: the problem's name.
        grid: parameter -> the values it takes (a tuple or list of at most ``MAX_AXIS``
            numbers, ``linspace`` makes one; for a parameter with choices, such as a contact
            set, a tuple of its names).
        random: parameter -> (low, high), drawn uniformly ``samples`` times per grid point.
        samples: random draws per grid point (1 when there is no random axis), at most 10^9.
        seed: the seed of every draw, 0 .. 2^32 - 1.
        fixed: parameter -> one value for every instance.

    Raises:
        ParameterError: naming the parameter: an unknown problem or parameter, a parameter on
            two axes, an empty or over-long axis, a value that is not a finite number (text
            such as "100", a bool or a complex number included; or not one of a choice
            parameter's names), an empty random range, ``samples`` or ``seed`` out of range,
            or ``samples`` above 1 without a random axis.
    """

    problem: str
    grid: dict = field(default_factory=dict)
    random: dict = field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    fixed: dict = field(default_factory=dict)

    def __post_init__(self):
        from .problems import problem

        spec = problem(self.problem)
        seen = {}
        for kind in ("grid", "random", "fixed"):
            for name in _mapping(getattr(self, kind), kind):
                if name not in spec.parameters:
                    raise ParameterError(f"{kind} parameter {name!r} is not a parameter of {self.problem}; "
                                         f"its parameters are {sorted(spec.parameters)}")
                if name in seen:
                    raise ParameterError(f"parameter {name!r} is both {seen[name]} and {kind}")
                seen[name] = kind
        for name, values in self.grid.items():
            if not isinstance(values, (tuple, list)) or not values:
                raise ParameterError(f"grid parameter {name!r}: no values (an empty range)"
                                     if isinstance(values, (tuple, list)) else
                                     f"grid parameter {name!r}: expected a tuple or list of values, "
                                     f"got {type(values).__name__}")
            if len(values) > MAX_AXIS:  # before a value is converted
                raise ParameterError(f"grid parameter {name!r}: {len(values)} values, more than the "
                                     f"{MAX_AXIS} an axis holds")
        for name, rng in self.random.items():
            if spec.parameters[name].choices:
                raise ParameterError(f"random parameter {name!r}: takes one of {list(spec.parameters[name].choices)}; "
                                     "sweep it as a grid")
            if not isinstance(rng, (tuple, list)) or len(rng) != 2:
                raise ParameterError(f"random parameter {name!r}: expected (low, high), got {checks._shown(rng)}")
            lo, hi = (spec.parameters[name].check(f"random parameter {name}", _number(f"random parameter {name}", v))
                      for v in rng)
            if not lo < hi:
                raise ParameterError(f"random parameter {name!r}: an empty range ({lo:g} to {hi:g})")
            if not math.isfinite(hi - lo):  # numpy's uniform draw would overflow
                raise ParameterError(f"random parameter {name!r}: the range {lo:g} to {hi:g} is wider than a float holds")

        def value(kind, name, v):  # a number, or one of a choice parameter's names (the CLI gives text)
            choices = spec.parameters[name].choices
            if not choices:
                return spec.parameters[name].check(f"{kind} parameter {name}", _number(f"{kind} parameter {name}", v))
            if not isinstance(v, str) or v not in choices:
                raise ParameterError(f"{kind} parameter {name}: {checks._shown(v)} is not one of {list(choices)}")
            return v
        # the values from here on are what the table holds
        object.__setattr__(self, "grid", {k: tuple(value("grid", k, v) for v in vs) for k, vs in self.grid.items()})
        object.__setattr__(self, "random", {k: tuple(_number(f"random parameter {k}", v) for v in r)
                                            for k, r in self.random.items()})
        object.__setattr__(self, "fixed", {k: value("fixed", k, v) for k, v in self.fixed.items()})
        object.__setattr__(self, "samples", checks.count(self.samples, "samples"))
        object.__setattr__(self, "seed", checks.count(self.seed, "seed", least=0, most=MAX_SEED))
        if self.samples > 1 and not self.random:  # it would be ignored: the design would not be what was asked
            raise ParameterError(f"samples {self.samples}: draws per grid point of the random axes, and the design "
                                 "has no random axis; give one or leave samples at 1")

    @property
    def size(self) -> int:
        """How many instances the design holds (from the axes' lengths: nothing is listed)."""
        return math.prod(len(v) for v in self.grid.values()) * (self.samples if self.random else 1)

    def point(self, k: int) -> dict:
        """Grid parameter -> value of instance ``k`` (the last axis varies fastest).

        Raises:
            ParameterError: ``k`` not an integer from 0 to ``size - 1`` (a negative index or one
                past the end would wrap around to another instance's values).
        """
        k = checks.count(k, "k", least=0, most=self.size - 1)
        p = k // (self.samples if self.random else 1)
        values = {}
        for name in reversed(list(self.grid)):
            axis = self.grid[name]
            p, i = divmod(p, len(axis))
            values[name] = axis[i]
        return {name: values[name] for name in self.grid}

    def instances(self, start: int = 0, stop: int | None = None) -> list:
        """Instances ``start`` to ``stop`` (default all): dicts with ``index``, every parameter
        of the problem (defaults filled in) and ``seed`` (the instance's own seed).

        Raises:
            ParameterError: ``start`` / ``stop`` not integers with 0 <= start <= stop <= size,
                or more than ``MAX_LISTED`` instances at once.
        """
        from .problems import problem

        size = self.size
        start = checks.count(start, "start", least=0, most=size)
        stop = size if stop is None else checks.count(stop, "stop", least=start, most=size)
        if stop - start > MAX_LISTED:
            raise ParameterError(f"stop: {stop - start} instances at once, more than the {MAX_LISTED} listed at a time; "
                                 "ask for them in ranges")
        defaults = {k: p.default for k, p in problem(self.problem).parameters.items()}
        out = []
        for k in range(start, stop):
            values = dict(defaults, **self.fixed, **self.point(k))
            rng = np.random.default_rng([self.seed, k])
            for name, (lo, hi) in self.random.items():
                values[name] = float(rng.uniform(float(lo), float(hi)))
            out.append({"index": k, **values, "seed": [self.seed, k]})
        return out

    def spec(self) -> dict:
        """The design as JSON-ready data (what ``sweep.json`` records, to resume against)."""
        return {"problem": self.problem, "grid": {k: list(v) for k, v in self.grid.items()},
                "random": {k: list(v) for k, v in self.random.items()}, "samples": int(self.samples),
                "seed": int(self.seed), "fixed": dict(self.fixed)}

    def digest(self) -> str:
        """A short hash of the design: a resumed sweep must be the same sweep."""
        return hashlib.sha256(json.dumps(self.spec(), sort_keys=True).encode()).hexdigest()[:16]
