"""GEROME-B: Gauss-Jordan elimination on a block-partitioned matrix (docs/theory/canonical-forms.md).

For each dependent block column in turn: pick a pivot (an unused row whose block in that
column is square and invertible), left-multiply the pivot row by the pivot's inverse, and
subtract the pivot row from every other row that has a block in the column. At the end each
dependent column is an identity in its pivot row and M[k, b] = -(row k's block in input b).

The elimination is algebra-agnostic (see ``algebra``). Which pivot is taken decides how the
result reads, never its value; ``plan`` tries a few pivot policies on the symbolic algebra
(with numeric twins at generic sizes to tell which composite blocks are invertible) and keeps
the most compact result, by a size measure the caller passes in (the printed length, for
``fundamental.canonical_form``; the normal form's own size by default). ``replay`` runs a
recorded plan on any other algebra.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .. import checks
from ..errors import InadmissibleInputs, ModelError, ParameterError, SingularPivot
from .algebra import BlockEvaluator, NumericAlgebra, OverBudget, PairAlgebra, SymbolicAlgebra
from .dense import column_slices, dense
from .expr import Poly
from .params import random_params
from .tolerance import numeric_rank

KIND_RANK = {"identity": 0, "primitive": 1, "composite": 2}

# Pivot policies. The two methods of structural analysis, as preferences between a column's
# kind and a row's role (lower first; 1: defer to the end, deepest column first; 2: only
# when nothing else is left):
# * displacement method: forces are solved from the springs, displacements stay unknown
#   and are eliminated last from the equilibrium rows (Schur complements in q, sigma, u:
#   the grouping of docs/theory/canonical-forms.md with preload);
# * force method: displacements are solved from the springs (stiffness pivots, compliances
#   in view), forces stay unknown (the compliance K of docs/theory/canonical-forms.md without preload).
# Two plain policies follow for systems whose rows carry no roles.
METHODS = {
    "displacement_method": {("force", "constitutive"): 0, ("displacement", "congruence"): 0,
                            ("wrench", "equilibrium"): 0, ("displacement", "equilibrium"): 1},
    "force_method": {("displacement", "constitutive"): 0, ("displacement", "congruence"): 0.5,
                     ("force", "equilibrium"): 0, ("wrench", "equilibrium"): 0,
                     ("force", "congruence"): 1, ("displacement", "equilibrium"): 1},
    "identity_first": {},
    "primitive_first": {},
}
POLICIES = tuple(METHODS)
# A pivot order whose blocks grow past BUDGET_FACTOR times the largest block of the best order
# found so far (and past BUDGET_FLOOR terms) is abandoned: it would not print shorter anyway.
# A term count, not a time limit: the same input always picks the same order.
BUDGET_FACTOR, BUDGET_FLOOR = 50, 5000


@dataclass(frozen=True, eq=False)
class Step:
    """One pivot of an elimination: the column eliminated, the row it was pivoted in, the kind of
    pivot, the pivot block itself (a Poly, or an array on numbers) and, for a composite pivot,
    the named intermediate whose inverse it is."""

    index: int
    column: str
    row: str
    kind: str
    block: object
    named: str = ""

    def line(self, describe=None) -> str:
        """The step as one line of a trace; ``describe`` renders a symbolic pivot block."""
        b = self.block
        what = describe(b) if describe and isinstance(b, Poly) else (
            f"numeric {b.shape[0]}x{b.shape[1]}" if hasattr(b, "shape") else str(b))
        extra = f"  =  {self.named}" if self.named else ""
        return f"{self.index:3d}  column {self.column:8s} row {self.row:22s} {self.kind:10s} {what}{extra}"

    def __str__(self):
        return self.line()


@dataclass
class Result:
    """What an elimination leaves: the pivot steps and the rows reduced to maps."""

    inputs: tuple
    dependents: tuple
    steps: list
    maps: dict  # (output, input) -> element of the algebra (absent = zero)
    policy: str = ""


class Stuck(Exception):
    """No pivot is left for these columns among these rows (the inputs are not admissible)."""
    def __init__(self, columns, rows):
        super().__init__(columns)
        self.columns, self.rows = columns, rows


MAX_GENERIC_SIZE = 64  # generic invertibility is checked on random numbers of these sizes: small is enough


def check_system(system):
    """Refuse anything but a BlockSystem (``fundamental.models``), naming the parameter."""
    from .blocks import BlockSystem

    if not isinstance(system, BlockSystem):
        raise ParameterError(f"system: expected a BlockSystem (fundamental.models.grasp(...), ...), got "
                             f"{type(system).__name__}")
    return system


def check_inputs(system, inputs) -> tuple:
    """Validate an input choice: known, distinct names whose sizes add up to n_cols - n_rows."""
    check_system(system)
    if isinstance(inputs, str):
        raise InadmissibleInputs(f"inputs: expected a non-empty list or tuple of variable names, got the string "
                                 f"{inputs!r:.60}")
    if not (inputs is None or isinstance(inputs, (list, tuple))):
        raise InadmissibleInputs(f"inputs: expected a non-empty list or tuple of variable names, got "
                                 f"{type(inputs).__name__} {inputs!r:.60}")
    inputs = tuple(system.default_inputs if inputs is None else inputs)
    if not inputs:
        raise InadmissibleInputs(f"inputs must be a non-empty sequence of variable names, got {inputs!r}")
    for name in inputs:
        if not isinstance(name, str):
            raise InadmissibleInputs(f"inputs: expected variable names (text), got {type(name).__name__} {name!r:.60}; "
                                     f"{system.title} has {list(system.variable_names)}")
        system.variable(name)
    if len(set(inputs)) != len(inputs):
        raise InadmissibleInputs(f"inputs {inputs} name a variable twice")
    total = sp.expand(sum(system.variable(i).size for i in inputs))
    if sp.expand(total - system.n_inputs) != 0:
        raise InadmissibleInputs(
            f"inputs ({', '.join(inputs)}) have total size {total}, but {system.title} has "
            f"{system.n_inputs} independent variables (columns {system.n_cols}, rows {system.n_rows})")
    return inputs


def _table(system, values):
    """Rows as {column index: element}; ``values`` turns a Poly block into an element."""
    rows = {i: {} for i in range(len(system.equations))}
    for (i, j), p in system.poly_blocks().items():
        rows[i][j] = values(p)
    return rows


def eliminate(system, inputs, algebra, rows, choose) -> Result:
    """Gauss-Jordan on blocks, in place on ``rows`` ({row: {column: element}}).

    ``choose(candidates, rows)`` picks one (column, row, kind) among the candidates each step.
    """
    names = system.variable_names
    dependents = [j for j, n in enumerate(names) if n not in inputs]
    unused = set(rows)
    pivots, steps = {}, []
    remaining = list(dependents)
    while remaining:
        cands = [(k, r, kind) for k in remaining for r in sorted(unused)
                 if k in rows[r] and (kind := algebra.kind(rows[r][k])) is not None]
        if not cands:
            raise Stuck([names[k] for k in remaining], sorted(unused))
        k, r, kind = choose(cands, rows)
        var, row_name = system.variables[k], system.equations[r].name
        pivot = rows[r].pop(k)
        n_defs = len(algebra.definitions)
        if kind != "identity":
            inv = algebra.inverse(pivot, var, row_name)
            rows[r] = {b: algebra.mul(inv, x) for b, x in rows[r].items()}
        named = ""
        if len(algebra.definitions) > n_defs:  # the pivot is (+/-) the inverse of a new name
            d = algebra.definitions[-1]
            named = ("-" if d.sign < 0 else "") + d.sym.name + "^-1"
        steps.append(Step(len(steps) + 1, var.name, row_name, kind,
                          pivot[0] if isinstance(pivot, tuple) else pivot, named))
        for j in list(rows):
            if j == r or k not in rows[j]:
                continue
            c = rows[j].pop(k)
            for b, x in rows[r].items():
                y = algebra.mul(c, x)
                new = algebra.sub(rows[j][b], y) if b in rows[j] else algebra.neg(y)
                if algebra.is_zero(new):
                    rows[j].pop(b, None)
                else:
                    rows[j][b] = new
        unused.discard(r)
        pivots[k] = r
        remaining.remove(k)
    maps = {}
    for k, r in pivots.items():
        for b, x in rows[r].items():
            maps[names[k], names[b]] = algebra.neg(x)
    return Result(tuple(inputs), tuple(names[k] for k in dependents), steps, maps)


def _chooser(policy: str, system):
    prefs = METHODS[policy]
    kind_rank = dict(KIND_RANK, primitive=-1) if policy == "primitive_first" else KIND_RANK

    def choose(cands, rows):
        def key(c):
            k, r, kind = c
            role = system.equations[r].role
            pref = prefs.get((system.variables[k].kind, role), 2 if prefs else 0)
            fill = sum(1 for j in rows if j != r and k in rows[j]) * (len(rows[r]) - 1)
            block = rows[r][k][0]
            size = block.size() if kind == "composite" else 0
            # a symmetric composite pivot is a diagonal Schur complement (a stiffness such as
            # G K G^T): better conditioned and physically named, unlike a cross term G_o K G_b^T
            skew = int(kind == "composite" and block.T().terms != block.terms)
            return (pref, kind_rank[kind], -k if pref == 1 else k, skew, size, fill, r)
        return min(cands, key=key)
    return choose


def twin_values(system, sizes=None, seed=0) -> BlockEvaluator:
    """Random generic numbers at generic sizes, for the pair algebra's numeric half."""
    sizes = {s: v for s, v in (sizes or system.generic_sizes).items()}
    arrays = random_params(system, sizes, np.random.default_rng(seed))
    return BlockEvaluator(arrays, {s: v for s, v in sizes.items()})


