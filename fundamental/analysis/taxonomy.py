"""The complete taxonomy of manipulation tasks (docs/theory/tasks.md): every zero / non-zero pattern over
the variables, level by level (object, interface, hand, synergy), pruned where the equations
forbid it, the rest tested for feasibility; drawn as a graph from the object level down (the
"taxonomic labyrinth", ``fundamental.figures.labyrinth``).

Pruning rule (sound for any system): a row cannot vanish if exactly one of its variables is
non-zero and that variable's block is injective (an identity or a declared SPD matrix, up to
sign). It is "in-level" when all the row's variables belong to the levels enumerated so far,
"extra-level" otherwise. Every surviving pattern is tested with ``tasks``.
"""

from __future__ import annotations

import itertools
import sys
from dataclasses import dataclass, field

from .. import checks
from ..checks import arguments
from ..core.expr import from_sympy
from ..core.tolerance import RANK_RTOL
from ..errors import ModelError, ParameterError
from .tasks import SolutionSpace

#: the most patterns a taxonomy may test (each a rank computation on the solution space)
MAX_PATTERNS = 2**20
LEVELS = {"object": ["w_e", "u"], "interface": ["f", "c_h", "c_o"], "hand": ["tau", "q", "q_r"],
          "synergy": ["eta", "sigma", "sigma_r"]}


@dataclass
class Taxonomy:
    """The feasible patterns level by level, the edges between them, and what was pruned or tested."""
    levels: dict  # level -> variables present in this system
    feasible: dict = field(default_factory=dict)  # level -> list of patterns (dict var -> bool nonzero)
    edges: list = field(default_factory=list)  # (level index, parent pattern key, child pattern key)
    pruned: int = 0
    tested: int = 0

    def table(self, level: str) -> str:
        """The distinct feasible patterns of one level as a fixed-width table."""
        names = self.levels[level]
        rows = [" ".join(f"{v:>8s}" for v in names)]
        for pat in unique_patterns(self.feasible[level], names):
            rows.append(" ".join(f"{('not 0' if pat[v] else '0'):>8s}" for v in names))
        return "\n".join(rows)


def _patterns(value, name: str) -> list:
    """A list of patterns (dicts variable -> bool), or rows (dicts variable -> injective)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) \
            or not all(isinstance(p, dict) for p in value):
        raise ParameterError(f"{name}: expected a list of dicts (variable name -> bool), got {type(value).__name__} "
                             f"{value!r:.60}")
    return value


@arguments()
def unique_patterns(patterns, names):
    """The patterns, one per distinct assignment of the variables ``names`` (first kept)."""
    _patterns(patterns, "patterns")
    if isinstance(names, (str, bytes)) or not isinstance(names, (list, tuple)) \
            or not all(isinstance(v, str) for v in names):
        raise ParameterError(f"names: expected a list of variable names, got {type(names).__name__} {names!r:.60}")
    missing = sorted({v for p in patterns for v in names if v not in p})
    if missing:
        raise ParameterError(f"names: {missing} are not variables of the patterns")
    seen, out = set(), []
    for p in patterns:
        key = tuple(p[v] for v in names)
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def _injective_rows(system) -> list:
    """Per row: {variable: block is injective} for the variables it involves."""
    syms = system.syms()
    out = []
    for e in system.equations:
        row = {}
        for (eq, var), block in system.blocks.items():
            if eq != e.name:
                continue
            p = from_sympy(block, syms)
            s = p.single()
            row[var] = s is not None and (s[1] == () or (len(s[1]) == 1 and s[1][0].sym.spd))
        out.append(row)
    return out


@arguments()
def forbidden(pattern: dict, rows: list) -> bool:
    """Some row with all its variables decided has exactly one non-zero variable, injective."""
    for row in _patterns(rows, "rows"):
        if not all(v in pattern for v in row):
            continue
        nonzero = [v for v in row if pattern[v]]
        if len(nonzero) == 1 and row[nonzero[0]]:
            return True
    return False


@arguments()
def taxonomy(system, params: dict, rtol: float = RANK_RTOL, progress: bool = False) -> Taxonomy:
    """The complete taxonomy of ``system`` at ``params``: every zero / non-zero pattern over the
    variables, level by level, pruned by the equations and tested with ``tasks``; ``progress``
    prints a counter on stderr.

    Raises:
        ModelError: a system whose patterns may exceed ``MAX_PATTERNS`` (2 to the number of its
            variables in ``LEVELS``, before pruning), or an argument ``tasks.SolutionSpace`` refuses.
        ParameterError: a progress that is not a bool, or what ``SolutionSpace`` refuses.
    """
    progress = checks.flag(progress, "progress")
    space = SolutionSpace(system, params, rtol)
    present = set(system.variable_names)
    levels = {k: [v for v in vs if v in present] for k, vs in LEVELS.items()}
    levels = {k: vs for k, vs in levels.items() if vs}
    n = sum(len(vs) for vs in levels.values())
    if 2**n > MAX_PATTERNS:
        raise ModelError(f"system: {n} variables make up to 2^{n} patterns, more than the {MAX_PATTERNS} a "
                         f"taxonomy tests")
    rows = _injective_rows(system)
    tax = Taxonomy(levels)
    tax.pruned_patterns = []
    frontier = [{}]
    for depth, (level, names) in enumerate(levels.items()):
        nxt = []
        total = len(frontier) * 2 ** len(names)
        for k, (parent, bits) in enumerate(itertools.product(frontier, itertools.product((False, True),
                                                                                        repeat=len(names)))):
            pattern = dict(parent, **dict(zip(names, bits, strict=True)))
            if progress and k % 64 == 0:
                print(f"\r{level}: {k}/{total} patterns", end="", file=sys.stderr, flush=True)
            if forbidden(pattern, rows):
                tax.pruned += 1
                tax.pruned_patterns.append(pattern)
                continue
            tax.tested += 1
            t = space.task([v for v, nz in pattern.items() if not nz], [v for v, nz in pattern.items() if nz])
            if t.feasible:
                nxt.append(pattern)
                tax.edges.append((depth, key(parent), key(pattern)))
        if progress:
            print(f"\r{level}: {total}/{total} patterns", file=sys.stderr)
        tax.feasible[level] = nxt
        frontier = nxt
    return tax


@arguments()
def key(pattern: dict) -> str:
    """A pattern as a string such as ``w_e0,u+`` (0: zero, +: non-zero)."""
    return ",".join(f"{v}{'+' if nz else '0'}" for v, nz in pattern.items())
