"""The FGE builder against docs/theory/fge.md: sizes, blocks, levels, rank of the FGM."""

import numpy as np
import pytest
import sympy as sp
from oracles import STACKS, assert_blocks_close, sizes_for, system, tolerance

import fundamental as F
from fundamental.core import dense
from fundamental.core.algebra import BlockEvaluator as Evaluator
from fundamental.core.params import bind

n_c, n_q, n_s = (sp.Symbol(n, integer=True, positive=True) for n in ("n_c", "n_q", "n_s"))


@pytest.mark.parametrize("n_w", [6, 3])
def test_full_fge_sizes_match_math_md(n_w):
    sys = F.models.grasp("soft_synergy_elastic", n_w=n_w)
    assert sp.expand(sys.n_rows - (3 * n_c + 3 * n_q + 2 * n_s + n_w)) == 0
    assert sp.expand(sys.n_cols - (3 * n_c + 3 * n_q + 3 * n_s + 2 * n_w)) == 0
    assert sys.variable_names == ("f", "tau", "eta", "u", "c_h", "c_o", "q", "q_r", "sigma", "w_e", "sigma_r")
    assert [e.name for e in sys.equations] == [
        "contact", "hand_equilibrium", "synergy_equilibrium", "object_equilibrium", "hand_congruence",
        "object_congruence", "joint_elasticity", "synergy_map", "synergy_elasticity"]


def test_full_fge_blocks_are_those_of_math_md():
    sys = F.models.grasp("soft_synergy_elastic")
    M = {n: sp.MatrixSymbol(n, *p.sympy().shape) for n, p in sys.parameters.items()}
    expected = {
        ("contact", "f"): sp.Identity(n_c), ("contact", "c_h"): -M["K_c"], ("contact", "c_o"): M["K_c"],
        ("hand_equilibrium", "f"): -M["J"].T, ("hand_equilibrium", "tau"): sp.Identity(n_q),
        ("hand_equilibrium", "u"): -M["U"], ("hand_equilibrium", "q"): -M["Q"],
        ("synergy_equilibrium", "tau"): -M["S"].T, ("synergy_equilibrium", "eta"): sp.Identity(n_s),
        ("synergy_equilibrium", "sigma"): -M["Sigma"],
        ("object_equilibrium", "f"): M["G"], ("object_equilibrium", "w_e"): sp.Identity(6),
        ("hand_congruence", "c_h"): sp.Identity(n_c), ("hand_congruence", "q"): -M["J"],
        ("object_congruence", "c_o"): sp.Identity(n_c), ("object_congruence", "u"): -M["G"].T,
        ("joint_elasticity", "tau"): sp.Identity(n_q), ("joint_elasticity", "q"): M["K_q"],
        ("joint_elasticity", "q_r"): -M["K_q"],
        ("synergy_map", "q_r"): sp.Identity(n_q), ("synergy_map", "sigma"): -M["S"],
        ("synergy_elasticity", "eta"): sp.Identity(n_s), ("synergy_elasticity", "sigma"): M["K_sigma"],
        ("synergy_elasticity", "sigma_r"): -M["K_sigma"],
    }
    assert set(sys.blocks) == set(expected)
    for key, block in expected.items():
        assert sys.blocks[key] == block, key


def test_no_preload_drops_the_terms():
    sys = F.models.grasp("soft_synergy_elastic", preload=False)
    assert set(sys.parameters) == {"G", "J", "K_c", "K_q", "S", "K_sigma"}
    assert ("hand_equilibrium", "q") not in sys.blocks


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
def test_fgm_has_full_row_rank_and_n_inputs_null_space(stack, preload):
    sys = system(stack, preload)
    sizes = sizes_for(sys, 9, 8, 2, 6)
    p = F.random_params(sys, sizes, np.random.default_rng(1))
    s, arrays = bind(sys, p)
    phi = dense.dense(sys, Evaluator(arrays, s))
    n_inputs = int(sys.n_inputs.subs(s))
    assert np.linalg.matrix_rank(phi) == phi.shape[0]
    assert phi.shape[1] - phi.shape[0] == n_inputs
    total = sum(int(sp.sympify(sys.variable(i).size).subs(s)) for i in sys.default_inputs)
    assert total == n_inputs


def test_level_lists_equal_named_stacks():
    a = F.models.grasp(["elastic_joints", "synergy", "elastic_synergy"])
    b = F.models.grasp("soft_synergy_elastic")
    assert a.blocks == b.blocks and a.variable_names == b.variable_names