def plan(system, inputs=None, generic_sizes=None, policies=None, measure=None,
         progress=None) -> tuple[Result, SymbolicAlgebra]:
    """Run GEROME-B symbolically with each pivot policy; keep the most compact result.

    Args:
        system: the BlockSystem.
        inputs: the input variables (default: the model's).
        generic_sizes: size symbol -> int where generic invertibility is checked on numbers.
        policies: the pivot policies to try (default: all of ``METHODS``).
        measure: the size of a block, ``Poly -> number``, that "compact" is judged by (default:
            ``Poly.size``, the normal form's own count of factors and terms).
        progress: None, or a callable told each pivot order's elimination and measure as it
            begins (``checks.progress``).

    Returns:
        (result, algebra): the winning elimination and its symbolic algebra (definitions).

    Raises:
        InadmissibleInputs: no pivot order exists for these inputs (the message names the block
            columns without a pivot and Phi_D's numeric rank).
        ModelError: an unknown policy.
    """
    measure = measure or Poly.size
    inputs = check_inputs(system, inputs)
    policies = check_policies(policies)
    say = checks.progress(progress)
    ev = twin_values(system, check_generic_sizes(system, generic_sizes))
    best, stuck, budget = None, None, None
    columns = len(system.variables) - len(inputs)
    for k, policy in enumerate(policies, 1):
        order = f"pivot order {k} of {len(policies)} ({policy})"
        say(f"{order}: eliminating {columns} block columns")
        sym = SymbolicAlgebra(system, max_terms=budget)
        rows = _table(system, lambda p: (p, ev(p)))
        try:
            res = eliminate(system, inputs, PairAlgebra(sym), rows, _chooser(policy, system))
        except Stuck as e:
            stuck = stuck or e
            continue
        except OverBudget:  # said: the order ends early, and its measure is not taken
            say(f"{order}: abandoned, a block grew past {budget} terms (it would not print shorter)")
            continue
        n_defs = len(sym.definitions)
        say(f"{order}: factoring its {len(res.maps)} maps and {n_defs} definition{'s' * (n_defs != 1)} to measure "
            "their printed length")
        res.policy = policy
        res.maps = {key: v[0] for key, v in res.maps.items()}
        # The most compact printed form wins, first on what readers look for (definitions and
        # the physically named blocks), then on all maps.
        named = {pair for pair in system.named_blocks.values()}
        size = {key: measure(p) for key, p in res.maps.items()}
        defs = sum(measure(d.block) for d in sym.definitions)
        cost = (defs + sum(v for key, v in size.items() if key in named), sum(size.values()))
        if best is None or cost < best[0]:
            best = (cost, res, sym)
            # later orders may not grow any block far beyond the largest this one needed
            largest = max([len(p.terms) for p in res.maps.values()] + [len(d.block.terms) for d in sym.definitions])
            budget = max(BUDGET_FLOOR, BUDGET_FACTOR * largest)
    if best is None:
        raise _inadmissible(system, inputs, stuck, ev)
    return best[1], best[2]


