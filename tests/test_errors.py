"""Every bad input of the core gets a clear error naming the field and shapes (issue item 7)."""

import numpy as np
import pytest
from oracles import canonical, system

import fundamental as F


@pytest.fixture
def full():
    sys = system("soft_synergy_elastic", True)
    p = F.random_params(sys, {"n_c": 9, "n_q": 8, "n_s": 2}, np.random.default_rng(0))
    return sys, canonical("soft_synergy_elastic", True), p


def _raises(exc, match, f):
    with pytest.raises(exc, match=match):
        f()


@pytest.mark.parametrize("path", ["evaluate", "dense"])
def test_parameter_errors(full, path):
    sys, cf, p = full
    run = cf.evaluate if path == "evaluate" else (lambda q: F.numeric_canonical_form(sys, q))

    q = {k: v for k, v in p.items() if k != "Q"}
    _raises(F.ParameterError, r"missing parameter\(s\) \['Q'\]", lambda: run(q))
    q = dict(p, X=np.eye(2))
    _raises(F.ParameterError, r"unknown parameter\(s\) \['X'\]", lambda: run(q))
    q = dict(p, J=np.zeros((9, 7)))
    _raises(F.ParameterError, r"size conflict on n_q: J \(9, 7\).*gives n_q = 7.*Q \(8, 8\)", lambda: run(q))
    q = dict(p, G=np.zeros((5, 9)))
    _raises(F.ParameterError, r"G: expected shape \(6, n_c\), got \(5, 9\)", lambda: run(q))
    q = dict(p, S=np.zeros(8))
    _raises(F.ParameterError, r"S: expected a 2-D array of shape \(n_q, n_s\), got 1-D", lambda: run(q))
    J = p["J"].copy()
    J[1, 2] = np.inf
    _raises(F.ParameterError, r"J: non-finite value inf at index \(1, 2\)", lambda: run(dict(p, J=J)))
    _raises(F.ParameterError, r"size conflict on n_c: .* K_c \(9, 8\) \(expected \(n_c, n_c\)\)",
            lambda: run(dict(p, K_c=np.ones((9, 8)))))
    K = p["K_q"] + np.triu(np.ones((8, 8)), 1)
    _raises(F.ParameterError, r"K_q: a stiffness must be symmetric", lambda: run(dict(p, K_q=K)))
    _raises(F.ParameterError, r"K_sigma: a stiffness must be positive definite; smallest eigenvalue",
            lambda: run(dict(p, K_sigma=-p["K_sigma"])))
    # past the README's cap (checks.MAX_MAGNITUDE = 1e100) a product of two entries overflows: refused by name
    big = np.abs(p["K_c"]).max() * 1e300
    _raises(F.ParameterError, r"K_c: value .* at index \(\d+, \d+\) is beyond 1e\+100 in magnitude",
            lambda: run(dict(p, K_c=p["K_c"] * 1e300)))
    assert not np.isfinite(big * big)  # the reason for the cap
    J = p["J"].copy()
    J[0, 1] = -2e100
    _raises(F.ParameterError, r"J: value -2e\+100 at index \(0, 1\) is beyond 1e\+100", lambda: run(dict(p, J=J)))


def test_singular_pivot_names_the_block_and_rank(full):
    sys, cf, p = full
    G = p["G"].copy()
    G[3:] = G[:3]  # rank 3: the object cannot be held in 6 directions
    with pytest.raises(F.SingularPivot, match=r"pivot block C_u := .* \(row object_equilibrium, column u\) "
                                              r"is singular on these numbers: numeric rank 3 of 6") as e:
        cf.evaluate(dict(p, G=G))
    assert e.value.rank == 3 and e.value.block == "C_u"
    with pytest.raises(F.SingularPivot, match=r"Phi_D \(\d+ x \d+\) .* numeric rank"):
        F.numeric_canonical_form(sys, dict(p, G=G))


def test_replay_names_the_singular_pivot(full):
    from fundamental.analysis.verification import replayed
    sys, cf, p = full
    with pytest.raises(F.SingularPivot, match=r"row object_equilibrium, column u"):
        replayed(cf, dict(p, G=np.zeros_like(p["G"])))


