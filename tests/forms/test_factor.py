"""The factored-expression IR: common factors come out as a paper writes them, and the factored
tree is the same matrix as the expanded block (checked on random numbers)."""

import numpy as np
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fundamental import forms
from fundamental.core.algebra import BlockEvaluator
from fundamental.core.expr import Atom, Poly, Sym

n = 3
NAMES = ("K", "G", "J", "S", "C")
SYMS = {x: Sym(x, n, n, symmetric=x in "KC", invertible=x in "KC", spd=x in "KC") for x in NAMES}


def w(*names):
    """A word of the named atoms; a trailing ' transposes."""
    return tuple(Atom(SYMS[x.rstrip("'")], T=x.endswith("'")) for x in names)


def poly(*terms):
    return Poly(n, n, {w(*word.split()): sp.Integer(c) for c, word in terms})


def value(node, ev):
    """The matrix of a factored tree, computed from the tree itself."""
    if isinstance(node, forms.Sum):
        return sum(value(t, ev) for t in node.terms)
    m = np.eye(n)
    for f in node.factors:
        m = m @ (ev.atom(f) if isinstance(f, Atom) else value(f, ev))
    return float(node.coeff) * m


def test_right_factors_come_out_first_as_in_the_papers():
    p = poly((1, "K J S"), (-1, "K G' C G K J S"))
    assert forms.text(p) == "(I - K G^T C G) K J S"


def test_left_factors_and_a_minus_pulled_out_of_a_mostly_negative_sum():
    assert forms.text(poly((1, "G K J"), (1, "G K S"))) == "G K (J + S)"
    assert forms.text(poly((-1, "G K J"), (-1, "G K S"))) == "-G K (J + S)"


def test_terms_sharing_a_factor_are_grouped_and_the_identity_leads():
    p = poly((1, ""), (1, "J K"), (1, "S K"), (2, "C"))
    text = forms.text(p)
    assert text.startswith("I + ") and "(J + S) K" in text
    assert forms.printed_length(p) == len(text)


def test_a_custom_style_renders_the_same_tree():
    bracket = forms.Style(lambda a: a.sym.name.lower(), lambda c: f"{c}",
                          lambda inner: f"[{inner}]")
    assert forms.render(forms.tree(poly((1, "K J S"), (-1, "K G' C G K J S"))), bracket) == "[I - k g c g] k j s"
    assert forms.render(None, bracket) == "0"


words = st.lists(st.sampled_from(["K", "G", "J", "S", "C", "G'", "J'"]), min_size=0, max_size=4)
terms = st.lists(st.tuples(st.integers(-3, 3).filter(bool), words), min_size=1, max_size=6)


@given(terms=terms, seed=st.integers(0, 1000))
def test_the_factored_tree_is_the_expanded_block(terms, seed):
    p = Poly(n, n, {})
    for c, word in terms:
        p = p + Poly(n, n, {w(*word): sp.Integer(c)})
    rng = np.random.default_rng(seed)
    arrays = {x: rng.standard_normal((n, n)) for x in NAMES}
    for x in "KC":
        arrays[x] = arrays[x] @ arrays[x].T + np.eye(n)
    ev = BlockEvaluator(arrays, {})
    tree = forms.tree(p)
    if tree is None:
        assert p.is_zero()
        return
    assert np.allclose(value(tree, ev), ev(p), atol=1e-9 * max(1.0, np.abs(ev(p)).max()))
