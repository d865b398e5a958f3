"""The FGE's terms for the equilibrium manifold: the world-fixed load W and the variable-stiffness
level (P_q, P_sigma, input p), against the dense solve on random instances, a closed form
derived by hand, and the precision grasp's numbers."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracles import assert_blocks_close, tolerance

import fundamental as F
from fundamental.errors import ModelError, ParameterError
from fundamental.robots.vsa import VariableStiffness

_cache = {}


def cf_of(levels, world_load, n_w):
    key = (levels, world_load, n_w)
    if key not in _cache:
        sys = F.models.grasp(levels, preload=True, n_w=n_w, world_load=world_load)
        _cache[key] = (sys, F.canonical_form(sys))
    return _cache[key]


@pytest.mark.parametrize("levels", ["elastic", "vsa", "soft_synergy_vsa"])
@pytest.mark.parametrize("world_load", [False, True])
@given(seed=st.integers(0, 10_000), n_c=st.integers(6, 12), n_q=st.integers(3, 9), n_p=st.integers(1, 5))
def test_against_the_dense_solve(levels, world_load, seed, n_c, n_q, n_p):
    sys, cf = cf_of(levels, world_load, 6)
    sizes = {k: v for k, v in {"n_c": n_c, "n_q": n_q, "n_s": 2, "n_p": n_p}.items()
             if k in {str(s) for s in sys.size_symbols()}}
    p = F.random_params(sys, sizes, np.random.default_rng(seed))
    num, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], tolerance(sys, p))


def test_the_stiffness_columns_are_the_command_columns_through_K_q():
    """Row tau + K_q q - K_q q_r - P_q p = 0: the p column is the q_r column times K_q^-1 P_q."""
    sys, cf = cf_of("vsa", True, 3)
    p = F.random_params(sys, {"n_c": 4, "n_q": 4, "n_p": 3}, np.random.default_rng(3))
    nf = cf.evaluate(p)
    for out in ("f", "u", "q", "tau"):
        assert np.allclose(nf.map(out, "p"), nf.map(out, "q_r") @ np.linalg.solve(p["K_q"], p["P_q"]), atol=1e-12)


def test_w_is_never_a_pivot_and_its_instances_are_deficient():
    sys, cf = cf_of("elastic", True, 6)
    assert sys.parameters["W"].structure == "deficient"
    assert "(W)^-1" not in cf.text()
    W = F.random_params(sys, {"n_c": 9, "n_q": 6}, np.random.default_rng(0))["W"]
    assert np.linalg.matrix_rank(W) == 3


def test_the_precision_grasp_compliance_with_a_world_fixed_weight():
    """Issue 15's numbers: C_g (x, x) is 0.513 with the load turning with the object and 0.392
    with the 2 N weight fixed in the world; closed form C_g = (G K (G^T + J C_q U) - W)^-1."""
    g = F.examples.load("precision-grasp")
    for load, expected in (("object", 0.5129), ("world", 0.3922)):
        g.load = load
        p = g.parameters()
        C = F.canonical_form(g.system()).evaluate(p).named("grasp_compliance")
        assert abs(C[0, 0] - expected) < 1e-4
        Cq = np.linalg.inv(p["K_q"] + p["Q"])
        Kk = np.linalg.inv(np.linalg.inv(p["K_c"]) + p["J"] @ Cq @ p["J"].T)
        W = p.get("W", 0)
        closed = np.linalg.inv(p["G"] @ Kk @ (p["G"].T + p["J"] @ Cq @ p["U"]) - W)
        assert np.allclose(C, closed, atol=1e-12)


def test_vsa_terms_from_the_grasp():
    """P_q[:, j] = A_q[:, j] * (q_r - q) with q_r - q = K_q^-1 J^T f_0 at the reference."""
    g = F.examples.load("precision-grasp")
    A = np.arange(1.0, 9.0).reshape(4, 2)
    g.variable_stiffness = VariableStiffness(joints=A)
    g.__post_init__()
    p = g.parameters()
    dq = np.linalg.solve(p["K_q"], p["J"].T @ g.preload_forces())
    assert np.allclose(p["P_q"], A * dq[:, None])
    assert g.system().default_inputs == ("w_e", "q_r", "p")


def test_bad_descriptions_are_refused():
    with pytest.raises(ModelError, match="variable_stiffness comes last"):
        F.models.grasp(["elastic_joints", "variable_stiffness", "synergy"])
    with pytest.raises(ModelError, match="after an elastic level"):
        F.models.grasp(["synergy", "variable_stiffness"])
    g = F.examples.load("precision-grasp")
    with pytest.raises(ParameterError, match=r"joints \(A_q\) must be a finite \(4, n_p\) matrix"):
        g.variable_stiffness = VariableStiffness(joints=np.ones((3, 2)))
        g.__post_init__()
    g = F.examples.load("precision-grasp")
    with pytest.raises(ParameterError, match="outside its range"):
        g.variable_stiffness = VariableStiffness(joints=np.eye(4), lower=np.ones(4))
        g.__post_init__()
    with pytest.raises(ModelError, match="load 'sky'"):
        g = F.examples.load("precision-grasp")
        g.load = "sky"
        g.__post_init__()
