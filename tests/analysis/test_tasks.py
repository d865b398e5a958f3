"""Manipulation tasks and grasp classes against independent rank computations."""

import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from oracles import canonical, sizes_for, system

import fundamental as F
from fundamental import examples, tasks
from fundamental.core import dense
from fundamental.core.algebra import BlockEvaluator as Evaluator
from fundamental.core.params import bind


def null(a, scale=None):
    """Null space; singular values below 1e-9 of ``scale`` (default: a's own largest) count as zero."""
    if scale is None:
        return scipy.linalg.null_space(a, rcond=1e-9)
    u, s, vt = np.linalg.svd(a)
    return vt[int(np.sum(s > 1e-9 * scale)):].T


def rank(a, scale=None):
    if not a.size:
        return 0
    s = np.linalg.svd(a, compute_uv=False)
    return int(np.sum(s > 1e-9 * (scale if scale is not None else s[0])))


def test_precision_grasp_with_four_synergies_has_three_kinematic_grasp_displacements():
    """The issue's reference: S = I, k_sigma = 10, no preload. (An exact-zero test after a
    floating-point RREF finds 2.)"""
    g = examples.load("precision-grasp", synergies=np.eye(4), preload=None)
    t = tasks.task(g.system(), g.parameters(), zero=["w_e", "f"], nonzero=["u"])
    assert t.feasible and t.dimension == 3


def _instance(stack, preload, seed, n=(9, 8, 2)):
    sys = system(stack, preload)
    p = F.random_params(sys, sizes_for(sys, *n, 6), np.random.default_rng(seed))
    return sys, p


@pytest.mark.parametrize("stack", ["elastic", "soft_synergy_elastic", "hard_synergy"])
@given(seed=st.integers(0, 1000), n_c=st.integers(6, 10), n_q=st.integers(2, 9), n_s=st.integers(1, 2))
def test_task_dimensions_against_canonical_form_ranks(stack, seed, n_c, n_q, n_s):
    """Pure squeeze = rank(R_f N(R_u)); kinematic grasp displacements = rank(R_u N(R_f))."""
    sys, p = _instance(stack, False, seed, (n_c, n_q, n_s))
    num = canonical(stack, False).evaluate(p)
    R_f, R_u = num.named("controllable_internal_forces"), num.named("controllable_object_displacements")
    # scales of the terms that cancel (R_f = 0 exactly when n_c = n_w): not the maps' own norms
    KJS = p["K_c"] @ p["J"] @ p.get("S", np.eye(p["J"].shape[1]))
    f_scale = np.linalg.norm(KJS, 2)
    u_scale = np.linalg.norm(num.named("grasp_compliance"), 2) * np.linalg.norm(p["G"] @ KJS, 2)
    space = tasks.SolutionSpace(sys, p)
    assert space.task(["w_e", "u"], ["f"]).dimension == rank(R_f @ null(R_u, u_scale), f_scale)
    assert space.task(["w_e", "f"], ["u"]).dimension == rank(R_u @ null(R_f, f_scale), u_scale)


@pytest.mark.parametrize("preload", [False, True])
def test_every_basis_vector_solves_the_fge_with_its_pattern(preload):
    sys, p = _instance("soft_synergy_elastic", preload, 3)
    sizes, arrays = bind(sys, p)
    phi = dense.dense(sys, Evaluator(arrays, sizes))
    for name, (zero, nonzero) in tasks.named_tasks(sys).items():
        t = tasks.task(sys, p, zero, nonzero)
        if not t.feasible:
            continue
        x = np.vstack([t.basis[v] for v in sys.variable_names])
        assert np.abs(phi @ x).max() < 1e-9 * np.abs(phi).max() * max(1, np.abs(x).max()), name
        for v in zero:
            assert np.abs(t.basis[v]).max() < 1e-9, (name, v)
        combo = x @ np.random.default_rng(0).standard_normal(x.shape[1])  # a generic task motion
        offsets = np.cumsum([0] + [t.basis[v].shape[0] for v in sys.variable_names])[:-1]
        at = dict(zip(sys.variable_names, offsets, strict=True))
        for v in nonzero:
            assert np.abs(combo[at[v]:at[v] + t.basis[v].shape[0]]).max() > 1e-6, (name, v)


def integer_grasp(seed):
    """An integer-valued planar grasp: integer G, J and integer diagonal stiffness."""
    rng = np.random.default_rng(seed)
    G = rng.integers(-3, 4, (3, 4))
    J = rng.integers(-3, 4, (4, 3))
    return {"G": G, "J": J, "K_c": np.diag(rng.integers(1, 5, 4)), "K_q": np.diag(rng.integers(1, 5, 3))}