def test_synergy_with_elastic_synergy_on_rigid_joints():
    """A stack no name covers: rigid joints, synergies with their own compliance."""
    sys = F.models.grasp(["synergy", "elastic_synergy"])
    assert sys.default_inputs == ("w_e", "sigma_r")
    assert ("synergy_map", "q") in sys.blocks  # the synergy maps q itself
    cf = F.canonical_form(sys)
    p = F.random_params(sys, {"n_c": 9, "n_q": 8, "n_s": 2}, np.random.default_rng(4))
    sym, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(k, sym.map(*k), ref.map(*k)) for k in ref.pairs()], tolerance(sys, p))


def test_object_jacobian_kept_as_a_symbol():
    sys = F.models.grasp("elastic", object_jacobian=True)
    assert "J_o" in sys.parameters
    assert sys.blocks["object_congruence", "u"] == -sp.MatrixSymbol("G", 6, n_c).T * sp.MatrixSymbol("J_o", 6, 6)
    cf = F.canonical_form(sys)
    base = F.models.grasp("elastic")
    p = F.random_params(base, {"n_c": 9, "n_q": 8}, np.random.default_rng(2))
    # J_o = I is the default G_t = G: both give the same maps
    a = cf.evaluate(dict(p, J_o=np.eye(6)))
    b = F.canonical_form(base).evaluate(p)
    assert_blocks_close([(k, a.map(*k), b.map(*k)) for k in b.pairs()], 1e-10)
    # and a generic J_o matches the dense solve
    q = dict(p, J_o=np.eye(6) + 0.2 * np.random.default_rng(3).standard_normal((6, 6)))
    ref = F.numeric_canonical_form(sys, q)
    a = cf.evaluate(q)
    assert_blocks_close([(k, a.map(*k), ref.map(*k)) for k in ref.pairs()], tolerance(sys, q))


def test_concrete_sizes():
    sys = F.models.grasp("elastic", n_w=3, sizes={"n_c": 4, "n_q": 4})
    assert sys.n_rows == 3 * 4 + 2 * 4 + 3 and sys.fixed_sizes == {"n_c": 4, "n_q": 4, "n_w": 3}
    cf = F.canonical_form(sys)
    p = F.random_params(sys, {}, np.random.default_rng(0))
    assert cf.evaluate(p).named("grasp_compliance").shape == (3, 3)


def test_describe_and_block_matrix():
    sys = F.models.grasp("soft_synergy_elastic")
    text = sys.describe()
    for v in sys.variables:
        assert v.name in text
    assert "contact" in text and "(-K_c) c_h" in text
    bm = sys.matrix()
    assert bm.blockshape == (9, 11)


HOSTILE_SIZES = [2.5, "12", "", "n c", True, None, [], 1 + 2j, -1, 0, 10**12, sp.Float(2.0), sp.Rational(1, 2),
                 sp.Symbol("k", negative=True), sp.Symbol("x", integer=False)]


@pytest.mark.parametrize("name", ["n_c", "n_q", "n_s", "n_p"])
@pytest.mark.parametrize("value", HOSTILE_SIZES, ids=repr)
def test_grasp_refuses_hostile_sizes_by_name(name, value):
    """A size is a positive integer (bounded) or a SymPy size: 2.5 no longer reaches SymPy's own
    ValueError, and the text "12" is not turned into a symbol named 12."""
    with pytest.raises(F.FundamentalError, match=rf"^{name}\b"):
        F.models.grasp("elastic", sizes={name: value})


def test_grasp_takes_integer_and_symbolic_sizes():
    """Integers (numpy's too), symbol names and SymPy expressions are sizes: the FGE's f has n_c rows."""
    m = sp.Symbol("m", integer=True, positive=True)
    for value, rows in ((12, 12), (np.int64(12), 12), (sp.Integer(12), 12), ("m", m), (2 * m, 2 * m)):
        g = F.models.grasp("elastic", sizes={"n_c": value})
        assert sp.simplify(g.variable("f").size - rows) == 0


@pytest.mark.parametrize("kw, name", [
    (dict(n_w=6.0), "n_w"), (dict(n_w=True), "n_w"), (dict(n_w="12"), "n_w"), (dict(n_w=2), "n_w"),
    (dict(n_w=None), "n_w"), (dict(sizes=[("n_c", 2)]), "sizes"), (dict(sizes={"n_x": 2}), "sizes"),
    (dict(sizes={3: 2}), "sizes"), (dict(preload=1), "preload"), (dict(world_load="yes"), "world_load"),
    (dict(object_jacobian=None), "object_jacobian"), (dict(levels="soft"), "levels"),
    (dict(levels=["elastic_joints", 3]), "levels"), (dict(levels=None), "levels"),
])
def test_grasp_refuses_hostile_arguments_by_name(kw, name):
    with pytest.raises(F.FundamentalError, match=rf"^{name}\b"):
        F.models.grasp(**kw)
