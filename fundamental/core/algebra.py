"""The algebras GEROME-B runs on: symbolic (Poly over matrix symbols), numeric (numpy), and
the pair of both that the pivot planner uses.

An algebra answers what the elimination asks of a block: multiply, subtract, negate, is it zero,
what kind of pivot is it (``identity``, ``primitive`` = a word of declared-invertible symbols,
``composite`` = anything else square and invertible, ``None`` = not a pivot), and its inverse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .expr import Atom, Poly, Sym, is_spd
from .linalg import Factorization
from .sizes import dim, same_size
from .tolerance import numeric_rank


class BlockEvaluator:
    """Numeric values of Polys, given arrays for the symbols.

    An inverse is never formed: an inverted atom (a stiffness K^-1) and a named intermediate
    (C := X^-1, registered with ``define``) are ``Factorization``s, and a word is evaluated right
    to left, each inverse a solve on what stands to its right.

    Args:
        arrays: symbol name -> ndarray (the parameters).
        sizes: size symbol -> int.
    """

    def __init__(self, arrays: dict, sizes: dict):
        self.arrays = dict(arrays)  # Sym name -> ndarray
        self.sizes = sizes
        self.factors, self._dims = {}, {}
        # word suffix -> its array: the maps of a whole-body form share long suffixes (the humanoid
        # with a box: 25,202 solves without this, 1 s of 3 s), and each is computed as before
        self._suffixes = {}

    def define(self, name: str, factor: Factorization):
        """Register the named intermediate ``name`` := (factored block)^-1."""
        self.factors[name] = factor
        self._suffixes.clear()  # a suffix through ``name`` now means a solve

    def _factor(self, name: str) -> Factorization:
        if name not in self.factors:
            self.factors[name] = Factorization(self.arrays[name], f"the inverse of {name}", name)
        return self.factors[name]

    def _solves(self, a: Atom) -> bool:
        """Whether the atom acts by a solve: an inverse, or a named intermediate (itself one)."""
        return a.inv != (a.sym.name in self.factors and a.sym.name not in self.arrays)

    def atom(self, a: Atom) -> np.ndarray:
        """The array of an atom that is not a solve (a parameter, or a named block's own matrix)."""
        x = self.factors[a.sym.name].a if a.sym.name not in self.arrays else self.arrays[a.sym.name]
        return x.T if a.T else x

    def apply(self, a: Atom, right: np.ndarray) -> np.ndarray:
        """The atom times ``right``."""
        if self._solves(a):
            return self._factor(a.sym.name).solve(right, transpose=a.T)
        return self.atom(a) @ right

    def dim(self, expr) -> int:
        """A size as an integer; cached, since SymPy substitution costs more than the product."""
        if expr not in self._dims:
            self._dims[expr] = dim(expr, self.sizes)
        return self._dims[expr]

    def __call__(self, p: Poly) -> np.ndarray:
        """The array of a Poly: the sum of its scaled words, each evaluated right to left."""
        out = np.zeros((self.dim(p.rows), self.dim(p.cols)))
        for w, c in p.terms.items():
            c = float(c)
            if not w:
                out += c * np.eye(out.shape[0])
                continue
            out += c * self._word(w)
        return out

    def _word(self, w: tuple) -> np.ndarray:
        """The product of a word, right to left, from its longest suffix already computed."""
        k = 0
        while k < len(w) and w[k:] not in self._suffixes:
            k += 1
        if k == len(w):  # none: begin with the last atom
            last, k = w[-1], len(w) - 1
            acc = self.apply(last, np.eye(self.dim(last.shape[1]))) if self._solves(last) else self.atom(last)
            self._suffixes[w[k:]] = acc
        else:
            acc = self._suffixes[w[k:]]
        for i in range(k - 1, -1, -1):
            acc = self.apply(w[i], acc)
            self._suffixes[w[i:]] = acc
        return acc


@dataclass
class Definition:
    """A named intermediate: ``sym := block^{-1}``, the inverse of a composite pivot block."""

    sym: Sym
    block: Poly
    column: str
    row: str
    sign: int = 1  # the pivot block was sign * block


class OverBudget(Exception):
    """A block grew past the algebra's term budget: this pivot order is swelling."""


class SymbolicAlgebra:
    """Blocks are Polys; a composite pivot gets a name and a definition line. ``max_terms``
    stops an elimination whose blocks swell (``gerome.plan`` sets it from the best order found
    so far, so that a hopeless order is abandoned instead of running for minutes)."""

    def __init__(self, system, max_terms=None):
        self.pivot_names = system.pivot_names
        self.taken = set(system.parameters)
        self.definitions: list[Definition] = []
        self.max_terms = max_terms

    def _budget(self, p):
        if self.max_terms is not None and len(p.terms) > self.max_terms:
            raise OverBudget(f"a block of {len(p.terms)} terms")
        return p

    def mul(self, a, b):
        """The product a b."""
        return self._budget(a @ b)

    def sub(self, a, b):
        """The difference a - b."""
        return self._budget(a - b)

    def neg(self, a):
        """The negation -a."""
        return -a

    def is_zero(self, a):
        """Whether a is (structurally) zero."""
        return a.is_zero()

    def kind(self, a):
        """The pivot kind of a block: identity, primitive, composite, or None (not a pivot)."""
        if not same_size(a.rows, a.cols):
            return None
        s = a.single()
        if s is not None and s[1] == ():
            return "identity"
        if a.word_inverse() is not None:
            return "primitive"
        return "composite"

    def _name(self, var) -> tuple[str, str]:
        base = self.pivot_names.get(var.name) or (("C_" if var.kind == "displacement" else "K_") + var.name)
        name, k = base, 2
        while name in self.taken:
            name, k = f"{base}{k}", k + 1
        self.taken.add(name)
        head, _, sub = name.partition("_")
        latex = head if not sub else f"{head}_{{{sp.latex(sp.Symbol(sub))}}}"
        return name, latex

    def inverse(self, a, var, row: str):
        """The inverse of pivot block ``a`` (column ``var``, row ``row``)."""
        inv = a.word_inverse()
        if inv is not None:
            return inv
        # Name the inverse of the block with its sign taken out, so definitions read positively.
        negative = sum(1 for c in a.terms.values() if c.could_extract_minus_sign())
        sign = -1 if 2 * negative > len(a.terms) else 1
        block = a.scale(sign)
        name, latex = self._name(var)
        symmetric = block.T().terms == block.terms
        sym = Sym(name, a.rows, a.cols, symmetric=symmetric, invertible=True, spd=is_spd(block), latex=latex)
        self.definitions.append(Definition(sym, block, var.name, row, sign))
        return Poly.atom(Atom(sym), sign)


class NumericAlgebra:
    """Blocks are numpy arrays; a singular pivot raises SingularPivot naming the block."""

    definitions = ()

    def mul(self, a, b):
        """The product a b."""
        return a @ b

    def sub(self, a, b):
        """The difference a - b."""
        return a - b

    def neg(self, a):
        """The negation -a."""
        return -a

    def is_zero(self, a):
        """Whether a is (structurally) zero."""
        return not np.any(a)

    def kind(self, a):
        """The pivot kind of a block: identity, primitive, composite, or None (not a pivot)."""
        if a.shape[0] != a.shape[1]:
            return None
        if np.array_equal(a, np.eye(a.shape[0])):
            return "identity"
        return "composite"  # invertibility is checked by ``inverse``, which names the block

    def inverse(self, a, var, row: str):
        """The inverse of pivot block ``a`` (column ``var``, row ``row``), from an equilibrated,
        refined factorization; SingularPivot when it is singular to working precision."""
        label = f"pivot block (row {row}, column {var.name}) of size {a.shape[0]}"
        return Factorization(a, label, (row, var.name)).solve(np.eye(a.shape[0]))


class PairAlgebra:
    """A symbolic block with its numeric twin at generic sizes (random generic values).

    Structure (zero, identity, word) is decided symbolically; whether a composite block is
    generically invertible is decided on the twin, a Schwartz-Zippel style check.
    """

    def __init__(self, symbolic: SymbolicAlgebra):
        self.s = symbolic
        self.definitions = symbolic.definitions

    def mul(self, a, b):
        """The product a b."""
        return (self.s.mul(a[0], b[0]), a[1] @ b[1])

    def sub(self, a, b):
        """The difference a - b."""
        return (self.s.sub(a[0], b[0]), a[1] - b[1])

    def neg(self, a):
        """The negation -a."""
        return (-a[0], -a[1])

    def is_zero(self, a):
        """Whether a is (structurally) zero."""
        return a[0].is_zero()

    def kind(self, a):
        """The pivot kind of a block: identity, primitive, composite, or None (not a pivot)."""
        k = self.s.kind(a[0])
        if k == "composite" and numeric_rank(a[1]) < a[1].shape[0]:
            return None
        return k

    def inverse(self, a, var, row: str):
        """The inverse of pivot block ``a`` (column ``var``, row ``row``)."""
        return (self.s.inverse(a[0], var, row), np.linalg.inv(a[1]))
