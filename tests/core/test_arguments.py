"""The arguments of canonical_form, numeric_canonical_form and evaluate are checked by name
(fundamental.checks) before any work: never an AttributeError or a TypeError from inside."""

import numpy as np
import pytest

import fundamental as F
from fundamental.core.tolerance import block_errors
from fundamental.errors import InadmissibleInputs, ModelError, ParameterError

SYS = F.models.grasp("elastic", preload=False)


def params():
    return F.random_params(SYS, {"n_c": 6, "n_q": 4}, np.random.default_rng(0))


@pytest.mark.parametrize("call, error, name", [
    (lambda: F.canonical_form(SYS, policies=[]), ParameterError, "policies: empty"),
    (lambda: F.canonical_form(SYS, policies="force_method"), ParameterError, "policies: expected a non-empty list"),
    (lambda: F.canonical_form(SYS, policies=5), ParameterError, "policies: expected"),
    (lambda: F.canonical_form(SYS, policies=[5]), ModelError, "policies: unknown pivot policy 5"),
    (lambda: F.canonical_form(SYS, policies=["force_method"] * 2), ParameterError, "policies: "),
    (lambda: F.canonical_form(SYS, inputs=5), InadmissibleInputs, "inputs: expected a non-empty list"),
    (lambda: F.canonical_form(SYS, inputs=[5, 6]), InadmissibleInputs, "inputs: expected variable names"),
    (lambda: F.canonical_form(SYS, generic_sizes=5), ParameterError, "generic_sizes: expected a dict"),
    (lambda: F.canonical_form(SYS, generic_sizes={"n_c": -1}), ParameterError, "generic_sizes['n_c']"),
    (lambda: F.canonical_form(SYS, generic_sizes={"n_c": True}), ParameterError, "generic_sizes['n_c']"),
    (lambda: F.canonical_form(SYS, generic_sizes={"n_c": 10**12}), ParameterError, "generic_sizes['n_c']"),
    (lambda: F.canonical_form(SYS, generic_sizes={"zz": 3}), ParameterError, "generic_sizes: unknown size 'zz'"),
    (lambda: F.canonical_form(5), ParameterError, "system: expected a BlockSystem"),
    (lambda: F.numeric_canonical_form(5, params()), ParameterError, "system: expected a BlockSystem"),
    (lambda: F.numeric_canonical_form(SYS, params(), inputs=5), InadmissibleInputs, "inputs: expected"),
    (lambda: F.numeric_canonical_form(SYS, params(), inputs=[1, 2]), InadmissibleInputs, "inputs: expected"),
    (lambda: F.canonical_form(SYS).evaluate(params(), accuracy=1), ParameterError, "accuracy: expected True or False"),
    (lambda: F.canonical_form(SYS).evaluate(params(), accuracy="no"), ParameterError, "accuracy: expected"),
])
def test_bad_arguments_are_refused_by_name(call, error, name):
    with pytest.raises(error) as e:
        call()
    assert str(e.value).startswith(name), str(e.value)


def test_a_partial_generic_size_and_a_chosen_policy_give_the_dense_maps():
    """generic_sizes completes the model's; any one policy gives the maps of the dense solve."""
    p = params()
    ref = F.numeric_canonical_form(SYS, p)
    for kwargs in (dict(generic_sizes={"n_c": 7}), dict(policies=("force_method",)), dict(policies=["identity_first"])):
        form = F.canonical_form(SYS, **kwargs).evaluate(p)
        assert max(block_errors({k: form.map(*k) for k in ref.pairs()}, {k: ref.map(*k) for k in ref.pairs()}).values()) < 1e-10
