"""The complete taxonomy: pruning is sound, and the feasible set depends on the solution
space only (stable under a change of basis of the inputs)."""

import numpy as np

from fundamental import examples
from fundamental.analysis.tasks import SolutionSpace
from fundamental.analysis.taxonomy import taxonomy
from fundamental.cli import main


def _key(p):
    return tuple(sorted(p.items()))


def test_pruned_patterns_are_infeasible():
    g = examples.load("precision-grasp", synergies=examples.TWO_SYNERGIES)
    tax = taxonomy(g.system(), g.parameters())
    space = SolutionSpace(g.system(), g.parameters())
    assert tax.pruned > 0
    for p in tax.pruned_patterns:
        t = space.task([v for v, nz in p.items() if not nz], [v for v, nz in p.items() if nz])
        assert not t.feasible, p


def test_feasible_set_is_stable_under_a_change_of_input_basis():
    """S -> S T and K_sigma -> T^T K_sigma T describe the same hand with sigma = T sigma':
    the same variables vanish, so the same patterns are feasible."""
    T = np.array([[2.0, 1.0], [0.5, 1.5]])
    a = examples.load("precision-grasp", synergies=examples.TWO_SYNERGIES, preload=None)
    b = examples.load("precision-grasp", synergies=examples.TWO_SYNERGIES @ T, preload=None)
    pa, pb = a.parameters(), b.parameters()
    pb["K_sigma"] = T.T @ pa["K_sigma"] @ T
    ta, tb = taxonomy(a.system(), pa), taxonomy(b.system(), pb)
    last = list(ta.levels)[-1]
    assert {_key(p) for p in ta.feasible[last]} == {_key(p) for p in tb.feasible[last]}
    assert len(ta.feasible[last]) > 5


def test_cli_taxonomy(tmp_path, capsys):
    assert main(["taxonomy", "precision-grasp", "--plot", str(tmp_path / "lab.png")]) == 0
    out = capsys.readouterr().out
    assert "patterns tested" in out and "interface level" in out
    assert (tmp_path / "lab.png").read_bytes()[:4] == b"\x89PNG"
