"""The factored-expression IR: the form every printer and the C lowering read.

The elimination keeps blocks expanded (a sum of words), which is right for cancellation and
wrong for reading or evaluating. ``factor`` factors them back: the longest common left and right
factors of a sum come out (``K J S - K G^T C G K J S`` becomes ``(I - K G^T C G) K J S``), and
terms sharing a factor are grouped. The result is a tree of ``Prod`` (a coefficient times
factors, each an ``Atom`` or a nested ``Sum``) and ``Sum`` (of ``Prod`` terms).

``render`` walks a tree with a ``Style`` (how an atom, a coefficient and parentheses print);
``text`` is the canonical one-line plain rendering, used by traces, error messages and the
comments of generated C. How a paper shows a formula (LaTeX, line breaks, names of repeated
sub-expressions) belongs to ``fundamental.printing``, so that presentation can change without
changing what the C computes.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..core.expr import Atom, Poly


@dataclass(frozen=True)
class Prod:
    """A coefficient times a product of factors (Atoms and nested Sums)."""
    coeff: object
    factors: tuple  # Atom or Sum


@dataclass(frozen=True)
class Sum:
    """A sum of Prod terms."""
    terms: tuple  # Prod


def _common(words, from_end: bool) -> int:
    """How many leading (or trailing) factors all the words share."""
    shortest = min(len(w) for w in words)
    n = 0
    while n < shortest:
        if len({w[len(w) - 1 - n] if from_end else w[n] for w in words}) != 1:
            break
        n += 1
    return n


def _best_group(terms):
    """Indices of the terms sharing the most valuable common prefix or suffix, or None."""
    best, best_score = None, 0
    # words as tuples of small ints: equal atoms, equal codes, and tuple hashing stays in C
    # (hashing atom tuples called Python's __hash__ a hundred million times on large systems)
    code = {}
    coded = [tuple(code.setdefault(a, len(code)) for a in w) for _, w in terms]
    for from_end in (True, False):
        seen = {}
        for i, w in enumerate(coded):
            for n in range(1, len(w) + 1):
                key = w[len(w) - n:] if from_end else w[:n]
                seen.setdefault(key, []).append(i)
        for key, idx in seen.items():
            score = (len(idx) - 1) * len(key)
            if any(len(terms[i][1]) == len(key) for i in idx):
                score -= 1  # pulling out a whole term leaves an identity behind: worth less
            if 1 < len(idx) < len(terms) and score > best_score:
                best, best_score = idx, score
    return best


def _order(terms):
    return sorted(terms, key=lambda t: (len(t[1]), t[1] == ()))  # stable: identity first by length


def factor(terms) -> Sum | Prod:
    """A factored tree of a list of (coeff, word) terms."""
    terms = _order(terms)
    if len(terms) == 1:
        c, w = terms[0]
        return Prod(c, w)
    words = [w for _, w in terms]
    # Right factors first: (I - K G^T C G) K J S reads as docs/theory does; the left factors
    # of what is left come out in the recursion.
    s = _common(words, from_end=True)
    p = 0 if s else _common(words, from_end=False)
    if p or s:
        inner = [(c, w[p:len(w) - s]) for c, w in _order(terms)]
        # Pull a minus out of a sum that is mostly negative (or leads with a minus), so that
        # the same sub-expression reads the same way wherever it appears.
        neg = [sp.sympify(c).could_extract_minus_sign() for c, _ in inner]
        sign = -1 if 2 * sum(neg) > len(neg) or (2 * sum(neg) == len(neg) and neg[0]) else 1
        if any(w == () and not n for (_, w), n in zip(inner, neg, strict=True)):
            sign = 1  # I - X - Y reads as a paper writes it; -(-I + X + Y) does not
        inner_tree = factor([(c * sign, w) for c, w in inner])
        middle = (inner_tree,)
        if isinstance(inner_tree, Prod):  # a product inside a product needs no parentheses
            sign, middle = sign * inner_tree.coeff, inner_tree.factors
        return Prod(sign, words[0][:p] + middle + words[0][len(words[0]) - s:])
    idx = _best_group(terms)
    if idx is None:
        return Sum(tuple(Prod(c, w) for c, w in terms))
    group = factor([terms[i] for i in idx])
    rest = factor([t for i, t in enumerate(terms) if i not in idx])
    flat = lambda t: t.terms if isinstance(t, Sum) else (t,)  # noqa: E731
    parts = flat(group) + flat(rest)
    return Sum(tuple(sorted(parts, key=lambda t: bool(t.factors))))  # identity first, as I - ...


def _negated(node):
    """-node, with the minus taken into a sum's terms."""
    if isinstance(node, Sum):
        return Sum(tuple(Prod(-t.coeff, t.factors) for t in node.terms))
    return Prod(-node.coeff, node.factors)


def _leads_negative(s: Sum) -> bool:
    neg = [sp.sympify(t.coeff).could_extract_minus_sign() for t in s.terms]
    return neg[0] or 2 * sum(neg) > len(neg)


def normalize(node):
    """No double negation: a negative product with a sum that leads with (or is mostly) minus
    signs takes the minus into that sum, -K (-A + B) -> K (A - B), at every depth."""
    if isinstance(node, Sum):
        return Sum(tuple(normalize(t) for t in node.terms))
    if node is None or not isinstance(node, Prod):
        return node
    factors = tuple(normalize(f) if isinstance(f, Sum) else f for f in node.factors)
    leading = [i for i, f in enumerate(factors) if isinstance(f, Sum) and _leads_negative(f)]
    if sp.sympify(node.coeff).could_extract_minus_sign() and leading:
        i = leading[0]
        factors = factors[:i] + (_negated(factors[i]),) + factors[i + 1:]
        return Prod(-node.coeff, factors)
    return Prod(node.coeff, factors)


def tree(p: Poly):
    """The factored tree of a block (None for a zero block), signs normalized."""
    return normalize(factor([(c, w) for w, c in p.terms.items()])) if not p.is_zero() else None


@dataclass(frozen=True)
class Style:
    """How a tree prints: an atom, a coefficient other than 1 and -1 (with its separator; a unit
    coefficient prints as nothing or a minus in every style), a parenthesized sum."""

    atom: object
    coeff: object
    paren: object


def render(node, style: Style) -> str:
    """A tree (or None: zero) as a string in ``style``."""
    if node is None:
        return "0"
    if isinstance(node, Sum):
        out = ""
        for i, t in enumerate(node.terms):
            s = render(t, style)
            if i == 0:
                out = s
            elif s.startswith("-"):
                out += " - " + s[1:]
            else:
                out += " + " + s
        return out
    parts = [style.atom(f) if isinstance(f, Atom) else style.paren(render(f, style)) for f in node.factors]
    body = " ".join(parts) if parts else "I"
    c = node.coeff
    return ("" if c == 1 else "-" if c == -1 else style.coeff(c)) + body


def _text_atom(a: Atom) -> str:
    sup = "^-T" if (a.T and a.inv) else "^T" if a.T else "^-1" if a.inv else ""
    return a.sym.name + sup


TEXT = Style(_text_atom, lambda c: f"{sp.sstr(c)}*", lambda inner: f"({inner})")


def text(p: Poly) -> str:
    """The canonical one-line plain rendering of a block: ``(I - K G^T C_u G) K J S``."""
    return render(tree(p), TEXT)


def printed_length(p: Poly) -> int:
    """The length of ``text(p)``: how compact a block reads (GEROME-B's choice of pivot order)."""
    return len(text(p))
