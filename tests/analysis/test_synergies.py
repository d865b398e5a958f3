"""Adaptive synergies as an actuation level, and their equivalence with soft synergies."""

import numpy as np
import pytest
from oracles import assert_blocks_close, tolerance

import fundamental as F
from fundamental import examples, synergies


@pytest.mark.parametrize("preload", [False, True])
def test_adaptive_level_against_dense_and_closed_form(preload):
    sys = F.models.grasp("adaptive_synergy", preload=preload)
    p = F.random_params(sys, {"n_c": 9, "n_q": 8, "n_s": 2}, np.random.default_rng(1))
    num, ref = F.canonical_form(sys).evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], tolerance(sys, p))
    if not preload:  # the soft-synergy closed form of docs/theory/canonical-forms.md with S -> S_a, compliance -> C_a
        S_a, C_a = synergies.adaptive_maps(p["R"], p["E"])
        G, J = p["G"], p["J"]
        K = np.linalg.inv(np.linalg.inv(p["K_c"]) + J @ C_a @ J.T)
        C_g = np.linalg.inv(G @ K @ G.T)
        R_f = (np.eye(9) - K @ G.T @ C_g @ G) @ K @ J @ S_a
        assert np.allclose(num.named("controllable_internal_forces"), R_f)
        assert np.allclose(num.named("grasp_compliance"), C_g)


def test_adaptive_maps_solve_the_tendon_rows():
    rng = np.random.default_rng(2)
    R, A = rng.standard_normal((2, 6)), rng.standard_normal((6, 6))
    E = A @ A.T + 6 * np.eye(6)
    S_a, C_a = synergies.adaptive_maps(R, E)
    sigma, tau = rng.standard_normal(2), rng.standard_normal(6)
    q = S_a @ sigma - C_a @ tau
    eta = np.linalg.solve(R @ np.linalg.solve(E, R.T), sigma + R @ np.linalg.solve(E, tau))
    assert np.allclose(R @ q, sigma) and np.allclose(E @ q, R.T @ eta - tau)
    assert np.allclose(C_a @ R.T, 0)  # the tendon direction is rigid


def test_softhand_matched_soft_synergies_reproduce_the_adaptive_hand():
    adaptive, matched, naive = examples.softhand_like()
    forms = {g.name: F.canonical_form(g.system()).evaluate(g.parameters()) for g in (adaptive, matched, naive)}
    a = forms["softhand-adaptive"]
    J = adaptive.parameters()["J"]
    S_a, C_a = synergies.adaptive_maps(adaptive.parameters()["R"], adaptive.parameters()["E"])
    for g, expect in ((matched, True), (naive, False)):
        b = forms[g.name]
        same = all(np.allclose(a.named(n), b.named(n), rtol=1e-9, atol=1e-12) for n in a.names)
        check = synergies.equivalence(J, S_a, synergies.soft_compliance(g.parameters()["K_q"]), S_a, C_a)
        assert same == expect == check["equivalent"], g.name
        assert check["spans agree"]  # both use S = S_a: only the compliance differs
    assert adaptive.parameters()["R"].shape == (1, 6)  # one actuator, six joints


def test_adaptive_bad_input():
    with pytest.raises(F.ModelError, match=r"adaptive_synergy acts on rigid joints and stands alone"):
        F.models.grasp(["elastic_joints", "adaptive_synergy"])
    adaptive, _, _ = examples.softhand_like()
    adaptive.tendon_routing = np.ones((1, 5))
    with pytest.raises(F.ParameterError, match=r"tendon_routing \(R\): expected shape \(n_s, 6\)"):
        adaptive.parameters()


