"""cf.explicit refuses what no exact computation can take, by name, instead of SymPy's raw
errors or a silent result: non-finite and complex entries, a stiffness that is not symmetric
positive definite, a flag that is not a bool, maps the form does not have, a singular pivot."""

import pytest
import sympy as sp

import fundamental as F

K = sp.Symbol("k", positive=True)


@pytest.fixture(scope="module")
def cf():
    return F.canonical_form(F.models.grasp("elastic", preload=False, n_w=3))


def explicit(**changes):
    d = {"G": sp.eye(3), "J": sp.eye(3), "K_c": K * sp.eye(3), "K_q": K * sp.eye(3)}
    d.update(changes)
    return d


def test_the_valid_explicit_form_is_the_closed_form(cf):
    """Series springs: with G = J = I and K_c = K_q = k I, C_g = K_c^-1 + J K_q^-1 J^T = (2/k) I."""
    C = cf.explicit(explicit()).named("grasp_compliance")
    assert sp.simplify(C - 2 / K * sp.eye(3)) == sp.zeros(3, 3)


@pytest.mark.parametrize("changes, extra, error, pattern", [
    (dict(G=sp.Matrix([[sp.nan, 0, 0], [0, 1, 0], [0, 0, 1]])), {}, F.ParameterError, r"^G\[0, 0\]: .*finite"),
    (dict(J=sp.eye(3) * sp.oo), {}, F.ParameterError, r"^J\[0, 0\]: .*finite"),
    (dict(J=sp.eye(3) * sp.I), {}, F.ParameterError, r"^J\[0, 0\]: .*real"),
    (dict(K_c=sp.Matrix([[1, 2, 0], [0, 1, 0], [0, 0, 1]])), {}, F.ParameterError, r"^K_c: .*symmetric"),
    (dict(K_c=-sp.eye(3)), {}, F.ParameterError, r"^K_c: .*positive definite"),
    # a stiffness whose symbols' assumptions make a diagonal entry negative or zero: C_g was -1/k
    (dict(K_c=-K * sp.eye(3)), {}, F.ParameterError, r"^K_c: .*positive definite.*\[0, 0\] = -k is not positive"),
    (dict(K_c=sp.diag(K, K - K, K)), {}, F.ParameterError, r"^K_c: .*\[1, 1\] = 0 is not positive"),
    (dict(K_q=sp.diag(K, -K ** 2, K)), {}, F.ParameterError, r"^K_q: .*\[1, 1\] = -k\*\*2 is not positive"),
    # SymPy's booleans are not numbers (they raised AttributeError deep in SymPy); as lists, since
    # a sympy.Matrix of them is deprecated (the entries reach the same check either way)
    (dict(J=[[sp.true, 0, 0], [0, 1, 0], [0, 0, 1]]), {}, F.ParameterError, r"^J\[0, 0\]: .*boolean True"),
    (dict(G=[[1, sp.false, 0], [0, 1, 0], [0, 0, 1]]), {}, F.ParameterError, r"^G\[0, 1\]: .*boolean False"),
    (dict(G=[[1, sp.Gt(sp.Symbol("x"), 0), 0], [0, 1, 0], [0, 0, 1]]), {}, F.ParameterError, r"^G\[0, 1\]: .*boolean x > 0"),
    (dict(G=[[1, sp.Interval(0, 1), 0], [0, 1, 0], [0, 0, 1]]), {}, F.ParameterError, r"^G\[0, 1\]: .*\(Interval\)"),
    ({}, dict(simplify=1), F.ParameterError, r"^simplify"),
    ({}, dict(pairs=[("bogus", "w_e")]), F.ParameterError, r"^pairs"),
    (dict(G=sp.Matrix([[1, 0, 0], [0, 1, 0], [0, 0, 0]])), {}, F.SingularPivot, r"^matrices: a pivot block is singular"),
])
def test_explicit_refuses_by_name(cf, changes, extra, error, pattern):
    with pytest.raises(error, match=pattern):
        cf.explicit(explicit(**changes), **extra)
