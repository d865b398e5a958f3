"""The algebras GEROME-B runs on: what each says a block is (zero, identity, primitive or
composite pivot), the inverses and named intermediates it returns, and the SPD proof."""

import numpy as np
import pytest

import fundamental as F
from fundamental.core.algebra import BlockEvaluator, NumericAlgebra, PairAlgebra, SymbolicAlgebra
from fundamental.core.blocks import Variable
from fundamental.core.expr import Atom, Poly, Sym, is_spd

n = 4
G = Sym("G", 3, n)
J = Sym("J", n, n)
K = Sym("K_c", n, n, symmetric=True, invertible=True, spd=True)
u = Variable("u", 3, "displacement")
SYSTEM = F.models.grasp("elastic", preload=False)


def atom(s, T=False, inv=False):
    return Poly.atom(Atom(s, T, inv))


def test_kinds_of_pivot():
    sym = SymbolicAlgebra(SYSTEM)
    assert sym.kind(Poly.identity(n)) == "identity"
    assert sym.kind(atom(K)) == "primitive"
    assert sym.kind(atom(K) @ atom(K)) == "primitive"  # a word of invertible symbols
    assert sym.kind(atom(J)) == "composite"  # square, not declared invertible: decided on numbers
    assert sym.kind(atom(G)) is None  # not square


def test_a_composite_pivot_gets_a_name_with_its_sign_taken_out():
    sym = SymbolicAlgebra(SYSTEM)
    gkg = atom(G) @ atom(K) @ atom(G, T=True)
    inv = sym.inverse(-gkg, u, "object_equilibrium")  # the pivot is -G K G^T
    d = sym.definitions[-1]
    assert d.sign == -1 and d.block.terms == gkg.terms  # defined positively: C_u := (G K G^T)^-1
    assert inv.single() == (-1, (Atom(d.sym),))  # the pivot's inverse is -C_u
    assert d.sym.name == "C_u" and d.sym.spd and d.sym.symmetric
    again = sym.inverse(gkg, u, "object_equilibrium")
    assert sym.definitions[-1].sym.name == "C_u2" and again.single()[0] == 1  # names never repeat


def test_the_spd_proof_accepts_congruences_and_refuses_the_rest():
    gkg = atom(G) @ atom(K) @ atom(G, T=True)
    assert is_spd(gkg) and is_spd(gkg + Poly.identity(3)) and is_spd(atom(K).word_inverse())
    assert not is_spd(gkg.scale(-1))  # negative definite
    assert not is_spd(atom(G) @ atom(K) @ atom(J) @ atom(G, T=True))  # G K J G^T: no congruence
    assert not is_spd(atom(J) @ atom(J))  # J J is no congruence (J J^T would be)
    assert is_spd(atom(J) @ atom(J).T() + Poly.identity(n))


def test_the_numeric_algebra_names_a_singular_pivot():
    alg = NumericAlgebra()
    assert alg.kind(np.eye(3)) == "identity" and alg.kind(np.ones((2, 3))) is None
    a = np.array([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(F.SingularPivot, match=r"row object_equilibrium, column u.*numeric rank 1") as e:
        alg.inverse(a, u, "object_equilibrium")
    assert e.value.rank == 1 and e.value.size == 2
    b = np.array([[2.0, 1.0], [1.0, 3.0]])
    assert np.allclose(alg.inverse(b, u, "r") @ b, np.eye(2))


def test_the_pair_algebra_refuses_a_composite_block_singular_at_generic_sizes():
    """With J 4 x 6, J^T K J (6 x 6, rank 4) is no pivot whatever the numbers, J J^T is one:
    the numeric twin tells them apart where the symbols cannot."""
    Jw = Sym("Jw", 4, 6)
    pair = PairAlgebra(SymbolicAlgebra(SYSTEM))
    rng = np.random.default_rng(0)
    jv, m = rng.standard_normal((4, 6)), rng.standard_normal((4, 4))
    kv = m @ m.T + np.eye(4)
    assert pair.kind((atom(Jw).T() @ atom(K) @ atom(Jw), jv.T @ kv @ jv)) is None
    assert pair.kind((atom(Jw) @ atom(Jw).T(), jv @ jv.T)) == "composite"


def test_block_evaluator_against_numpy():
    rng = np.random.default_rng(1)
    g, j = rng.standard_normal((3, n)), rng.standard_normal((n, n))
    m = rng.standard_normal((n, n))
    k = m @ m.T + np.eye(n)
    ev = BlockEvaluator({"G": g, "J": j, "K_c": k}, {})
    p = atom(G) @ atom(K, inv=True) @ atom(J) - atom(G).scale(2)
    assert np.allclose(ev(p), g @ np.linalg.inv(k) @ j - 2 * g)
    assert np.allclose(ev(Poly.identity(3, 5)), 5 * np.eye(3))