def test_adaptive_and_soft_maps_refuse_hostile_matrices_by_name():
    """A singular E or R E^-1 R^T was a raw LinAlgError; booleans and text were converted."""
    from fundamental.analysis import synergies as SY

    R, E = np.ones((1, 3)), np.eye(3)
    S_a, C_a = SY.adaptive_maps(R, E)
    assert np.allclose(R @ S_a, 1.0) and np.allclose(C_a @ R.T, 0.0, atol=1e-12)  # R S_a = I, C_a R^T = 0
    for value, name in (([[True, 1.0, 1.0]], "R"), ("R", "R"), (np.ones(3), "R"), (np.ones((2, 3)), "R"),
                        ([[1.0, np.nan, 1.0]], "R")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            SY.adaptive_maps(value, E)
    for value in (np.zeros((3, 3)), -np.eye(3), np.eye(2), "E", True, np.eye(3) + np.eye(3, k=1)):
        with pytest.raises(F.ParameterError, match=r"^E\b"):
            SY.adaptive_maps(R, value)
    assert np.allclose(SY.soft_compliance(2 * np.eye(3)), np.eye(3) / 2)
    for kw, name in ((dict(K_q=np.zeros((3, 3))), "K_q"), (dict(K_q=2.0), "K_q"), (dict(S=np.ones((2, 1))), "S"),
                     (dict(K_sigma=-1.0), "K_sigma"), (dict(S=[[True]] * 3), "S")):
        args = {"K_q": np.eye(3), "S": np.ones((3, 1)), "K_sigma": 1.0} | kw
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            SY.soft_compliance(**args)
    for kw, name in ((dict(A="A"), "A"), (dict(B=np.ones((2, 1))), "B"), (dict(rtol=0.0), "rtol"),
                     (dict(rtol=True), "rtol")):
        args = {"A": np.ones((3, 1)), "B": np.ones((3, 1))} | kw
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            SY.same_span(**args)


def test_equivalence_compares_the_contact_compliances_to_rtol_relative():
    """The comparison tolerated rtol * 1e3: compliances 100 times apart were equivalent at
    rtol = 0.5, and 1.9 times apart at rtol = 1e-3."""
    from fundamental.analysis import synergies as SY

    rng = np.random.default_rng(0)
    J, S, C = rng.standard_normal((4, 4)), rng.standard_normal((4, 2)), 0.1 * np.eye(4)
    for factor, rtol in ((100.0, 0.5), (1.9, 1e-3), (1 + 1e-3, 1e-9), (1 + 1e-4, 1e-5)):
        assert not SY.equivalence(J, S, C, S, factor * C, rtol=rtol)["contact compliances agree"], (factor, rtol)
    for factor, rtol in ((1 + 1e-12, 1e-9), (1 + 1e-4, 1e-3)):
        assert SY.equivalence(J, S, C, S, factor * C, rtol=rtol)["equivalent"], (factor, rtol)
    for scale in (1e-200, 1e80):  # relative: the same answer in any units
        assert SY.equivalence(J, S, scale * C, S, scale * C)["equivalent"]
        assert not SY.equivalence(J, S, scale * C, S, 1.01 * scale * C, rtol=1e-3)["equivalent"]


def test_soft_compliance_checks_k_sigma_without_s():
    """K_sigma = -I without S was accepted unread; the docstring refuses a non-SPD K_sigma."""
    from fundamental.analysis import synergies as SY

    for K_sigma in (-np.eye(1), -1.0, np.zeros((2, 2)), [[np.nan]], "K"):
        with pytest.raises(F.ParameterError, match=r"^K_sigma\b"):
            SY.soft_compliance(np.eye(3), None, K_sigma)
    assert np.allclose(SY.soft_compliance(np.eye(3), None, 2.0), np.eye(3))  # no S: no synergy term


def test_a_compliance_past_double_precision_is_refused_by_name():
    """K_sigma = 1e-320 I (positive, subnormal) gave an all-NaN compliance with no word."""
    from fundamental.analysis.synergies import soft_compliance

    with pytest.raises(F.ParameterError, match="K_q, K_sigma: the compliance is not finite"):
        soft_compliance(np.eye(5), np.ones((5, 2)), 1e-320 * np.eye(2))
