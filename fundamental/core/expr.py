"""Block expressions in a normal form: sums of scaled words of matrix atoms.

GEROME-B multiplies and subtracts blocks thousands of times. SymPy's matrix expressions are
the user-facing language (builders write them, ``cf.map`` returns them), but they neither
cancel ``K K^{-1}`` nor collect ``A B - A B`` reliably and cost a tree rebuild per step. Inside
the elimination a block is therefore a ``Poly``: a non-commutative polynomial
``sum_k c_k a_k1 a_k2 ...`` whose words are tuples of ``Atom`` (a matrix symbol, possibly
transposed and/or inverted). Products concatenate words and cancel ``x x^{-1}`` at the seam;
sums collect equal words. That normal form makes zero tests exact and structural, which is
what the pivot search needs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..errors import ModelError
from .sizes import same_size


@dataclass(frozen=True)
class Sym:
    """A matrix symbol: a model parameter or a named intermediate of the elimination.

    ``symmetric`` lets ``X^T`` normalize to ``X``; ``invertible`` lets ``X`` be a pivot;
    ``spd`` says it is symmetric positive definite (declared, or proved by ``is_spd``).
    """

    name: str
    rows: object
    cols: object
    symmetric: bool = False
    invertible: bool = False
    spd: bool = False
    latex: str = field(default="", compare=False)

    def __hash__(self):  # names are unique within a system; hashing sizes is needless work
        return hash(self.name)

    def tex(self) -> str:
        """The symbol in LaTeX (its declared form, or SymPy's of its name)."""
        return self.latex or sp.latex(sp.MatrixSymbol(self.name, 1, 1))

    def sympy(self) -> sp.MatrixSymbol:
        """The SymPy matrix symbol of the same name and shape."""
        return sp.MatrixSymbol(self.name, self.rows, self.cols)


@dataclass(frozen=True)
class Atom:
    """One factor of a word: ``sym``, transposed if ``T``, inverted if ``inv``."""

    sym: Sym
    T: bool = False
    inv: bool = False
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "_hash", hash((self.sym.name, self.T, self.inv)))

    def __hash__(self):  # atoms are hashed millions of times by the printer's grouping: once each
        return self._hash

    @property
    def shape(self):
        """(rows, cols) of the atom, transpose included."""
        r, c = self.sym.rows, self.sym.cols
        return (c, r) if self.T else (r, c)

    def transpose(self) -> "Atom":
        """The transposed atom (itself for a symmetric symbol)."""
        if self.sym.symmetric:
            return self
        return Atom(self.sym, not self.T, self.inv)

    def inverse(self) -> "Atom":
        """The inverted atom."""
        return Atom(self.sym, self.T, not self.inv)

    def cancels(self, other: "Atom") -> bool:
        """Whether ``self other`` is an identity (x x^-1 or x^-1 x)."""
        return self.sym == other.sym and self.T == other.T and self.inv != other.inv

    def is_square_invertible(self) -> bool:
        """Whether the atom can be inverted as a word (declared invertible, provably square)."""
        return self.sym.invertible and same_size(self.sym.rows, self.sym.cols)


