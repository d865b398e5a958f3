"""Names for the sub-expressions a derivation repeats, so that whole-body formulas can be read.

The naming rule: a sum that stands as a factor (in parentheses) in two or more places across
the definitions and maps, and prints at least ``MIN_LENGTH`` characters, is named ``X_1``,
``X_2``, ... and defined once, ``X_1 := U_b + G_bf K_f G_bf^T + G_bh K_h G_bh^T``. A sum and
its negative are the same sub-expression (the use takes the sign). The sum that saves the most
characters is named first, and the count is taken again, so that a sub-expression repeated
only inside a longer repeated one is not named twice. Every definition, of a named
intermediate (``C_u := (...)^-1``) or of a sub-expression, comes after the definitions it uses
(dependency order), and the ``X`` are numbered in that order.

The pass changes how a formula prints, never what it is: each name stands for exactly the sum
it replaces (the tests re-read the printed text and compare it with the dense solve).
"""

from __future__ import annotations

import re
import weakref
from collections import Counter
from dataclasses import dataclass

import sympy as sp

from ..core.expr import Atom, Sym
from ..forms import TEXT, Prod, Sum, render, tree
from ..forms.factor import normalize

MIN_LENGTH = 24     # characters of plain text below which a sum reads better in place than by a name


@dataclass(frozen=True)
class Definition:
    """One printed definition: ``sym := (body)^-1`` (``inverse``) or ``sym := body``."""
    sym: Sym
    body: object
    inverse: bool


def _negated(s: Sum) -> Sum:
    return Sum(tuple(Prod(-t.coeff, t.factors) for t in s.terms))


def _canonical(s: Sum) -> tuple:
    """(the sum with the sign it is named with, +1 or -1): mostly positive, ties by the first term."""
    neg = [sp.sympify(t.coeff).could_extract_minus_sign() for t in s.terms]
    flip = 2 * sum(neg) > len(neg) or (2 * sum(neg) == len(neg) and neg[0])
    return (_negated(s), -1) if flip else (s, 1)


def _factor_sums(node):
    """Every sum that stands as a factor of a product, at any depth."""
    if isinstance(node, Sum):
        for t in node.terms:
            yield from _factor_sums(t)
    elif isinstance(node, Prod):
        for f in node.factors:
            if isinstance(f, Sum):
                yield f
                yield from _factor_sums(f)


def _replace(node, key: Sum, atom: Atom):
    """The tree with every factor equal to ``key`` (or to its negative) replaced by ``atom``."""
    if isinstance(node, Sum):
        return Sum(tuple(_replace(t, key, atom) for t in node.terms))
    if not isinstance(node, Prod):
        return node
    coeff, factors = node.coeff, []
    for f in node.factors:
        if isinstance(f, Sum):
            canon, sign = _canonical(f)
            if canon == key:
                coeff, f = coeff * sign, atom
            else:
                f = _replace(f, key, atom)
        factors.append(f)
    return Prod(coeff, tuple(factors))


def _atoms(node) -> set:
    if isinstance(node, Atom):
        return {node.sym.name}
    if isinstance(node, Sum):
        return set().union(*(_atoms(t) for t in node.terms))
    if isinstance(node, Prod):
        return set().union(set(), *(_atoms(f) for f in node.factors))
    return set()


def _rename(node, names: dict):
    if isinstance(node, Atom):
        return Atom(names[node.sym.name], node.T, node.inv) if node.sym.name in names else node
    if isinstance(node, Sum):
        return Sum(tuple(_rename(t, names) for t in node.terms))
    if isinstance(node, Prod):
        return Prod(node.coeff, tuple(_rename(f, names) for f in node.factors))
    return node


def _head(trees) -> str:
    used = set().union(*(_atoms(t) for t in trees))
    return next(h for h in ("X", "Y", "Z", "W") if not any(re.fullmatch(rf"{h}(_\d+)?", u) for u in used))


def name_repeats(inverses: list, maps: dict) -> tuple[list, dict]:
    """Name the repeated sums of a derivation.

    Args:
        inverses: (Sym, tree) of the named intermediates, ``sym := (tree)^-1``, in order.
        maps: key -> tree (None for a zero map).

    Returns:
        (definitions in dependency order, key -> tree with the names in place).
    """
    head = _head([t for _, t in inverses] + list(maps.values()))
    bodies = {s.name: t for s, t in inverses}
    syms = {s.name: s for s, _ in inverses}
    maps, new = dict(maps), []
    while True:
        trees = list(bodies.values()) + [t for t in maps.values() if t is not None]
        counts = Counter(_canonical(s)[0] for t in trees for s in _factor_sums(t))
        scored = [((n - 1) * len(render(s, TEXT)), s) for s, n in counts.items()
                  if n > 1 and len(render(s, TEXT)) >= MIN_LENGTH]
        if not scored:
            break
        _, key = max(scored, key=lambda x: x[0])
        sym = Sym(f"\0{len(new)}", None, None)  # a provisional name, numbered below
        atom = Atom(sym)
        bodies = {k: _replace(t, key, atom) for k, t in bodies.items()}
        maps = {k: None if t is None else _replace(t, key, atom) for k, t in maps.items()}
        bodies[sym.name], syms[sym.name] = key, sym
        new.append(sym.name)
    order = _dependency_order([s.name for s, _ in inverses] + new, bodies)
    names = {}
    for k, old in enumerate(n for n in order if n in new):
        names[old] = Sym(f"{head}_{k + 1}", None, None, latex=f"{head}_{{{k + 1}}}")
    # a replaced sum takes its sign into the product: normalize again, so no -(-A + B) appears
    definitions = [Definition(names.get(n, syms[n]), normalize(_rename(bodies[n], names)), n not in new)
                   for n in order]
    return definitions, {k: None if t is None else normalize(_rename(t, names)) for k, t in maps.items()}


def _dependency_order(names: list, bodies: dict) -> list:
    """The names, each after every name its body uses (stable: otherwise in the given order)."""
    deps = {n: _atoms(bodies[n]) & set(names) - {n} for n in names}
    done, out = set(), []
    while len(out) < len(names):
        n = next(n for n in names if n not in done and deps[n] <= done)
        done.add(n)
        out.append(n)
    return out


def needed(definitions: list, trees: list) -> list:
    """The definitions the trees use, directly or through other definitions, in order."""
    used = set().union(set(), *(_atoms(t) for t in trees))
    for d in reversed(definitions):  # dependency order: a definition's users come after it
        if d.sym.name in used:
            used |= _atoms(d.body)
    return [d for d in definitions if d.sym.name in used]


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def printed(cf) -> tuple[list, dict]:
    """A derivation's definitions and map trees with its repeated sums named (once per form)."""
    if cf not in _CACHE:
        maps = {(o, i): tree(cf.poly(o, i)) for o in cf.outputs for i in cf.inputs}
        _CACHE[cf] = name_repeats([(d.sym, tree(d.block)) for d in cf.definitions], maps)
    return _CACHE[cf]
