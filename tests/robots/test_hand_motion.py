"""Blocked joints and synergy motion (robots.hand_motion): a blocked grasp's Jacobian is the
original's without those columns, its compliance the limit of the original's as the blocked
joints stiffen, and the paradigmatic hand moves along its synergies."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ModelError, ParameterError
from fundamental.robots.hand_motion import block_joints, move_along_synergies, synergy_posture
from fundamental.studies.sample_hands import _tip


@pytest.mark.parametrize("name, blocked", [("precision-grasp", [1]), ("paradigmatic-hand", [0, 5, 9, 18])])
def test_blocking_removes_the_columns_and_is_the_stiff_limit(name, blocked):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = F.examples.load(name, synergies=None) if name == "precision-grasp" else F.examples.load(name, synergies=0)
        b = block_joints(g, blocked)
        keep = [j for j in range(g.n_q) if j not in blocked]
        assert b.n_q == g.n_q - len(blocked)
        assert np.allclose(b.jacobian(), g.jacobian()[:, keep], atol=1e-12)
        assert np.allclose(b.grasp_matrix(), g.grasp_matrix(), atol=1e-12)
        Pq, Pb = g.parameters(), b.parameters()
        assert np.allclose(Pb["Q"], Pq["Q"][np.ix_(keep, keep)], atol=1e-12)
        stiff = dict(Pq)
        k = np.diag(stiff["K_q"]).copy()
        k[blocked] = 1e9
        stiff["K_q"] = np.diag(k)
        C_stiff = F.canonical_form(g.system()).evaluate(stiff).named("grasp_compliance")
        C_b = F.canonical_form(b.system()).evaluate(Pb).named("grasp_compliance")
        assert np.abs(C_b - C_stiff).max() < 1e-6 * np.abs(C_b).max()


def test_moving_along_the_synergies():
    g = F.examples.load("paradigmatic-hand")
    sigma = np.array([0.3, -0.2])
    q = synergy_posture(g, sigma)
    assert np.allclose(q, g.q_ref + g.synergies @ sigma)
    hand = move_along_synergies(g, sigma)
    assert np.allclose(hand.q_ref, q)
    moved = [_tip(c) for c in hand.chains]
    still = [_tip(c) for c in g.hand.chains]
    assert max(np.linalg.norm(a - b) for a, b in zip(moved, still, strict=True)) > 1e-3


def test_bad_blocking_and_motion():
    g = F.examples.load("precision-grasp")
    with pytest.raises(ModelError, match="must lie in 0..3"):
        block_joints(g, [7])
    with pytest.raises(ModelError, match="a hand of screws"):
        block_joints(F.examples.load("allegro-sphere"), [0])
    with pytest.raises(ParameterError, match="no synergy matrix"):
        synergy_posture(g, [0.1])
    with pytest.raises(ParameterError, match=r"^sigma: expected shape \(2,\), got \(3,\)"):
        synergy_posture(F.examples.load("paradigmatic-hand"), [0.1, 0.2, 0.3])


def test_hostile_joints_and_synergy_values_are_refused_by_name():
    """A joint index is an integer (1.5 was truncated to 1, True taken as 1); sigma holds one finite
    real per synergy (a boolean, text or a column is not it)."""
    g = F.examples.load("precision-grasp")
    for value in (1.5, True, "1", None, [], [0, 1.0], [np.bool_(True)], [[0]]):
        with pytest.raises(ParameterError, match=r"^joints\b"):
            block_joints(g, value)
    with pytest.raises(ParameterError, match=r"^grasp\b"):
        block_joints("precision-grasp", [0])
    hand = F.examples.load("paradigmatic-hand")
    for value in (float("nan"), True, "3", None, [], [True, 0.0], [0.1, np.inf], [[0.1], [0.2]], [1e308, 0.0],
                  [1 + 2j, 0.0]):
        with pytest.raises(ParameterError, match=r"^sigma\b"):
            synergy_posture(hand, value)