def check_policies(policies) -> list:
    """The pivot policies to try: None (all of ``METHODS``) or a non-empty list or tuple of their
    names, each once.

    Raises:
        ParameterError: text (one policy is a list of one), another type, an empty list or a
            repeated name.
        ModelError: an unknown policy (as before: the vocabulary of models).
    """
    if policies is None:
        return list(METHODS)
    if not isinstance(policies, (list, tuple)):
        raise ParameterError(f"policies: expected a non-empty list or tuple of pivot policies from {list(METHODS)}, "
                             f"got {type(policies).__name__} {policies!r:.60}")
    if not policies:
        raise ParameterError(f"policies: empty; give at least one of {list(METHODS)} (or None for all)")
    for policy in policies:
        if not isinstance(policy, str) or policy not in METHODS:
            raise ModelError(f"policies: unknown pivot policy {policy!r}; policies are {list(METHODS)}")
    if len(set(policies)) != len(policies):
        raise ParameterError(f"policies: {list(policies)} names a policy twice")
    return list(policies)


def check_generic_sizes(system, generic_sizes) -> dict:
    """The sizes (symbol -> int) of the random generic instance: the model's, with those given
    (keyed by symbol or by name) in their place, each an integer from 1 to ``MAX_GENERIC_SIZE``.

    Raises:
        ParameterError: not a dict, an unknown size, or a value that is not such an integer.
    """
    sizes = dict(system.generic_sizes)
    if generic_sizes is None:
        return sizes
    if not isinstance(generic_sizes, dict):
        raise ParameterError(f"generic_sizes: expected a dict from size names to integers, got "
                             f"{type(generic_sizes).__name__}")
    by_name = {str(s): s for s in system.size_symbols()}
    for key, value in generic_sizes.items():
        if str(key) not in by_name:
            raise ParameterError(f"generic_sizes: unknown size {key!r}; {system.title} has {sorted(by_name)}")
        sizes[by_name[str(key)]] = checks.count(value, f"generic_sizes[{str(key)!r}]", most=MAX_GENERIC_SIZE)
    return sizes


