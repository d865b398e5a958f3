"""Compliance regulation (manifold.regulation): a target reached by another route (an equilibrium
held at the same pose with other controls) is reached to 1e-6 with the object still to 1e-8, on
the planar precision grasp with VSA joints and the Allegro hand with two synergies and VSA; an
unreachable target says what limits it."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ParameterError
from fundamental.manifold import EquilibriumEquations, hold, regulate
from fundamental.studies.examples import with_variable_stiffness


@pytest.fixture(scope="module")
def planar():
    return EquilibriumEquations(with_variable_stiffness(F.examples.load("precision-grasp")))


def reachable_target(eqs, change):
    """C_g of the equilibrium that holds the object at its reference pose under other controls."""
    ref = eqs.reference()
    x = eqs.input_vector(ref.inputs) + change
    other = hold(eqs, ref.pose, ref.with_inputs(**eqs.input_dict(x)))
    assert np.abs(eqs.displacement(other)).max() < 1e-12
    return eqs.compliance(other)


def test_a_reachable_compliance_is_reached_with_the_object_still(planar):
    change = np.r_[np.zeros(3), [0.05, -0.02, 0.03, 0.01], [0.5, 0.3, -0.2, 0.6]]
    target = reachable_target(planar, change)
    run = regulate(planar, target, tol=1e-8)
    print("regulation errors", " ".join(f"{e:.1e}" for e in run.errors))
    assert run.reached
    C = planar.compliance(run.equilibria[-1])
    assert np.abs(C - target).max() / np.abs(target).max() < 1e-6
    assert max(run.displacements) < 1e-8
    assert all(e.residual < 1e-9 for e in run.equilibria)  # every step back on the manifold


def test_directions_and_eigenvalues(planar):
    run = regulate(planar, [0.3], kind="directions", directions=[[1.0, 0.0, 0.0]])
    assert run.reached and abs(planar.compliance(run.equilibria[-1])[0, 0] - 0.3) < 1e-6 * 0.3
    ev = np.linalg.eigvalsh((lambda C: (C + C.T) / 2)(planar.compliance(planar.reference())))
    run = regulate(planar, [0.9 * ev[0]], kind="eigenvalues")
    C = planar.compliance(run.equilibria[-1])
    assert run.reached and abs(np.linalg.eigvalsh((C + C.T) / 2)[0] - 0.9 * ev[0]) < 1e-6 * ev[0]


def test_allegro_with_two_synergies_and_vsa():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eqs = EquilibriumEquations(with_variable_stiffness(F.examples.load("allegro-sphere", synergies="two")))
    C0 = eqs.compliance(eqs.reference())
    run = regulate(eqs, 0.8 * C0, entries=[(0, 0), (1, 1)], tol=1e-8)
    C = eqs.compliance(run.equilibria[-1])
    assert run.reached and max(abs(C[i, i] - 0.8 * C0[i, i]) / C0[i, i] for i in (0, 1)) < 1e-6
    assert max(run.displacements) < 1e-8


def test_an_unreachable_target_says_what_limits_it(planar):
    C0 = planar.compliance(planar.reference())
    run = regulate(planar, 0.3 * C0)  # every entry at once: 9 values, 5 free directions
    assert not run.reached and run.status == "out of reach"
    assert any("span 5 directions" in lim for lim in run.limits)
    assert max(run.displacements) < 1e-8


def test_bad_targets_are_refused(planar):
    with pytest.raises(ParameterError, match="C_g is 3 x 3"):
        regulate(planar, np.eye(2))
    with pytest.raises(ParameterError, match="one 3-vector per target value"):
        regulate(planar, [0.3, 0.2], kind="directions", directions=[[1, 0, 0]])
    with pytest.raises(ParameterError, match="^kind: unknown 'trace'"):
        regulate(planar, np.eye(3), kind="trace")
    with pytest.raises(ParameterError, match="unknown control 'sigma_r'"):
        regulate(planar, np.eye(3), controls=["sigma_r"])


def test_friction_limits_the_regulation_and_says_so(planar):
    """Lowering C_g[x, x] to 0.6 of its value leans the contact forces 43 degrees off the normal
    (margin -0.94 at mu = 1 without friction limits); with cones of 1.05 the run stops at their
    edge, forces inside, and names the contacts."""
    C0 = planar.compliance(planar.reference())
    free = regulate(planar, 0.6 * C0, entries=[(0, 0)])
    assert free.reached and planar.friction_margins(free.equilibria[-1].forces, 1.05).min() < 0
    held = regulate(planar, 0.6 * C0, entries=[(0, 0)], friction=1.05)
    assert held.status == "out of reach"
    assert any("friction cones of contacts [0, 1]" in lim for lim in held.limits)
    assert all(planar.friction_margins(e.forces, 1.05).min() >= 0 for e in held.equilibria)


@pytest.mark.parametrize("directions, why", [
    ([[0.0, 0.0, 0.0]], "row 0 has zero length"),
    ([[1e-320, 0.0, 0.0]], "row 0 has zero length"),
    ([[np.nan, 0.0, 1.0]], "non-finite"),
    ([[1.0, 0.0]], r"expected shape \(1, 3\)"),
    ([[True, False, False]], "booleans"),
    ([[1j, 0, 0]], "complex"),
    (None, "needs one 3-vector"),
])
def test_a_bad_direction_is_refused_by_name_before_any_solve(planar, directions, why):
    """A zero direction used to reach LAPACK (a division by its zero norm, then NaN in an SVD)."""
    with pytest.raises(ParameterError, match=why) as e:
        regulate(planar, [0.3], kind="directions", directions=directions)
    assert str(e.value).startswith("directions")


@pytest.mark.parametrize("kwargs, name", [
    (dict(tol=0.0), "tol"), (dict(tol=True), "tol"), (dict(max_step=float("nan")), "max_step"),
    (dict(max_steps=2.5), "max_steps"), (dict(max_steps=10**12), "max_steps"), (dict(friction=-1.0), "friction"),
    (dict(entries=[(0, 3)]), "entries"), (dict(entries=[(0.0, 1)]), "entries"), (dict(entries=[(True, 1)]), "entries"),
    (dict(entries="00"), "entries"), (dict(controls="q_r"), "controls"), (dict(controls=[]), "controls"),
])
def test_bad_regulation_arguments_are_refused_by_name(planar, kwargs, name):
    with pytest.raises(ParameterError) as e:
        regulate(planar, 0.9 * planar.compliance(planar.reference()), **kwargs)
    assert str(e.value).startswith(name)


def test_a_start_outside_the_cones_is_named_as_a_limit(planar):
    """The precision grasp's reference forces lean 45 degrees (f_n = |f_t|), so cones of 0.5 leave
    each margin at (0.5 - 1) f_n = -0.5 at the start: the run says so, not only "friction cones"."""
    C0 = planar.compliance(planar.reference())
    run = regulate(planar, 0.8 * C0, entries=[(0, 0)], friction=0.5)
    assert run.limits[0].startswith("the start is already outside the friction cones of contacts [0, 1] "
                                    "(margins [-0.5, -0.5])")
