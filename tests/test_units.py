"""Results do not depend on units. Scaling every stiffness and every force by s = 10^k (the SPD
stiffnesses K_c, K_q, K_sigma and the preload terms Q, U, Sigma, Q_b, U_b, which are forces times
lengths, hence the forces and loads they stand for) is the same problem written in other units:
forces change by s, displacements not. So each map M[a, b] = d a / d b changes by s^(w(a) - w(b)),
w = 1 for a force (kind ``force`` or ``wrench``: f, tau, eta, w_e) and 0 for a displacement
(u, q, sigma, sigma_r, ...), per docs/theory/canonical-forms.md: the grasp compliance C_g =
M[u, w_e] by 1/s, the force transmission T_f = M[f, w_e] by 1, the internal forces R_f =
M[f, sigma_r] by s. Neither the closed forms (``cf.evaluate``) nor the dense solve
(``numeric_canonical_form``) may change a status (success, SingularPivot, AccuracyWarning) or a
rank on the way, for k from -30 to 30; before the scaling was covariant, 1e-30 raised
SingularPivot and 1e30 warned of an estimated error of 1e1 on a form accurate to 1e-13.
"""

import warnings
from functools import lru_cache

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import fundamental as F
from fundamental.core.tolerance import block_errors, numeric_rank

MODELS = {
    # n_c > n_w: R_f is not zero (with n_c = n_w = 6 it is round-off, whose rank means nothing)
    "grasp": (lambda: F.models.grasp("soft_synergy_elastic"), {"n_c": 9, "n_q": 5, "n_s": 2}),
    "grasp-no-preload": (lambda: F.models.grasp("soft_synergy_elastic", preload=False), {"n_c": 9, "n_q": 5, "n_s": 2}),
    "humanoid": (lambda: F.models.humanoid(joints="elastic", geometric=True, com=True), {"n_c": 9, "n_q": 7}),
}


@lru_cache(maxsize=None)
def model(name):
    make, sizes = MODELS[name]
    system = make()
    return system, F.canonical_form(system), sizes


def stiffness_like(system) -> set:
    """The parameters in force units per length: SPD stiffnesses and preload (geometric) terms."""
    return {n for n, p in system.parameters.items() if p.structure == "spd" or p.preload}


def weight(system, name) -> int:
    return 1 if system.variable(name).kind in ("force", "wrench") else 0


def run(path, system, cf, params):
    """(status, form): the status is 'ok', 'inaccurate' (an AccuracyWarning) or the error's name."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            form = cf.evaluate(params) if path == "closed forms" else F.numeric_canonical_form(system, params)
        except F.FundamentalError as e:
            return type(e).__name__, None
    inaccurate = any(issubclass(w.category, F.errors.AccuracyWarning) for w in caught)
    return ("inaccurate" if inaccurate else "ok"), form


def in_reference_units(system, form, s) -> dict:
    """The maps of a form computed at scale s, brought back to s = 1 by the units alone."""
    return {(o, i): form.map(o, i) / s ** (weight(system, o) - weight(system, i)) for o, i in form.pairs()}


def rank(system, maps, key) -> int:
    """The block's numeric rank, 0 for a block that is round-off (below 1e-8 of the largest block
    in the same units, e.g. M[q_r, w_e] where the synergies fix q_r)."""
    d = weight(system, key[0]) - weight(system, key[1])
    same = [np.linalg.norm(m) for (o, i), m in maps.items() if weight(system, o) - weight(system, i) == d]
    if np.linalg.norm(maps[key]) <= 1e-8 * max(same):
        return 0
    return numeric_rank(maps[key])


@settings(max_examples=12, deadline=None)
@given(k=st.integers(-30, 30), seed=st.integers(0, 3), name=st.sampled_from(sorted(MODELS)),
       path=st.sampled_from(["closed forms", "dense"]))
def test_units_scale_the_maps_and_change_no_status_or_rank(k, seed, name, path):
    system, cf, sizes = model(name)
    params = F.random_params(system, sizes, np.random.default_rng(seed))
    s = 10.0 ** k
    scaled = {n: v * s if n in stiffness_like(system) else v for n, v in params.items()}
    status, ref = run(path, system, cf, params)
    status_s, form = run(path, system, cf, scaled)
    assert status == "ok" and status_s == status, (status, status_s)
    back = in_reference_units(system, form, s)
    errors = block_errors(back, {key: ref.map(*key) for key in ref.pairs()})
    assert max(errors.values()) < 1e-9, errors
    for key in ref.pairs():  # every block's rank, relative to its own norm, is the same
        assert rank(system, back, key) == rank(system, {k: ref.map(*k) for k in ref.pairs()}, key), key
    # the accuracy estimate is about the same problem: the scaled matrices differ by powers of two
    assert form.accuracy.condition <= 64 * ref.accuracy.condition and ref.accuracy.condition <= 64 * form.accuracy.condition


def test_the_named_blocks_scale_as_their_units_say():
    """C_g by 1/s, T_f by 1, R_f by s, at the extremes k = -30 and 30, on both paths."""
    system, cf, sizes = model("grasp")
    params = F.random_params(system, sizes, np.random.default_rng(7))
    ref = cf.evaluate(params)
    for k in (-30, 30):
        s = 10.0 ** k
        scaled = {n: v * s if n in stiffness_like(system) else v for n, v in params.items()}
        for form in (cf.evaluate(scaled), F.numeric_canonical_form(system, scaled)):
            for name, power in (("grasp_compliance", -1), ("force_transmission", 0), ("controllable_internal_forces", 1)):
                got, want = form.named(name), ref.named(name) * s ** power
                assert np.abs(got - want).max() <= 1e-9 * np.abs(want).max(), (k, name)


def test_a_real_humanoid_stance_in_other_units():
    """The talos stance (pinocchio's model, four contacts, 130 x 130 Phi_D) carries round-off
    entries of 1e-19 beside 300 in its geometric stiffnesses. In any units from 1e-20 to 1e20 the
    dense solve succeeds without a warning, its maps scale as their units say, and its condition
    estimate stays within a factor 64 of the reference units' (it was 1e17 and SingularPivot at
    1e+-20, and a weighting of every non-zero alike failed even in the model's own units)."""
    from fundamental.robots.humanoid import Humanoid

    robot = Humanoid("talos")
    stance = robot.stance(robot.feet() + robot.hands())
    system, params = stance.system("elastic", True, False), stance.params("elastic", True, False)
    status, ref = run("dense", system, None, params)
    assert status == "ok"
    for k in (-20, 20):
        s = 10.0 ** k
        status_s, form = run("dense", system, None, {n: v * s if n in stiffness_like(system) else v
                                                     for n, v in params.items()})
        assert status_s == "ok"
        back = in_reference_units(system, form, s)
        errors = block_errors(back, {key: ref.map(*key) for key in ref.pairs()})
        assert max(errors.values()) < 1e-9, errors
        assert form.accuracy.condition <= 64 * ref.accuracy.condition