def _inadmissible(system, inputs, stuck: Stuck, ev: BlockEvaluator) -> InadmissibleInputs:
    """Explain a failed elimination: which columns had no pivot, and Phi_D's numeric rank."""
    phi = dense(system, ev)
    cols = column_slices(system, ev.sizes)
    dep = np.hstack([phi[:, cols[v.name]] for v in system.variables if v.name not in inputs])
    rank, n = numeric_rank(dep), dep.shape[1]
    left = ", ".join(system.equations[r].name for r in stuck.rows)
    every = {**system.fixed_sizes, **{str(k): v for k, v in ev.sizes.items()}}
    sizes = ", ".join(f"{k}={v}" for k, v in sorted(every.items()))
    if rank < n:
        return InadmissibleInputs(
            f"inputs ({', '.join(inputs)}) are not admissible: no pivot exists in block column(s) "
            f"{', '.join(stuck.columns)} (rows left: {left}); Phi_D has numeric rank {rank} < {n} "
            f"at generic sizes {sizes}")
    return InadmissibleInputs(
        f"inputs ({', '.join(inputs)}): Phi_D is invertible at generic sizes {sizes}, but no single "
        f"block row offers a square invertible pivot in column(s) {', '.join(stuck.columns)} "
        f"(rows left: {left}); GEROME-B does not combine rows")


def replay(system, inputs, steps, ev: BlockEvaluator) -> Result:
    """Run a recorded pivot plan on numbers (the numeric twin of a symbolic derivation)."""
    index = {v.name: j for j, v in enumerate(system.variables)}
    rindex = {e.name: i for i, e in enumerate(system.equations)}
    done = []

    def singular(s):
        return SingularPivot(f"step {s.index}: pivot block (row {s.row}, column {s.column}) is zero "
                             f"on these numbers", block=(s.row, s.column), rank=0)

    def choose(cands, rows):
        s = steps[len(done)]
        k, r = index[s.column], rindex[s.row]
        if k not in rows[r]:
            raise singular(s)
        done.append(s)
        return (k, r, "identity" if s.kind == "identity" else "composite")
    try:
        return eliminate(system, inputs, NumericAlgebra(), _table(system, ev), choose)
    except Stuck:
        raise singular(steps[len(done)]) from None
