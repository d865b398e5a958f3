"""What a sweep runs: a design over a problem's named parameters, as a list of instances.

A design is a grid (the Cartesian product of each grid axis's values, in the order given),
times ``samples`` random draws of the random axes (uniform on each range) at every grid
point, with the other parameters at their defaults or fixed. Instance ``k`` draws its random
values (and any randomness of the problem itself, such as a random synergy matrix) from
``numpy.random.default_rng([seed, k])``: the table is the same whatever the chunking and the
number of workers.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.params import check_count
from ..errors import ParameterError


def _finite(name: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a number, got {v!r}") from None
    if not math.isfinite(x):
        raise ParameterError(f"{name}: {v!r} is not a finite number")
    return x


def linspace(name: str, start, stop, num) -> tuple:
    """``num`` values from ``start`` to ``stop`` (both included), checked."""
    a, b = _finite(name, start), _finite(name, stop)
    num = check_count(num, f"{name}: the number of values")
    if num > 1 and a == b:
        raise ParameterError(f"{name}: an empty range ({a:g} to {b:g}) with {num} values")
    return tuple(float(x) for x in np.linspace(a, b, int(num)))


@dataclass(frozen=True)
class Design:
    """A sweep design over the parameters of ``problem`` (``sweeps.problems.PROBLEMS``).

    Args:
        problem: the problem's name.
        grid: parameter -> the values it takes (a tuple of numbers, ``linspace`` makes one; for a
            parameter with choices, such as a contact set, a tuple of its names).
        random: parameter -> (low, high), drawn uniformly ``samples`` times per grid point.
        samples: random draws per grid point (1 when there is no random axis).
        seed: the seed of every draw.
        fixed: parameter -> one value for every instance.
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
            for name in getattr(self, kind):
                if name not in spec.parameters:
                    raise ParameterError(f"{kind} parameter {name!r} is not a parameter of {self.problem}; "
                                         f"its parameters are {sorted(spec.parameters)}")
                if name in seen:
                    raise ParameterError(f"parameter {name!r} is both {seen[name]} and {kind}")
                seen[name] = kind
        for name, values in self.grid.items():
            if not isinstance(values, (tuple, list)) or not values:
                raise ParameterError(f"grid parameter {name!r}: no values (an empty range)")
        for name, rng in self.random.items():
            if spec.parameters[name].choices:
                raise ParameterError(f"random parameter {name!r}: takes one of {list(spec.parameters[name].choices)}; "
                                     "sweep it as a grid")
            if not isinstance(rng, (tuple, list)) or len(rng) != 2:
                raise ParameterError(f"random parameter {name!r}: expected (low, high), got {rng!r}")
            lo, hi = (_finite(f"random parameter {name}", v) for v in rng)
            if not lo < hi:
                raise ParameterError(f"random parameter {name!r}: an empty range ({lo:g} to {hi:g})")

        def value(kind, name, v):  # a number, or one of a choice parameter's names (the CLI gives text)
            choices = spec.parameters[name].choices
            if not choices:
                return _finite(f"{kind} parameter {name}", v)
            if v not in choices:
                raise ParameterError(f"{kind} parameter {name}: {v!r} is not one of {list(choices)}")
            return v
        # the values from here on are what the table holds
        object.__setattr__(self, "grid", {k: tuple(value("grid", k, v) for v in vs) for k, vs in self.grid.items()})
        object.__setattr__(self, "random", {k: tuple(float(v) for v in r) for k, r in self.random.items()})
        object.__setattr__(self, "fixed", {k: value("fixed", k, v) for k, v in self.fixed.items()})
        check_count(self.samples, "samples")
        check_count(self.seed, "seed", least=0)

    @property
    def size(self) -> int:
        """How many instances the design holds."""
        return math.prod(len(v) for v in self.grid.values()) * (self.samples if self.random else 1)

    def instances(self, start: int = 0, stop: int | None = None) -> list:
        """Instances ``start`` to ``stop`` (default all): dicts with ``index``, every parameter
        of the problem (defaults filled in) and ``seed`` (the instance's own seed)."""
        from .problems import problem

        defaults = {k: p.default for k, p in problem(self.problem).parameters.items()}
        stop = self.size if stop is None else min(stop, self.size)
        points = list(itertools.product(*self.grid.values())) or [()]
        per_point = self.samples if self.random else 1
        out = []
        for k in range(start, stop):
            values = dict(defaults, **self.fixed, **dict(zip(self.grid, points[k // per_point], strict=True)))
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
