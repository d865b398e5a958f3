"""Continuation along the equilibrium manifold (manifold.continuation): it retraces its path,
its pull and slip events sit where the forces cross their bounds (checked on equilibria solved
on both sides), and a fold ahead is reported where the FGM's smallest singular value collapses."""

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ParameterError
from fundamental.manifold import EquilibriumEquations, solve, trace


@pytest.fixture(scope="module")
def eqs():
    return EquilibriumEquations(F.examples.load("precision-grasp"))


def test_the_path_retraces_to_its_start(eqs):
    out = trace(eqs, {"q_r": [0.5, 0.3, -0.5, -0.3], "w_e": [0.2, -0.3, 0.05]})
    assert out.complete and len(out.t) > 3
    back = trace(eqs, {"q_r": np.zeros(4), "w_e": np.zeros(3)}, start=out.equilibria[-1])
    assert back.complete
    assert np.abs(eqs.coordinates(back.equilibria[-1]) - eqs.coordinates(eqs.reference())).max() < 1e-8
    # every equilibrium on the way solves the equations at its own inputs
    assert max(e.residual for e in out.equilibria) < 1e-9


def test_pull_and_slip_events_sit_where_the_forces_cross(eqs):
    target = np.array([0.5, 0.3, -0.5, -0.3])
    out = trace(eqs, {"q_r": target}, friction=1.2)
    kinds = sorted({(e.kind, e.contact) for e in out.events})
    assert kinds == [("pull", 0), ("pull", 1), ("slip", 0), ("slip", 1)]
    for e in out.events:
        sides = []
        for dt in (-1e-4, 1e-4):
            eq = solve(eqs, {"q_r": (e.t + dt) * target})
            value = eqs.normal_forces(eq.forces) if e.kind == "pull" else eqs.friction_margins(eq.forces, 1.2)
            sides.append(value[e.contact])
        assert sides[0] > 0 > sides[1]  # inside before the event, outside after
        assert abs(e.value) < 1e-8


def test_a_start_outside_the_cones_is_a_slip_event_at_t_0(eqs):
    """The reference forces lean 45 degrees (|f| = sqrt(2) per contact, f_n = |f_t| = 1:
    tests/manifold/test_planning.py), so with mu = 0.5 each margin mu f_n - |f_t| is -0.5 from
    the start: a slip event at t = 0 per contact, not a path without events."""
    f = eqs.reference().forces.reshape(2, 2)
    lean = np.linalg.norm(f, axis=1) / np.sqrt(2)  # f_n = |f_t| = |f| / sqrt(2)
    out = trace(eqs, {"q_r": [0.2, 0.1, -0.2, -0.1]}, friction=0.5)
    start = [e for e in out.events if e.at_start]
    assert [(e.kind, e.contact, e.t) for e in start] == [("slip", 0, 0.0), ("slip", 1, 0.0)]
    assert np.allclose([e.value for e in start], (0.5 - 1) * lean, atol=1e-12)
    assert "already at the start" in start[0].describe()
    inside = trace(eqs, {"q_r": [0.2, 0.1, -0.2, -0.1]}, friction=1.2)  # a cone of 1.2 holds the start
    assert not any(e.at_start for e in inside.events)


def test_a_fold_ahead_is_reported_as_singular(eqs):
    out = trace(eqs, {"q_r": [0.0, 0.0, 1.5, -1.5]})
    assert not out.complete and "fold ahead" in out.status
    assert [e.kind for e in out.events] == ["singular"]
    smallest = [np.linalg.svd(eqs.evaluate(e)["A"], compute_uv=False).min() for e in (out.equilibria[0],
                                                                                    out.equilibria[-1])]
    assert smallest[1] < 0.05 * smallest[0]  # the FGM nearly loses rank there


def test_bad_paths_are_refused(eqs):
    ref = eqs.reference()
    with pytest.raises(ParameterError, match=r"^step: expected a number in \[1e-06, 1\]"):
        trace(eqs, {"q_r": np.ones(4)}, step=2.0)
    with pytest.raises(ParameterError, match="^step: the steps must satisfy"):
        trace(eqs, {"q_r": np.ones(4)}, step=0.5, max_step=0.25)
    with pytest.raises(ParameterError, match="^friction: expected a number in"):
        trace(eqs, {"q_r": np.ones(4)}, friction=-1)
    with pytest.raises(ParameterError, match="^min_step: expected a real number, got bool"):
        trace(eqs, {"q_r": np.ones(4)}, min_step=True)
    with pytest.raises(ParameterError, match="^target: expected a dict"):
        trace(eqs, [1.0, 2.0])
    moved = eqs.step(ref, np.r_[0.01, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ParameterError, match="^start: precision-grasp: not an equilibrium"):
        trace(eqs, {"q_r": np.ones(4)}, start=moved)
