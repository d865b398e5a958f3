"""Canonical forms against the dense numeric solve, the closed forms of docs/theory/canonical-forms.md and the
invariants G R_f = 0, G T_f = -I, C_g symmetric (no preload)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracles import (
    NAMES,
    STACKS,
    assert_blocks_close,
    canonical,
    closed_forms_full_preload,
    closed_forms_no_preload,
    rel,
    sizes_for,
    system,
    tolerance,
)

import fundamental as F


@st.composite
def instances(draw):
    n_w = draw(st.sampled_from([3, 6]))
    n_c = draw(st.integers(n_w, n_w + 6))
    n_q = draw(st.integers(1, 9))
    n_s = draw(st.integers(1, min(3, n_q)))
    seed = draw(st.integers(0, 2**31 - 1))
    return n_c, n_q, n_s, n_w, seed


def _params(stack, preload, inst):
    n_c, n_q, n_s, n_w, seed = inst
    sys = system(stack, preload, n_w)
    p = F.random_params(sys, sizes_for(sys, n_c, n_q, n_s, n_w), np.random.default_rng(seed))
    return sys, p


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
@given(inst=instances())
def test_symbolic_maps_equal_dense_solve(stack, preload, inst):
    sys, p = _params(stack, preload, inst)
    cf = canonical(stack, preload, inst[3])
    sym, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    _assert_close(sym, ref, tolerance(sys, p))


def _assert_close(a, ref, tol):
    assert_blocks_close([((o, i), a.map(o, i), ref.map(o, i)) for o, i in ref.pairs()], tol)


@pytest.mark.parametrize("stack", STACKS)
@given(inst=instances())
def test_no_preload_closed_forms(stack, inst):
    sys, p = _params(stack, False, inst)
    num = canonical(stack, False, inst[3]).evaluate(p)
    tol = tolerance(sys, p)
    assert_blocks_close([(n, num.named(n), c) for n, c in zip(NAMES, closed_forms_no_preload(stack, p), strict=True)], tol)


@given(inst=instances())
def test_full_preload_closed_forms(inst):
    sys, p = _params("soft_synergy_elastic", True, inst)
    num = canonical("soft_synergy_elastic", True, inst[3]).evaluate(p)
    tol = tolerance(sys, p)
    assert_blocks_close([(n, num.named(n), c) for n, c in zip(NAMES, closed_forms_full_preload(p), strict=True)], tol)


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
@given(inst=instances())
def test_invariants(stack, preload, inst):
    sys, p = _params(stack, preload, inst)
    num = canonical(stack, preload, inst[3]).evaluate(p)
    G = p["G"]
    R_f, T_f, C_g = (num.named(n) for n in ("controllable_internal_forces", "force_transmission",
                                             "grasp_compliance"))
    tol = tolerance(sys, p)
    # the size of the terms that cancel in G R_f: |G| |K_c| |J| |S|
    scale = np.linalg.norm(G) * np.linalg.norm(p["K_c"]) * np.linalg.norm(p["J"]) * np.linalg.norm(p.get("S", 1.0))
    assert np.linalg.norm(G @ R_f) <= tol * scale
    assert rel(G @ T_f, -np.eye(G.shape[0])) < tol * np.linalg.norm(G) * np.linalg.norm(T_f)
    if not preload:
        assert rel(C_g, C_g.T) < tol
        assert np.all(np.linalg.eigvalsh((C_g + C_g.T) / 2) > 0)  # a compliance is SPD
    elif stack in ("rigid", "hard_synergy"):
        # rigid joints: the preload terms only load the joints; C_g = (G K_c G^T)^{-1}
        assert rel(C_g, np.linalg.inv(G @ p["K_c"] @ G.T)) < tol
    else:
        assert rel(C_g, C_g.T) > 1e-6  # preload through elastic joints breaks the symmetry


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
def test_replayed_plan_equals_dense(stack, preload):
    """The same pivot plan on numpy (the numeric algebra) gives the dense solution."""
    from fundamental.analysis.verification import errors, replayed

    sys, p = _params(stack, preload, (9, 8, 2, 6, 7))
    cf = canonical(stack, preload, 6)
    errs = errors(replayed(cf, p), F.numeric_canonical_form(sys, p))
    assert max(errs.values()) < tolerance(sys, p)


@pytest.mark.parametrize("preload", [False, True])
@given(inst=instances())
def test_alternative_inputs_u_sigma_r(preload, inst):
    """With u imposed: d f / d u at fixed sigma_r = T_f C_g^{-1}, and d f / d sigma_r at
    fixed u = R_f - T_f C_g^{-1} R_u (the two input sets describe the same solution space)."""
    sys, p = _params("soft_synergy_elastic", preload, inst)
    std = canonical("soft_synergy_elastic", preload, inst[3]).evaluate(p)
    alt = canonical("soft_synergy_elastic", preload, inst[3], ("u", "sigma_r")).evaluate(p)
    T_f, C_g = std.named("force_transmission"), std.named("grasp_compliance")
    R_f, R_u = std.named("controllable_internal_forces"), std.named("controllable_object_displacements")
    tol = tolerance(sys, p, ("u", "sigma_r")) + tolerance(sys, p)
    C_inv = np.linalg.inv(C_g)
    assert rel(alt.map("f", "u"), T_f @ C_inv) < tol
    assert rel(alt.map("f", "sigma_r"), R_f - T_f @ C_inv @ R_u) < tol
    assert rel(alt.map("w_e", "u"), C_inv) < tol


@pytest.mark.parametrize("inputs", [("w_e", "eta"), ("u", "eta"), ("w_e", "sigma")])
@pytest.mark.parametrize("preload", [False, True])
def test_other_admissible_inputs_agree_with_dense(inputs, preload):
    sys, p = _params("soft_synergy_elastic", preload, (9, 8, 2, 6, 3))
    cf = canonical("soft_synergy_elastic", preload, 6, inputs)
    sym, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p, inputs)
    _assert_close(sym, ref, tolerance(sys, p, inputs))


def test_eta_input_is_the_dual_of_sigma_r():
    """With eta imposed instead of sigma_r: R_f(eta) = R_f(sigma_r) (d sigma_r / d eta)."""
    sys, p = _params("soft_synergy_elastic", True, (9, 8, 2, 6, 11))
    std = canonical("soft_synergy_elastic", True, 6).evaluate(p)
    alt = canonical("soft_synergy_elastic", True, 6, ("w_e", "eta")).evaluate(p)
    d_sr = np.linalg.inv(std.map("eta", "sigma_r"))  # sigma_r as a function of eta at w_e = 0
    assert rel(alt.map("f", "eta"), std.map("f", "sigma_r") @ d_sr) < tolerance(sys, p, ("w_e", "eta")) * 10


def test_symbolic_map_is_a_sympy_matrix_expression_in_model_symbols():
    import sympy as sp

    cf = canonical("soft_synergy_elastic", False, 6)
    expr = cf.named("grasp_compliance")
    assert isinstance(expr, sp.MatrixExpr)
    names = {s.name for s in expr.free_symbols if isinstance(s, sp.MatrixSymbol)}
    assert names <= {"G", "J", "K_c", "K_q", "S", "K_sigma"}
    named = cf.named("grasp_compliance", expand=False)
    assert {s.name for s in named.free_symbols if isinstance(s, sp.MatrixSymbol)} == {"C_u"}


def test_expanded_sympy_map_evaluates_like_the_canonical_form():
    """cf.map(...) handed to SymPy's own explicit-matrix evaluation gives the same numbers."""
    import sympy as sp

    sys, p = _params("elastic", True, (4, 3, 1, 3, 5))
    cf = canonical("elastic", True, 3)
    num = cf.evaluate(p)
    for name in NAMES:
        expr = cf.named(name)
        subs = {sp.MatrixSymbol(k, *sys.parameters[k].sympy().shape): sp.Matrix(v) for k, v in p.items()}
        sizes = {s: p["J"].shape[1] if str(s) == "n_q" else p["J"].shape[0] for s in sys.size_symbols()}
        value = np.array(expr.subs(sizes).subs({k.subs(sizes): v for k, v in subs.items()}).doit(), dtype=float)
        assert rel(value, num.named(name)) < 1e-9, name


