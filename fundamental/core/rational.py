"""Exact closed forms of entry-level models: the blocks' matrices over a field of rational
functions, where every map comes out in lowest terms without SymPy's heuristic ``simplify``.

A model written in lengths, angles and stiffnesses (``L``, ``theta``, ``k_c``) has entries that
are polynomials in its symbols and in the sines and cosines of its angles. Each ``sin(x)`` and
``cos(x)`` becomes a generator ``s``, ``c`` of a fraction field over the rationals, bound by
``s^2 + c^2 = 1``; every element is kept in one normal form:

* numerator and denominator are reduced modulo ``s^2 + c^2 - 1`` (no power of ``c`` above one);
* a denominator that still holds ``c`` is multiplied by its conjugate ``c -> -c``, which leaves
  ``a^2 - (1 - s^2) b^2``, free of ``c``;
* the fraction is cancelled by the polynomial gcd.

Since ``1`` and ``c`` are a basis of the field over the rational functions of ``s``, this form
is unique: two entries that are equal print the same, and a fraction that cancels only through
``sin^2 + cos^2 = 1`` does cancel. Products, sums and inverses are exact (``DomainMatrix``).
Other functions (``sqrt(L)``, ``exp(a)``) are generators without relations: the results stay
exact, only such identities are not used.
"""

from __future__ import annotations

import sympy as sp
from sympy.polys.matrices import DomainMatrix
from sympy.polys.polyutils import parallel_dict_from_expr

from ..errors import ModelError


class RationalField:
    """The fraction field of a set of explicit matrices, with the circle relation of every angle.

    Args:
        matrices: name -> ``sympy.Matrix`` of exact scalar expressions.
    """

    def __init__(self, matrices: dict):
        exprs = [e for m in matrices.values() for e in m]
        angles = sorted({f.args[0] for e in exprs for f in e.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key)
        self.back, self._sub, trig = {}, {}, []
        for x in angles:
            c, s = sp.Dummy(f"c_{x}"), sp.Dummy(f"s_{x}")
            self._sub.update({sp.cos(x): c, sp.sin(x): s})
            self.back.update({c: sp.cos(x), s: sp.sin(x)})
            trig += [c, s]  # c before s: the circle's leading term is c^2 in the lex order
        plain = [sp.sympify(e).subs(self._sub) for e in exprs]
        try:
            _, found = parallel_dict_from_expr(plain or [sp.S.Zero])
        except sp.PolificationFailed as exc:  # pragma: no cover - parallel_dict_from_expr accepts any expression
            raise ModelError(f"explicit parameters: not rational in their symbols ({exc})") from exc
        others = [g for g in found if g not in trig]
        for g in others:  # a function of the symbols (sqrt, exp) stands for itself
            if not g.is_Symbol:
                d = sp.Dummy(str(g))
                self._sub[g], self.back[d] = d, g
        gens = trig + [self._sub.get(g, g) for g in others]
        self.K = sp.QQ.frac_field(*gens) if gens else sp.QQ.frac_field(sp.Dummy("one"))
        ring = self.K.field.ring
        self._circles = [(ring(c), ring(c**2 + s**2 - 1)) for c, s in zip(trig[::2], trig[1::2], strict=True)]

    def matrix(self, m: sp.Matrix) -> DomainMatrix:
        """A SymPy matrix as a matrix over the field, in normal form."""
        return self.normal(DomainMatrix.from_list_sympy(*m.shape, m.subs(self._sub).tolist()).convert_to(self.K))

    def scalar(self, c):
        """A SymPy number (a Poly's coefficient) as an element of the field."""
        return self.K.from_sympy(sp.sympify(c))

    def _element(self, e):
        n, d = e.numer, e.denom
        for c, circle in self._circles:
            n, d = n.rem(circle), d.rem(circle)
            if d.degree(c) > 0:  # rationalize: d * d(-c) = a^2 - c^2 b^2 = a^2 - (1 - s^2) b^2
                conj = d.compose(c, -c)
                n, d = (n * conj).rem(circle), (d * conj).rem(circle)
        return self.K.field.new(n, d)  # new() cancels by the gcd

    def normal(self, m: DomainMatrix) -> DomainMatrix:
        """Every entry in the unique normal form of the module docstring."""
        return m.applyfunc(self._element)

    def inv(self, m: DomainMatrix) -> DomainMatrix:
        """The exact inverse, in normal form."""
        return self.normal(m.inv())

    def sympy(self, m: DomainMatrix, factor: bool = True) -> sp.Matrix:
        """Back to SymPy, sines and cosines restored; each entry factored (``factor``)."""
        rows, cols = m.shape
        entries = [self.K.to_sympy(e) for e in m.to_list_flat()]
        if factor:
            entries = [sp.factor(e) for e in entries]
        return sp.Matrix(rows, cols, entries).xreplace(self.back)


class ExplicitBlockEvaluator:
    """Polys on explicit matrices of scalar expressions: every product and sum exact in a
    ``RationalField``, every named intermediate inverted once and reused.

    Args:
        matrices: parameter name -> ``sympy.Matrix`` (exact).
        factor: whether ``sympy`` factors the entries it returns.
    """

    def __init__(self, matrices: dict, factor: bool = True):
        self.field = RationalField(matrices)
        self.matrices = {k: self.field.matrix(v) for k, v in matrices.items()}
        self.factor = factor

    def define(self, name: str, block: DomainMatrix):
        """Register the named intermediate ``name`` := block^-1."""
        self.matrices[name] = self.field.inv(block)

    def atom(self, a) -> DomainMatrix:
        """The matrix of an atom (an ``expr.Atom``: symbol, maybe transposed or inverted)."""
        x = self.matrices[a.sym.name]
        if a.inv:
            x = self.field.inv(x)
        return x.transpose() if a.T else x

    def __call__(self, p, rows: int, cols: int) -> DomainMatrix:
        """The exact matrix of a Poly of that shape, in normal form."""
        out = DomainMatrix.zeros((rows, cols), self.field.K)
        for w, c in p.terms.items():
            acc = DomainMatrix.eye(rows, self.field.K) if not w else self.atom(w[0])
            for a in w[1:]:
                acc = self.field.normal(acc * self.atom(a))  # normal at every step keeps entries small
            out = out + acc * self.field.scalar(c)
        return self.field.normal(out)

    def sympy(self, m: DomainMatrix) -> sp.Matrix:
        """A result back in SymPy."""
        return self.field.sympy(m, self.factor)
