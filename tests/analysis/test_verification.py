"""verification.compare and taxonomy refuse hostile counts, seeds, tolerances and flags by name
before drawing an instance; a valid comparison still passes against the dense solve."""

import numpy as np
import pytest

import fundamental as F
from fundamental import examples
from fundamental.analysis import verification
from fundamental.analysis.taxonomy import taxonomy

CF = F.canonical_form(F.models.grasp("elastic", preload=False, n_w=3))


def test_a_small_comparison_passes():
    report = verification.compare(CF, 2, seed=1)
    assert report.ok and report.n == 2 and report.worst_error < report.tol


@pytest.mark.parametrize("kw, name", [
    *[(dict(n=v), "n") for v in (0, -1, 2.0, True, "3", None, 10**12, float("nan"))],
    *[(dict(seed=v), "seed") for v in (-1, 1.5, True, "0", None, 2**64)],
    *[(dict(tol=v), "tol") for v in (0.0, -1.0, float("nan"), float("inf"), True, "1e-9", 2.0)],
    (dict(sizes=[("n_c", 4)]), "sizes"), (dict(extra={"m": 3}), "extra"), (dict(extra=[len]), "extra"),
])
def test_compare_refuses_hostile_arguments_by_name(kw, name):
    args = {"n": 1} | kw
    with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
        verification.compare(CF, **args)


def test_taxonomy_refuses_a_progress_that_is_not_a_flag():
    g = examples.load("precision-grasp")
    for value in (1, "yes", None, np.bool_(True) + 1):
        with pytest.raises(F.ParameterError, match=r"^progress\b"):
            taxonomy(g.system(), g.parameters(), progress=value)
    with pytest.raises(F.ParameterError, match=r"^rtol\b"):
        taxonomy(g.system(), g.parameters(), rtol=-1.0)
