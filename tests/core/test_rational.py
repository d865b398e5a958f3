"""Exact closed forms over the rational functions with sin^2 + cos^2 = 1 (core.rational),
checked against SymPy's own algebra, numbers, and identities a trigonometry table gives."""

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from fundamental.core.rational import RationalField

t, a, L = sp.symbols("theta a L", positive=True)


def roundtrip(m):
    f = RationalField({"M": m})
    return f.sympy(f.matrix(m))


def test_a_fraction_that_cancels_only_through_the_circle_does_cancel():
    m = sp.Matrix([[(1 - sp.cos(t) ** 2) / sp.sin(t), (sp.sin(t) ** 2 + sp.cos(t) ** 2) * L]])
    assert roundtrip(m) == sp.Matrix([[sp.sin(t), L]])


def test_the_normal_form_is_unique():
    """Two ways of writing cos(2 theta) / (1 + cos theta) - both expanded - print the same."""
    one = (sp.cos(t) ** 2 - sp.sin(t) ** 2) / (1 + sp.cos(t))
    two = (2 * sp.cos(t) ** 2 - 1) / (1 + sp.cos(t))
    assert roundtrip(sp.Matrix([[one]])) == roundtrip(sp.Matrix([[two]]))


def test_the_inverse_of_a_rotation_is_its_transpose_exactly():
    rot = sp.Matrix([[sp.cos(t), -sp.sin(t), 0], [sp.sin(t), sp.cos(t), 0], [0, 0, 1]])
    rz = sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])
    m = rot * rz * sp.diag(1, 1, L)
    f = RationalField({"M": m})
    inv = f.sympy(f.inv(f.matrix(m)))
    assert sp.simplify(inv - sp.diag(1, 1, 1 / L) * rz.T * rot.T) == sp.zeros(3, 3)
    assert inv.free_symbols <= {t, a, L}


def test_functions_without_relations_stay_exact():
    m = sp.Matrix([[sp.sqrt(L), 1], [sp.exp(a), 2]])
    f = RationalField({"M": m})
    inv = f.sympy(f.inv(f.matrix(m)))
    assert sp.simplify(inv - m.inv()) == sp.zeros(2, 2)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.integers(-3, 3), min_size=9, max_size=9), st.floats(0.1, 1.4))
def test_inverse_agrees_with_numbers(coeffs, angle):
    """A 3x3 matrix of small trigonometric polynomials: the exact inverse at theta = angle
    equals the numeric inverse of the numeric matrix."""
    terms = [sp.S.One, sp.sin(t), sp.cos(t), sp.sin(t) * sp.cos(t), sp.cos(t) ** 2]
    m = sp.Matrix(3, 3, [c * terms[i % 5] + (3 if i % 4 == 0 else 0) for i, c in enumerate(coeffs)])
    numeric = np.array(m.subs(t, angle).evalf(), dtype=float)
    if abs(np.linalg.det(numeric)) < 1e-3 or m.det() == 0:
        return
    f = RationalField({"M": m})
    inv = np.array(f.sympy(f.inv(f.matrix(m))).subs(t, angle).evalf(), dtype=float)
    assert np.allclose(inv, np.linalg.inv(numeric), rtol=1e-9, atol=1e-12)


def test_an_empty_or_constant_model_is_a_field_too():
    f = RationalField({"M": sp.Matrix([[2, 1], [1, 1]])})
    assert f.sympy(f.inv(f.matrix(sp.Matrix([[2, 1], [1, 1]])))) == sp.Matrix([[1, -1], [-1, 2]])


@pytest.mark.parametrize("factor", [True, False])
def test_factoring_changes_the_form_not_the_value(factor):
    m = sp.Matrix([[L ** 2 * sp.cos(t) + L * sp.cos(t), L], [sp.sin(t), 1]])
    f = RationalField({"M": m})
    got = f.sympy(f.inv(f.matrix(m)), factor=factor)
    assert sp.simplify(got - m.inv()) == sp.zeros(2, 2)