@pytest.mark.parametrize("seed", range(6))
def test_exact_and_numeric_paths_agree_on_integer_grasps(seed):
    sys = F.models.grasp("elastic", preload=False, n_w=3)
    exact = integer_grasp(seed)
    numeric = {k: v.astype(float) for k, v in exact.items()}
    a, b = tasks.all_named_tasks(sys, exact), tasks.all_named_tasks(sys, numeric)
    assert tasks.SolutionSpace(sys, exact).exact and not tasks.SolutionSpace(sys, numeric).exact
    for name in a:
        assert (a[name].feasible, a[name].dimension) == (b[name].feasible, b[name].dimension), name
    assert tasks.grasp_classes(exact) == tasks.grasp_classes(numeric)


def test_exact_path_with_sympy_symbols_values():
    sys = F.models.grasp("elastic", preload=False, n_w=3)
    p = {k: sp.Matrix(v) for k, v in integer_grasp(1).items()}
    p["K_c"] = p["K_c"] * sp.Rational(3, 2)
    t = tasks.task(sys, p, ["w_e"])
    assert t.feasible and t.dimension == 3  # internal motions: one per joint reference
    assert isinstance(t.basis["f"], sp.MatrixBase) and t.basis["w_e"].is_zero_matrix
    phi, _ = tasks._exact_phi(sys, p)
    x = sp.Matrix.vstack(*[t.basis[v] for v in sys.variable_names])
    assert (phi * x).is_zero_matrix  # exactly


@pytest.mark.parametrize("seed", range(5))
def test_grasp_classes_against_null_spaces(seed):
    rng = np.random.default_rng(seed)
    G = rng.standard_normal((3, 4)) @ np.diag([1, 1, 1, 0]) if seed % 2 else rng.standard_normal((3, 4))
    J = rng.standard_normal((4, 5)) if seed < 3 else rng.standard_normal((4, 2))
    classes = tasks.grasp_classes({"G": G, "J": J})
    expect = {"graspable": null(G).shape[1], "indeterminate": null(G.T).shape[1], "redundant": null(J).shape[1],
              "defective": null(J.T).shape[1], "hyperstatic": null(np.vstack([J.T, G])).shape[1]}
    assert {k: v[1] for k, v in classes.items()} == expect
    assert all(v[0] == (v[1] > 0) for v in classes.values())


def test_bad_task_input():
    sys, p = _instance("elastic", False, 0)
    with pytest.raises(F.ModelError, match=r"unknown variable 'v' in the task"):
        tasks.task(sys, p, zero=["v"])
    with pytest.raises(F.ModelError, match=r"\['u'\] are asked to be both zero and non-zero"):
        tasks.task(sys, p, zero=["u"], nonzero=["u"])
    with pytest.raises(F.ParameterError, match=r"^rtol: expected a number in \(0, 1\)"):
        tasks.task(sys, p, rtol=0)
    empty = F.BlockSystem("empty", [], [], {}, {}, ())
    with pytest.raises(F.ModelError, match=r"^system: an empty system"):
        tasks.SolutionSpace(empty, {})


def _without(p, name):
    return {k: v for k, v in p.items() if k != name}