def test_input_errors():
    sys = system("soft_synergy_elastic", True)
    _raises(F.InadmissibleInputs, r"inputs \(u, q\) have total size n_q \+ 6, but .* has n_s \+ 6",
            lambda: F.canonical_form(sys, ("u", "q")))
    _raises(F.ModelError, r"unknown variable 'zeta'", lambda: F.canonical_form(sys, ("w_e", "zeta")))
    _raises(F.InadmissibleInputs, r"name a variable twice", lambda: F.canonical_form(sys, ("w_e", "w_e")))
    _raises(F.InadmissibleInputs, r"inputs: expected a non-empty list or tuple", lambda: F.canonical_form(sys, "w_e"))


def test_inadmissible_inputs_name_the_columns_without_pivot():
    """Planar, n_c = 4 = n_w + n_s: c_o alone has the right size, but c_o = G^T u then asks
    4 equations of the 3 object coordinates: Phi_D is rank deficient."""
    sys = F.models.grasp("soft_synergy_elastic", n_w=3, sizes={"n_c": 4, "n_q": 4, "n_s": 1})
    with pytest.raises(F.InadmissibleInputs, match=r"inputs \(c_o\) are not admissible: no pivot exists in "
                                                   r"block column\(s\) u.*numeric rank 28 < 29.*n_c=4"):
        F.canonical_form(sys, ("c_o",))


def test_rigid_redundant_hand_cannot_take_torque_inputs():
    """Without preload, a rigid hand with n_q > n_c has joint motions (ker J) that torques
    do not fix: (w_e, tau) is not admissible at the generic sizes n_c=12, n_q=16."""
    sys = system("rigid", False)
    with pytest.raises(F.InadmissibleInputs, match=r"no pivot exists in block column\(s\) q"):
        F.canonical_form(sys, ("w_e", "tau"))
    cf = F.canonical_form(sys, ("w_e", "tau"), generic_sizes={"n_c": 12, "n_q": 6})
    assert "q" in cf.outputs


def test_named_block_needs_its_input():
    cf = canonical("soft_synergy_elastic", True, 6, ("u", "sigma_r"))
    _raises(F.InadmissibleInputs, r"grasp_compliance is M\[u, w_e\], which needs w_e", lambda: cf.named("grasp_compliance"))
    _raises(F.ModelError, r"unknown named block 'stiffness'", lambda: cf.named("stiffness"))
    _raises(F.ModelError, r"'w_e' is not an input", lambda: cf.map("f", "w_e"))


def test_model_errors():
    _raises(F.ModelError, r"unknown stack 'soft'", lambda: F.models.grasp("soft"))
    _raises(F.ModelError, r"unknown level 'tendons'", lambda: F.models.grasp(["tendons"]))
    _raises(F.ModelError, r"elastic_joints acts on q and must come first",
            lambda: F.models.grasp(["synergy", "elastic_joints"]))
    _raises(F.ModelError, r"elastic_synergy needs a synergy level", lambda: F.models.grasp(["elastic_synergy"]))
    _raises(F.ModelError, r"repeats a level", lambda: F.models.grasp(["synergy", "synergy"]))
    _raises(F.ModelError, r"n_w must be 6 \(spatial\), 3 \(planar\)", lambda: F.models.grasp("rigid", n_w=4))
    _raises(F.ModelError, r"unknown sizes \['n_x'\]", lambda: F.models.grasp("rigid", sizes={"n_x": 3}))
    _raises(F.ModelError, r"size n_c must be a positive integer", lambda: F.models.grasp("rigid", sizes={"n_c": 0}))
    _raises(F.ModelError, r"unknown pivot policy", lambda: F.canonical_form(system("rigid", True), policies=["x"]))


def test_random_params_size_errors():
    sys = system("rigid", True)
    _raises(F.ParameterError, r"size n_q is not given", lambda: F.random_params(sys, {"n_c": 4}, np.random.default_rng()))
    _raises(F.ParameterError, r"unknown size\(s\) \['n_s'\]",
            lambda: F.random_params(sys, {"n_c": 4, "n_q": 3, "n_s": 2}, np.random.default_rng()))
    _raises(F.ParameterError, r"size n_w is fixed to 6",
            lambda: F.random_params(sys, {"n_c": 4, "n_q": 3, "n_w": 3}, np.random.default_rng()))
