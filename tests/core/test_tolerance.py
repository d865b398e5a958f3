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
