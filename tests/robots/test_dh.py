"""Fingers from Denavit-Hartenberg tables (robots.dh) against the DH products themselves: the
chain of screws reaches the same fingertip at random postures, in both conventions, and its
Jacobian equals central differences of the DH fingertip."""

import numpy as np
import pytest

from fundamental.errors import ParameterError
from fundamental.robots import kinematics as K
from fundamental.robots.dh import dh, forward, rot_z, trans
from fundamental.robots.hands import ChainSet

# an index finger of the paradigmatic hand's dimensions (m): abduction, then three flexions
INDEX = [[-np.pi / 2, 0.0, 0.0, 0.0], [0.0, 0.037, 0.0, 0.0], [0.0, 0.030, 0.0, 0.0], [0.0, 0.015, 0.0, 0.0]]
BASE = trans(-0.024, 0.073, 0.0) @ rot_z(np.pi / 2)


def tip_by_screws(chain, q):
    """exp(xi_1 q_1) ... exp(xi_n q_n) applied to the tip at q = 0."""
    _, g = K.spatial_jacobian([j.screw(False) for j in chain.joints], q)
    return (g @ np.append(chain.points[-1], 1.0))[:3]


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_screws_reach_the_dh_fingertip(convention):
    rows = INDEX if convention == "standard" else [[0.0, 0.0, 0.0, 0.0], [-np.pi / 2, 0.0, 0.0, 0.0],
                                                   [0.0, 0.037, 0.0, 0.0], [0.0, 0.030, 0.0, 0.0]]
    tip = None if convention == "standard" else (0.015, 0.0, 0.0)
    chain = dh("index", rows, base=BASE, convention=convention, tip=tip)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-1.2, 1.2, 4)
        end = forward(rows, BASE, q, convention)
        want = (end @ np.append(np.zeros(3) if tip is None else tip, 1.0))[:3]
        assert np.allclose(tip_by_screws(chain, q), want, atol=1e-12)


def test_the_jacobian_is_the_derivative_of_the_dh_fingertip():
    chain = dh("index", INDEX, base=BASE)
    hand = ChainSet([chain], planar=False)
    q = np.array([0.2, 0.5, 0.4, 0.3])
    cols, _ = K.spatial_jacobian([j.screw(False) for j in chain.joints], q)
    p = forward(INDEX, BASE, q)[:3, 3]
    v = cols[:3] + np.cross(cols[3:].T, p).T  # the velocity of the tip point: v + w x p
    h = 1e-6
    fd = np.column_stack([(forward(INDEX, BASE, q + h * e)[:3, 3] - forward(INDEX, BASE, q - h * e)[:3, 3]) / (2 * h)
                          for e in np.eye(4)])
    assert np.allclose(v, fd, atol=1e-9)
    assert hand.n_q == 4


def test_bad_tables_are_refused():
    with pytest.raises(ParameterError, match=r"^rows of finger f: expected shape \(any, 4\), got \(1, 3\)"):
        dh("f", [[0.0, 1.0, 0.0]])
    with pytest.raises(ParameterError, match="^joints of finger f: a string of 2 letters"):
        dh("f", [[0, 1, 0, 0], [0, 1, 0, 0]], joints="RX")
    with pytest.raises(ParameterError, match="^convention: unknown 'craig'"):
        dh("f", [[0, 1, 0, 0]], convention="craig")
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ParameterError, match="^base of finger f: .*a reflection"):
        dh("f", [[0, 1, 0, 0]], base=mirror)


HOSTILE = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], -1, 10**12]
NOT_NONE = [v for v in HOSTILE if v is not None]  # None is the default of q_ref, tip and q
ROW = [0.0, 0.03, 0.0, 0.0]


@pytest.mark.parametrize("name, values", [
    ("rows", HOSTILE + [[ROW[:3]], [[True, 0.03, 0.0, 0.0]], [[0.0, 1 + 2j, 0.0, 0.0]], [["0", 0.03, 0.0, 0.0]],
                        [[0.0, float("nan"), 0.0, 0.0]], [[0.0, 1e308, 0.0, 0.0]], [ROW] * 1001, np.zeros((0, 4)),
                        [ROW, ROW[:3]]]),
    ("base", [float("nan"), True, "3", [], [0.0, float("inf"), 0.0], np.ones((4, 4)), np.eye(3),
              [[True, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]]),
    ("joints", [True, 3, "RR", "X", ["R"]]),
    ("q_ref", NOT_NONE + [[0.0, 0.0], [float("nan")], [True]]),
    ("tip", NOT_NONE + [[0.0, 0.0], [True, 0.0, 0.0]]),
    ("parent", [True, "thumb", ("thumb",), ("thumb", -1), ("thumb", 1.0), (None, 0), ("thumb", True)]),
    ("convention", [None, True, "craig", 3]),
    ("name", [None, "", 3, True]),
])
def test_dh_refuses_hostile_arguments_by_name(name, values):
    """Booleans, complex numbers and text in a DH table are refused, not converted; so is every
    malformed base, joint string, posture, tip or parent, with the argument named first."""
    for value in values:
        args = {"name": "f", "rows": [ROW]}
        args[name] = value
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            dh(**args)


@pytest.mark.parametrize("name, values", [
    ("rows", HOSTILE + [[[True, 0.03, 0.0, 0.0]]]),
    ("q", NOT_NONE + [[0.0, 0.0], [True]]),
    ("base", [True, "3", [0.0, float("nan"), 0.0]]),
    ("convention", [None, "craig"]),
])
def test_forward_refuses_hostile_arguments_by_name(name, values):
    for value in values:
        args = {"rows": [ROW]}
        args[name] = value
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            forward(**args)