def _congruence(word: tuple) -> bool:
    """Word = w A w^T with A an SPD atom (or its inverse), or w w^T: positive semidefinite."""
    k = len(word)
    for i in range(k // 2):
        if word[k - 1 - i] != word[i].transpose():
            return False
    return k % 2 == 0 or word[k // 2].sym.spd


def is_spd(p: "Poly") -> bool:
    """A proof that a square, invertible block is SPD: a positive sum of congruences is
    positive semidefinite, and a nonsingular PSD matrix is positive definite. (That the block
    is invertible is the pivot's own condition, checked where it is chosen.)"""
    return bool(p.terms) and all(c.is_positive and _congruence(w) for w, c in p.terms.items())


def _seam(left: tuple, right: tuple) -> tuple:
    """Concatenate two reduced words, cancelling x x^{-1} pairs where they meet."""
    i = len(left)
    j = 0
    while i > 0 and j < len(right) and left[i - 1].cancels(right[j]):
        i -= 1
        j += 1
    return left[:i] + right[j:]


class Poly:
    """A block: ``rows x cols`` sum of ``coeff * word``; the empty word is the identity."""

    __slots__ = ("rows", "cols", "terms")

    def __init__(self, rows, cols, terms=None):
        self.rows = rows
        self.cols = cols
        self.terms = {w: c for w, c in (terms or {}).items() if c != 0}

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def atom(cls, atom: Atom, coeff=1) -> "Poly":
        """One scaled atom."""
        r, c = atom.shape
        return cls(r, c, {(atom,): sp.sympify(coeff)})

    @classmethod
    def identity(cls, n, coeff=1) -> "Poly":
        """A scaled n x n identity (the empty word)."""
        return cls(n, n, {(): sp.sympify(coeff)})

    @classmethod
    def zero(cls, rows, cols) -> "Poly":
        """The rows x cols zero block (no terms)."""
        return cls(rows, cols)

    # -- queries ------------------------------------------------------------------------
    @property
    def shape(self):
        """(rows, cols), possibly symbolic."""
        return (self.rows, self.cols)

    def is_zero(self) -> bool:
        """True when no term is left: zero tests are exact and structural."""
        return not self.terms

    def is_identity(self) -> bool:
        """True for exactly the identity."""
        return self.terms == {(): 1}

    def single(self):
        """(coeff, word) when the block is one scaled word, else None."""
        if len(self.terms) != 1:
            return None
        (w, c), = self.terms.items()
        return c, w

    def size(self) -> int:
        """Printed size: one per factor and one per extra term (a cost for the planner)."""
        return sum(max(len(w), 1) for w in self.terms) + len(self.terms) - 1

    def atoms(self) -> set:
        """Every atom any word uses."""
        return {a for w in self.terms for a in w}

    # -- algebra ------------------------------------------------------------------------
    def _check_same_shape(self, other: "Poly", op: str):
        if not (same_size(self.rows, other.rows) and same_size(self.cols, other.cols)):
            raise ModelError(f"cannot {op} blocks of shapes {self.shape} and {other.shape}")

    def __add__(self, other: "Poly") -> "Poly":
        self._check_same_shape(other, "add")
        terms = dict(self.terms)
        for w, c in other.terms.items():
            terms[w] = terms.get(w, 0) + c
        return Poly(self.rows, self.cols, terms)

    def __neg__(self) -> "Poly":
        return Poly(self.rows, self.cols, {w: -c for w, c in self.terms.items()})

    def __sub__(self, other: "Poly") -> "Poly":
        return self + (-other)

    def scale(self, k) -> "Poly":
        """Every coefficient times k."""
        return Poly(self.rows, self.cols, {w: c * k for w, c in self.terms.items()})

    def __matmul__(self, other: "Poly") -> "Poly":
        if not same_size(self.cols, other.rows):
            raise ModelError(f"cannot multiply blocks of shapes {self.shape} and {other.shape}")
        terms = {}
        for w1, c1 in self.terms.items():
            for w2, c2 in other.terms.items():
                w = _seam(w1, w2)
                terms[w] = terms.get(w, 0) + c1 * c2
        return Poly(self.rows, other.cols, terms)

    def T(self) -> "Poly":
        """The transpose: words reversed, atoms transposed."""
        return Poly(self.cols, self.rows,
                    {tuple(a.transpose() for a in reversed(w)): c for w, c in self.terms.items()})

    def word_inverse(self) -> "Poly | None":
        """The inverse of a single scaled word of square invertible atoms, else None."""
        s = self.single()
        if s is None or not same_size(self.rows, self.cols):
            return None
        c, w = s
        if not all(a.is_square_invertible() for a in w):
            return None
        return Poly(self.rows, self.cols, {tuple(a.inverse() for a in reversed(w)): 1 / c})

    def subs(self, table: dict) -> "Poly":
        """Replace atoms of the syms in ``table`` (Sym -> Poly of that sym's value)."""
        out = Poly.zero(self.rows, self.cols)
        for w, c in self.terms.items():
            acc = Poly.identity(self.rows, c)
            for a in w:
                acc = acc @ (_atom_value(a, table) if a.sym in table else Poly.atom(a))
            out = out + acc
        return out

    def __repr__(self):
        return f"Poly({to_text(self)})"


def _atom_value(a: Atom, table: dict) -> Poly:
    value = table[a.sym]
    if a.T:
        value = value.T()
    if a.inv:
        inv = value.word_inverse()
        if inv is None:
            raise ModelError(f"cannot substitute a composite expression for the inverse {a.sym.name}^-1")
        value = inv
    return value


# -- SymPy <-> Poly ---------------------------------------------------------------------
def from_sympy(expr, syms: dict) -> Poly:
    """Convert a SymPy matrix expression over the symbols in ``syms`` (name -> Sym)."""
    if isinstance(expr, sp.MatrixSymbol):
        if expr.name not in syms:
            raise ModelError(f"unknown matrix symbol {expr.name} in a block")
        return Poly.atom(Atom(syms[expr.name]))
    if isinstance(expr, sp.Identity):
        return Poly.identity(expr.rows)
    if isinstance(expr, sp.ZeroMatrix):
        return Poly.zero(expr.rows, expr.cols)
    if isinstance(expr, sp.MatAdd):
        parts = [from_sympy(a, syms) for a in expr.args]
        out = parts[0]
        for p in parts[1:]:
            out = out + p
        return out
    if isinstance(expr, sp.MatMul):
        coeff = sp.Integer(1)
        mats = []
        for a in expr.args:
            if getattr(a, "is_Matrix", False):
                mats.append(from_sympy(a, syms))
            else:
                coeff *= a
        out = mats[0]
        for m in mats[1:]:
            out = out @ m
        return out.scale(coeff)
    if isinstance(expr, sp.Transpose):
        return from_sympy(expr.arg, syms).T()
    if isinstance(expr, (sp.Inverse, sp.MatPow)):
        base, exp = (expr.arg, -1) if isinstance(expr, sp.Inverse) else expr.args
        if not (sp.sympify(exp).is_Integer and exp != 0):
            raise ModelError(f"only integer powers may appear in a block, got {expr}")
        p = from_sympy(base, syms)
        if exp < 0:
            p = p.word_inverse()
            if p is None:
                raise ModelError(f"only inverses of declared-invertible symbols may appear in a block, got {expr}")
        out = p
        for _ in range(abs(int(exp)) - 1):
            out = out @ p
        return out
    raise ModelError(f"unsupported expression in a block: {expr!r}")


def atom_sympy(a: Atom, expand: dict | None = None):
    """SymPy form of an atom; a named intermediate in ``expand`` becomes its definition."""
    base = expand[a.sym] if expand and a.sym in expand else a.sym.sympy()
    if a.T:
        base = base.T
    if a.inv:
        base = sp.Inverse(base)
    return base


def to_sympy(p: Poly, expand: dict | None = None):
    """SymPy matrix expression of ``p``; ``expand`` maps named Syms to SymPy definitions."""
    if p.is_zero():
        return sp.ZeroMatrix(p.rows, p.cols)
    terms = []
    for w, c in p.terms.items():
        factors = [atom_sympy(a, expand) for a in w] or [sp.Identity(p.rows)]
        term = sp.MatMul(*factors) if len(factors) > 1 else factors[0]
        terms.append(term if c == 1 else c * term)
    return terms[0] if len(terms) == 1 else sp.MatAdd(*terms)


def to_text(p: Poly) -> str:
    """A compact plain-text rendering (for reprs and traces)."""
    if p.is_zero():
        return "0"
    out = []
    for w, c in p.terms.items():
        word = " ".join(a.sym.name + ("'" if a.T else "") + ("^-1" if a.inv else "") for a in w) or "I"
        out.append((f"{c}*" if c not in (1, -1) else ("-" if c == -1 else "")) + word)
    return " + ".join(out).replace("+ -", "- ")