def test_trace_lists_every_dependent_column_once():
    cf = canonical("soft_synergy_elastic", True, 6)
    cols = [s.column for s in cf.steps]
    assert sorted(cols) == sorted(cf.outputs)
    text = cf.trace()
    for s in cf.steps:
        assert f"column {s.column}" in text and s.row in text


def test_default_inputs_per_stack():
    expected = {"rigid": ("w_e", "q"), "elastic": ("w_e", "q_r"), "hard_synergy": ("w_e", "sigma"),
                "soft_synergy": ("w_e", "sigma"), "soft_synergy_elastic": ("w_e", "sigma_r")}
    for stack, inputs in expected.items():
        assert canonical(stack, True, 6).inputs == inputs


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
def test_blocks_proved_spd_are_positive_definite(stack, preload):
    """The SPD proof (positive sums of congruences) behind codegen's Cholesky: every block it
    accepts is numerically positive definite; with preload (Q, U generic) it accepts none
    that involves them."""
    from fundamental.core.algebra import BlockEvaluator as Evaluator
    from fundamental.core.params import bind

    cf = canonical(stack, preload)
    sys, p = _params(stack, preload, (9, 8, 2, 6, 13))
    sizes, arrays = bind(sys, p)
    ev = Evaluator(arrays, sizes)
    for d in cf.definitions:
        block = ev(d.block)
        ev.arrays[d.sym.name] = np.linalg.inv(block)
        if d.sym.spd:
            assert np.allclose(block, block.T) and np.linalg.eigvalsh(block).min() > 0, d.sym.name
            assert not ({"Q", "U", "Sigma"} & {a.sym.name for a in d.block.atoms()})
    if not preload:
        assert all(d.sym.spd for d in cf.definitions)
