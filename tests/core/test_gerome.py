"""GEROME-B itself: pivot policies, the choice among them, the term budget, admissibility of
inputs, and the numeric replay of a plan, each checked against the dense solve or by
construction."""

import numpy as np
import pytest
from oracles import assert_blocks_close, sizes_for, tolerance

import fundamental as F
from fundamental.core import gerome
from fundamental.core.algebra import BlockEvaluator, OverBudget, SymbolicAlgebra
from fundamental.core.derivation import Derivation
from fundamental.core.expr import Atom, Poly, Sym

SYSTEM = F.models.grasp("soft_synergy_elastic", preload=True)
SIZES = sizes_for(SYSTEM, 9, 8, 2, 6)


def params(seed=0, system=SYSTEM):
    return F.random_params(system, SIZES, np.random.default_rng(seed))


def derivation(result_algebra, system=SYSTEM):
    return Derivation(system, *result_algebra)


def agrees_with_dense(d, p):
    """Every map of ``d`` on ``p`` against the dense solve, within the conditioning's tolerance."""
    ref = F.numeric_canonical_form(d.system, p, d.inputs)
    num = d.evaluate(p)
    assert_blocks_close([(pair, num.map(*pair), ref.map(*pair)) for pair in ref.pairs()], tolerance(d.system, p))


@pytest.mark.parametrize("policy", gerome.POLICIES)
def test_every_policy_derives_the_dense_maps(policy):
    """Which pivots are taken changes how a map reads, never its value."""
    d = derivation(gerome.plan(SYSTEM, policies=[policy]))
    assert d.policy == policy
    p = params(1)
    agrees_with_dense(d, p)


def test_the_most_compact_order_wins_and_the_choice_is_deterministic():
    """plan() keeps the policy of least cost; each policy's cost is computed here on its own."""
    def cost(res, alg):
        size = {k: len(F.forms.text(v)) for k, v in res.maps.items()}
        named = set(SYSTEM.named_blocks.values())
        defs = sum(len(F.forms.text(x.block)) for x in alg.definitions)
        return defs + sum(v for k, v in size.items() if k in named), sum(size.values())

    costs = {pol: cost(*gerome.plan(SYSTEM, policies=[pol])) for pol in gerome.POLICIES}
    res, _ = gerome.plan(SYSTEM, measure=F.forms.printed_length)
    assert costs[res.policy] == min(costs.values())
    again, _ = gerome.plan(SYSTEM, measure=F.forms.printed_length)
    assert [(s.column, s.row, s.kind) for s in again.steps] == [(s.column, s.row, s.kind) for s in res.steps]


def test_the_measure_decides_among_equally_valid_orders():
    """A measure that calls every block equally large keeps the first policy that succeeds."""
    res, _ = gerome.plan(SYSTEM, measure=lambda p: 0)
    assert res.policy == gerome.POLICIES[0]
    d = derivation(gerome.plan(SYSTEM))  # Poly.size by default: a valid order too
    p = params(2)
    agrees_with_dense(d, p)


def test_the_term_budget_stops_a_swelling_block():
    """A block of more terms than the budget allows raises OverBudget; one within it does not."""
    a, b, c = (Poly.atom(Atom(Sym(x, 3, 3))) for x in "ABC")
    sym = SymbolicAlgebra(SYSTEM, max_terms=3)
    assert len(sym.sub(a + b, c).terms) == 3
    with pytest.raises(OverBudget):
        sym.sub(a + b + c, Poly.identity(3))
    with pytest.raises(OverBudget):
        sym.mul(a + b, b + c)  # four words


def test_an_order_over_budget_is_abandoned_not_returned(monkeypatch):
    """With no slack at all, every order after the first that grows a block past the first
    order's largest is abandoned; what is returned is a complete, correct elimination."""
    abandoned = []
    real = gerome.eliminate

    def counting(*args, **kw):
        try:
            return real(*args, **kw)
        except OverBudget:
            abandoned.append(1)
            raise
    monkeypatch.setattr(gerome, "eliminate", counting)
    monkeypatch.setattr(gerome, "BUDGET_FACTOR", 0)
    monkeypatch.setattr(gerome, "BUDGET_FLOOR", 0)
    res, alg = gerome.plan(SYSTEM, measure=F.forms.printed_length)
    assert abandoned, "no order was abandoned: the budget did not act"
    p = params(3)
    agrees_with_dense(derivation((res, alg)), p)


@pytest.mark.parametrize("inputs, error, message", [
    ("w_e", F.InadmissibleInputs, "got the string 'w_e'"),
    ((), F.InadmissibleInputs, "non-empty"),
    (("w_e", "w_e"), F.InadmissibleInputs, "name a variable twice"),
    (("w_e",), F.InadmissibleInputs, "have total size"),
    (("w_e", "nope"), F.ModelError, "unknown variable 'nope'"),
])
def test_inadmissible_input_choices_are_refused_by_name(inputs, error, message):
    with pytest.raises(error, match=message):
        gerome.plan(SYSTEM, inputs)


def test_a_singular_input_choice_names_the_columns_and_the_rank():
    """Inputs (w_e, tau) on a rigid hand with n_q > n_c: J^T f = tau has more rows than f has
    components, so Phi_D loses rank (18 of 22 in (q, u) at 12 contacts, 16 joints)."""
    system = F.models.grasp("rigid", preload=False)
    with pytest.raises(F.InadmissibleInputs, match=r"no pivot exists in block column\(s\).*numeric rank"):
        gerome.plan(system, ("w_e", "tau"))


def test_replay_runs_the_plan_on_numbers_and_names_a_zero_pivot():
    res, alg = gerome.plan(SYSTEM)
    p = params(4)
    sizes, arrays = F.core.params.bind(SYSTEM, p)
    rep = gerome.replay(SYSTEM, res.inputs, res.steps, BlockEvaluator(arrays, sizes))
    ref = F.numeric_canonical_form(SYSTEM, p)
    for key, m in rep.maps.items():
        assert np.allclose(m, ref.map(*key), rtol=1e-8, atol=1e-10 * np.abs(ref.map(*key)).max())
    # every number zero: the first pivot that is not an identity is singular, and is named
    zero = {name: np.zeros_like(a) for name, a in arrays.items()}
    with pytest.raises(F.SingularPivot, match=r"pivot block \(row \w+, column \w+\)") as err:
        gerome.replay(SYSTEM, res.inputs, res.steps, BlockEvaluator(zero, sizes))
    assert err.value.block in {(s.row, s.column) for s in res.steps}
