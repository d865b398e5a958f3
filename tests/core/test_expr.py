"""The normal form of block expressions against SymPy's own explicit-matrix evaluation."""

import numpy as np
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fundamental.core.algebra import BlockEvaluator as Evaluator
from fundamental.core.expr import Atom, Poly, Sym, from_sympy, to_sympy

n = 3
A, B, C = (Sym(x, n, n) for x in "ABC")
K = Sym("K", n, n, symmetric=True, invertible=True)
SYMS = {s.name: s for s in (A, B, C, K)}


def test_inverse_pairs_cancel_and_like_terms_collect():
    a, k = Poly.atom(Atom(A)), Poly.atom(Atom(K))
    kinv = k.word_inverse()
    assert (k @ kinv).is_identity() and (kinv @ k).is_identity()
    assert (a @ k @ kinv - a).is_zero()
    assert (a @ k + a @ k).terms == {(Atom(A), Atom(K)): 2}
    assert k.T().terms == k.terms  # declared symmetric
    assert a.word_inverse() is None  # A is not declared invertible


leaves = st.sampled_from([sp.MatrixSymbol(x, n, n) for x in "ABCK"] + [sp.Identity(n)])


def _extend(children):
    return st.one_of(
        st.tuples(children, children).map(lambda t: sp.MatMul(*t)),
        st.tuples(children, children).map(lambda t: sp.MatAdd(*t)),
        st.tuples(st.integers(-3, 3).filter(bool), children).map(lambda t: t[0] * t[1]),
        children.map(lambda e: e.T),
        st.just(sp.Inverse(sp.MatrixSymbol("K", n, n))),
    )


exprs = st.recursive(leaves, _extend, max_leaves=8)


@given(e=exprs, seed=st.integers(0, 1000))
def test_from_sympy_evaluates_like_sympy(e, seed):
    rng = np.random.default_rng(seed)
    vals = {x: rng.standard_normal((n, n)) for x in "ABC"}
    m = rng.standard_normal((n, n))
    vals["K"] = m @ m.T + n * np.eye(n)
    ref_sub = {sp.MatrixSymbol(x, n, n): sp.Matrix(v) for x, v in vals.items()}
    ref = np.array(e.subs(ref_sub).doit(), dtype=float) if e.is_Matrix else None
    p = from_sympy(e, SYMS)
    got = Evaluator(vals, {})(p)
    assert np.allclose(got, ref, atol=1e-9 * max(1, np.abs(ref).max()))
    back = to_sympy(p)
    again = np.array(back.subs(ref_sub).doit(), dtype=float) if not p.is_zero() else np.zeros((n, n))
    assert np.allclose(again, ref, atol=1e-9 * max(1, np.abs(ref).max()))