ELASTIC = F.models.grasp("elastic", preload=False, n_w=3)
k = sp.Symbol("k", positive=True)
HOSTILE_EXACT = [
    # the exact path read every matrix before asking whether all were given: a KeyError
    (lambda p: _without(p, "K_q"), r"^params: missing parameter\(s\) \['K_q'\]"),
    (lambda p: p | {"X": np.eye(2, dtype=int)}, r"^params: unknown parameter\(s\) \['X'\]"),
    # a stiffness is SPD on every path: -I, a non-symmetric one, one singular, -k I for k > 0
    (lambda p: p | {"K_c": -np.eye(4, dtype=int)}, r"^K_c: a stiffness must be positive definite"),
    (lambda p: p | {"K_q": np.diag([1, 0, 2])}, r"^K_q: a stiffness must be positive definite"),
    (lambda p: p | {"K_c": np.eye(4, dtype=int) + np.eye(4, k=1, dtype=int)}, r"^K_c: a stiffness must be symmetric"),
    (lambda p: p | {"K_c": -k * sp.eye(4)}, r"^K_c: a stiffness must be positive definite; this one is not"),
    (lambda p: p | {"K_c": np.ones((4, 3), dtype=int)}, r"^size conflict on n_c: .* but K_c \(4, 3\)"),
    # entries: complex, infinite, text, booleans; shapes that disagree
    (lambda p: p | {"K_c": sp.I * sp.eye(4)}, r"^K_c\[0, 0\]: entries must be finite real"),
    (lambda p: p | {"G": sp.Matrix(3, 4, lambda i, j: sp.oo if i == j == 0 else 1)},
     r"^G\[0, 0\]: entries must be finite real"),
    (lambda p: p | {"G": [["1", 0, 0, 0]] * 3}, r"^G\b"),
    (lambda p: p | {"J": np.array([[True, 0, 0]] * 4, dtype=object)}, r"^J\b"),
    (lambda p: p | {"K_q": np.eye(4, dtype=int)}, r"^size conflict on n_q"),
    (lambda p: p | {"G": [[1, 0, 0, 0], [0, 1]]}, r"^G: expected a rectangular matrix"),
    (lambda p: p | {"G": None}, r"^G\b"),
    (lambda p: [p], r"^params: expected a dict"),
]


@pytest.mark.parametrize("make, pattern", HOSTILE_EXACT)
def test_the_exact_path_refuses_what_the_numeric_path_refuses(make, pattern):
    """Exact task analysis checks its matrices as ``bind`` checks numbers, before any SymPy work."""
    with pytest.raises(F.FundamentalError, match=pattern):
        tasks.task(ELASTIC, make(integer_grasp(2)), ["w_e"])


def test_the_exact_path_takes_a_symbolic_positive_stiffness():
    """k I with k > 0 is SPD for every k: the internal motions are one per joint reference, as with numbers."""
    p = integer_grasp(1) | {"K_c": k * sp.eye(4)}
    t = tasks.task(ELASTIC, p, ["w_e"])
    assert t.feasible and t.dimension == tasks.task(ELASTIC, integer_grasp(1), ["w_e"]).dimension == 3


@pytest.mark.parametrize("kw, error, pattern", [
    (dict(rtol=float("nan")), F.ParameterError, "^rtol"), (dict(rtol=True), F.ParameterError, "^rtol"),
    (dict(rtol="1e-9"), F.ParameterError, "^rtol"), (dict(rtol=1.5), F.ParameterError, "^rtol"),
    (dict(zero="w_e"), F.ModelError, "^zero: expected a list"), (dict(nonzero=[3]), F.ModelError, "^nonzero"),
    (dict(zero=None), F.ModelError, "^zero"), (dict(nonzero=["v"]), F.ModelError, "^nonzero: unknown variable 'v'"),
])
def test_task_refuses_hostile_arguments_by_name(kw, error, pattern):
    sys, p = _instance("elastic", False, 0)
    with pytest.raises(error, match=pattern):
        tasks.task(sys, p, **kw)
    with pytest.raises(F.ModelError, match="^system"):
        tasks.task("FGE", p)


@pytest.mark.parametrize("params, pattern", [
    ({"G": np.eye(3)}, "^params: expected a dict with the grasp matrix G and the hand Jacobian J"),
    ({"G": np.eye(3), "J": np.eye(4)}, r"^G, J: .*disagree on n_c"),
    ({"G": [[1.0, True, 0.0]] * 3, "J": np.eye(3)}, r"^G: expected real numbers, got booleans"),
    ({"G": np.eye(3), "J": np.full((3, 3), np.nan)}, r"^J: non-finite"),
    ({"G": np.eye(3, dtype=int), "J": sp.I * sp.eye(3)}, r"^J\[0, 0\]"),
    ({"G": np.eye(3), "J": np.ones(3)}, r"^J: expected an array of 2 dimensions"),
    ([np.eye(3)], "^params"),
])
def test_grasp_classes_refuse_hostile_matrices(params, pattern):
    with pytest.raises(F.ParameterError, match=pattern):
        tasks.grasp_classes(params)


def test_cli_tasks(capsys):
    from fundamental.cli import main

    assert main(["tasks", "precision-grasp", "--identity-synergies"]) == 0
    out = capsys.readouterr().out
    assert "kinematic_grasp_displacement: zero ['w_e', 'f'], non-zero ['u']: feasible, dimension 3" in out
    assert "graspable yes (dim 1)" in out
    assert main(["tasks", "power-grasp"]) == 0
    assert "pure_squeeze" in capsys.readouterr().out
