"""Verification: every map of a canonical form, evaluated three ways and compared.

* ``symbolic``: the derived expressions (definitions, then maps) on the numbers;
* ``replay``: the same pivot plan run on numpy (GEROME-B's numeric twin);
* the reference: a dense solve of the whole numeric coefficient matrix.

Errors are relative per block, ||A - B||_F / ||B||_F, except for blocks that are numerically
zero (norm below 1e-6 of the instance's largest map, e.g. R_f when n_c = n_w): those are
measured against the largest map norm, so that round-off in an exact cancellation is compared
to the scale of the problem, not to itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..checks import arguments
from ..core import gerome
from ..core.algebra import BlockEvaluator
from ..core.dense import numeric_canonical_form
from ..core.maps import NumericForm
from ..core.params import bind, random_params
from ..core.tolerance import COMPARE_RTOL, block_errors
from ..errors import ParameterError

DEFAULT_TOL = COMPARE_RTOL
#: the most random instances one comparison draws (each a dense solve and every method)
MAX_INSTANCES = 100_000
DEFAULT_SIZES = {6: {"n_c": 9, "n_q": 8, "n_s": 2}, 3: {"n_c": 4, "n_q": 4, "n_s": 2}}


@arguments()
def default_sizes(system) -> dict:
    """Sizes a comparison runs at when none are given: small spatial (or planar) hand sizes,
    and the model's generic sizes for whatever else it has."""
    n_w = system.fixed_sizes.get("n_w", 6)
    sizes = dict(DEFAULT_SIZES.get(n_w, DEFAULT_SIZES[6]))
    if "n_w" not in system.fixed_sizes:
        sizes["n_w"] = 6
    used = {str(s) for s in system.size_symbols()}
    # sizes the table does not know (a whole-body model's n_f, n_h, ...): the model's generic ones
    sizes.update({str(s): v for s, v in system.generic_sizes.items() if str(s) not in sizes})
    return {k: v for k, v in sizes.items() if k in used}


@arguments(has={"a": ("map",), "ref": ("pairs", "map")})  # a NumericForm or a look-alike (generated C's)
def errors(a: NumericForm, ref: NumericForm) -> dict:
    """(out, inp) -> relative error of ``a`` against ``ref`` (``core.tolerance.block_errors``)."""
    pairs = ref.pairs()
    return block_errors({p: a.map(*p) for p in pairs}, {p: ref.map(*p) for p in pairs})


@arguments()
def replayed(cf, params) -> NumericForm:
    """The pivot plan of ``cf`` run again on the numbers (GEROME-B's numeric twin)."""
    sizes, arrays = bind(cf.system, params)
    res = gerome.replay(cf.system, cf.inputs, cf.steps, BlockEvaluator(arrays, sizes))
    return NumericForm(cf.system, cf.inputs, cf.outputs, res.maps, sizes)


@dataclass
class Report:
    """Worst error per block and per method over the instances."""

    title: str
    n: int
    seed: int
    sizes: dict
    tol: float
    worst: dict = field(default_factory=dict)  # method -> {(out, inp): err}

    def add(self, method: str, errs: dict):
        """Fold one instance's errors into the worst per block."""
        w = self.worst.setdefault(method, {})
        for k, v in errs.items():
            w[k] = max(w.get(k, 0.0), v)

    @property
    def worst_error(self) -> float:
        """The worst error over methods, blocks and instances."""
        return max((v for w in self.worst.values() for v in w.values()), default=0.0)

    @property
    def ok(self) -> bool:
        """Whether the worst error is within the tolerance."""
        return self.worst_error <= self.tol

    def table(self, named: dict) -> str:
        """The report as a fixed-width table, one row per block, one column per method."""
        methods = list(self.worst)
        names = {pair: n for n, pair in named.items()}
        head = f"{'block':24s} {'name':34s} " + " ".join(f"{m:>12s}" for m in methods)
        lines = [f"{self.title}: {self.n} random instance(s), seed {self.seed}, sizes "
                 + ", ".join(f"{k}={v}" for k, v in self.sizes.items()),
                 f"worst relative error against the dense numeric solve (tolerance {self.tol:.0e})",
                 head, "-" * len(head)]
        pairs = list(self.worst[methods[0]])
        pairs.sort(key=lambda p: p not in names)
        for p in pairs:
            lines.append(f"{'M[' + p[0] + ', ' + p[1] + ']':24s} {names.get(p, ''):34s} "
                         + " ".join(f"{self.worst[m][p]:12.2e}" for m in methods))
        verdict = "PASS" if self.ok else "FAIL"
        lines.append(f"worst error {self.worst_error:.2e}: {verdict} (tolerance {self.tol:.0e})")
        return "\n".join(lines)


@arguments()
def compare(cf, n: int, seed: int = 0, sizes: dict | None = None, tol: float = DEFAULT_TOL,
            extra: dict | None = None, progress=None) -> Report:
    """Evaluate ``cf`` on ``n`` random admissible instances against the dense solve.

    Args:
        cf: the canonical form.
        n: the number of random instances (at least 1).
        seed: the seed of the instances.
        sizes: sizes overriding ``default_sizes``.
        tol: the tolerance the report's verdict uses.
        extra: method name -> callable ``params -> NumericForm`` (e.g. a compiled evaluator).
        progress: None, or a callable of one line of text told the instances as they begin, the
            first and each further quarter of them (``checks.progress``).

    Returns:
        The Report: worst error per block and method.

    Raises:
        ParameterError: n not an integer from 1 to ``MAX_INSTANCES``, a seed that is not an
            integer in [0, 2^63), a tolerance that is not positive, sizes that are not a dict,
            extra methods that are not callables by name, a progress that is neither None nor
            a callable.
    """
    n = checks.count(n, "n: the number of random instances (at least 1)", least=1, most=MAX_INSTANCES)
    seed = checks.seed(seed, "seed")
    try:
        tol = checks.positive(tol, "tol", high=1.0)
    except ParameterError as e:
        raise ParameterError(f"{e} (the tolerance must be positive, at most 1)") from None
    if sizes is not None and not isinstance(sizes, dict):
        raise ParameterError(f"sizes: expected a dict from size names to integers, got {type(sizes).__name__}")
    if extra is not None and (not isinstance(extra, dict)
                              or not all(isinstance(k, str) and callable(f) for k, f in extra.items())):
        raise ParameterError("extra: expected a dict from method names to callables params -> NumericForm")
    say = checks.progress(progress)
    system = cf.system
    sizes = {**default_sizes(system), **(sizes or {})}  # given sizes override the defaults
    rng = np.random.default_rng(seed)
    report = Report(system.title, n, seed, sizes, tol)
    methods = {"symbolic": cf.evaluate, "replay": lambda p: replayed(cf, p)}
    methods.update(extra or {})
    against = ", ".join(methods)
    for k in range(1, n + 1):
        if k == 1 or 4 * k // n > 4 * (k - 1) // n:  # the first, then a line a quarter: five at most
            say(f"instance {k} of {n}: {against} against the dense solve")
        params = random_params(system, sizes, rng)
        ref = numeric_canonical_form(system, params, cf.inputs)
        for name, method in methods.items():
            report.add(name, errors(method(params), ref))
    return report
