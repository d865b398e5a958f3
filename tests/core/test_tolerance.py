"""The tolerance policy: ranks, bases and scaling against matrices built with known singular
values, and the per-block error measure against its definition."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fundamental.core import tolerance as tol


def with_singular_values(s, m, n, seed=0):
    """An m x n matrix whose singular values are exactly ``s`` (up to round-off)."""
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.standard_normal((m, m)))
    v, _ = np.linalg.qr(rng.standard_normal((n, n)))
    d = np.zeros((m, n))
    d[:len(s), :len(s)] = np.diag(s)
    return u @ d @ v.T


def test_rank_is_relative_to_the_largest_singular_value_or_to_a_given_scale():
    a = with_singular_values([5.0, 1.0, 1e-7, 1e-12], 6, 4)
    assert tol.numeric_rank(a) == 3  # 1e-12 / 5 < 1e-9
    assert tol.numeric_rank(a, rtol=1e-5) == 2
    assert tol.numeric_rank(a, scale=1e3) == 2  # threshold 1e-9 * 1e3 = 1e-6: the third value is not above it
    assert tol.numeric_rank(a, scale=1.0) == 3  # threshold 1e-9
    assert tol.numeric_rank(a * 1e9) == 3  # scale-free
    assert tol.numeric_rank(np.zeros((0, 3))) == 0 and tol.numeric_rank(np.zeros((2, 2))) == 0


@given(m=st.integers(1, 7), n=st.integers(1, 7), r=st.integers(0, 7), seed=st.integers(0, 100))
def test_bases_are_orthonormal_complementary_and_agree_with_the_rank(m, n, r, seed):
    r = min(r, m, n)
    a = with_singular_values(np.linspace(3.0, 1.0, r), m, n, seed)
    rank = tol.numeric_rank(a)
    assert rank == r
    rng, null, rows = tol.range_basis(a), tol.null_basis(a), tol.row_space_basis(a)
    assert rng.shape == (m, r) and null.shape == (n, n - r) and rows.shape == (n, r)
    for b in (rng, null, rows):
        assert np.allclose(b.T @ b, np.eye(b.shape[1]), atol=1e-12)
    assert np.allclose(a @ null, 0, atol=1e-12)
    assert np.allclose(np.hstack([rows, null]).T @ np.hstack([rows, null]), np.eye(n), atol=1e-12)
    assert np.allclose(rng @ rng.T @ a, a, atol=1e-12)  # the range holds every column


def test_a_matrix_with_no_rows_constrains_nothing():
    assert np.array_equal(tol.null_basis(np.zeros((0, 3))), np.eye(3))


def test_equilibration_keeps_the_rank_and_removes_unit_mixing():
    """Stiffness 1e12 next to unit entries: a relative test calls it singular, the scaled one
    does not, and scaling changes no rank."""
    a = np.diag([1e12, 1e12, 1.0, 1.0]) @ with_singular_values([2.0, 1.5, 1.0, 0.5], 4, 4, 3)
    a[:, 3] *= 1e-9
    assert tol.numeric_rank(tol.equilibrate(a)) == 4
    b = with_singular_values([1.0, 1.0, 0.0], 3, 3, 4)
    assert tol.numeric_rank(tol.equilibrate(b)) == tol.numeric_rank(b) == 2


def test_block_errors_measure_a_zero_block_against_the_problem_scale():
    ref = {"big": np.full((2, 2), 10.0), "zero": np.zeros((2, 2))}
    got = {"big": ref["big"] * (1 + 1e-9), "zero": np.full((2, 2), 1e-10)}
    err = tol.block_errors(got, ref)
    assert err["big"] == pytest.approx(1e-9, rel=1e-6)
    assert err["zero"] == pytest.approx(np.linalg.norm(got["zero"]) / np.linalg.norm(ref["big"]))


def test_the_scaling_is_covariant_with_units():
    """A stiffness block beside identities (the FGE's contact row f = K (c_h - c_o) over the
    congruence c_h = J q) in units 1e-30 or 1e30: the rows and columns of the forces change by
    s, and the scaled matrix must be as well conditioned as in the reference units. One pass of
    'divide by the max' kept the identity's scale there and saw the stiffness as round-off
    (condition 1e31)."""
    rng = np.random.default_rng(5)
    n = 4
    K = rng.standard_normal((n, n))
    K = K @ K.T + n * np.eye(n)
    J = rng.standard_normal((n, n))
    # unknowns (f, c_h, q); rows: contact, congruence, equilibrium J^T f = tau
    def phi(s):
        return np.block([[np.eye(n), -s * K, np.zeros((n, n))],
                         [np.zeros((n, n)), np.eye(n), -J],
                         [J.T, np.zeros((n, n)), s * np.eye(n)]])
    ref = np.linalg.cond(tol.equilibrate(phi(1.0)))
    for s in (1e-30, 1e-8, 1e8, 1e30):
        a = phi(s)
        assert np.linalg.cond(tol.equilibrate(a)) < 16 * ref
        assert tol.numeric_rank(tol.equilibrate(a)) == 3 * n
        r, c = tol.scales(a)
        assert np.all(np.log2(r) == np.round(np.log2(r))) and np.all(np.log2(c) == np.round(np.log2(c)))  # exact


@given(seed=st.integers(0, 50), x=st.lists(st.integers(-100, 100), min_size=5, max_size=5),
       y=st.lists(st.integers(-100, 100), min_size=5, max_size=5))
def test_diagonal_units_do_not_change_the_scaled_matrix(seed, x, y):
    """diag(2^x) a diag(2^y) scales to exactly the matrix a scales to (powers of two are exact,
    and the geometric scaling is covariant): the same condition, the same rank."""
    a = np.random.default_rng(seed).standard_normal((5, 5))
    b = np.diag(np.exp2(x)) @ a @ np.diag(np.exp2(y))
    ea, eb = tol.equilibrate(a), tol.equilibrate(b)
    assert np.linalg.cond(eb) < 4 * np.linalg.cond(ea)  # a rounding at 1/2 may differ by one power of two
    assert tol.numeric_rank(eb) == tol.numeric_rank(ea) == 5


def test_the_frobenius_norm_neither_overflows_nor_underflows():
    a = np.array([[3.0, 4.0]])
    for s in (1e300, 1e-300, 1.0):
        assert tol.frobenius(a * s) == pytest.approx(5.0 * s, rel=1e-15)
    with np.errstate(over="ignore"):
        assert not np.isfinite(np.linalg.norm(a * 1e300))  # numpy's own overflows: the reason for it
    assert tol.frobenius(np.zeros((2, 2))) == 0.0

