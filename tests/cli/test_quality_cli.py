"""``fundamental quality``: the indices and ellipsoids of an example, the antipodal precision grasp's
epsilon by hand (1/3 at mu = 0.5: docs/theory/quality.md), bad input refused in one line."""

import pytest

from fundamental.cli import main


def test_quality_prints_indices_and_ellipsoids(capsys):
    assert main(["quality", "precision-grasp"]) == 0
    out = capsys.readouterr().out
    assert "epsilon                  0.333333" in out and "rigid-body kinematic ellipsoid" in out
    assert "passive force ellipsoid" in out
    assert main(["quality", "paradigmatic-hand", "--index", "isotropy,epsilon", "--facets", "6"]) == 0
    assert "isotropy" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["quality", "precision-grasp", "--index", "grip"], "--index: unknown 'grip'"),
    (["quality", "precision-grasp", "--mu", "-1"], "argument --mu: expected a number in [0, 10], got -1"),
    (["quality", "precision-grasp", "--facets", "2"], "argument --facets: expected an integer from 3 to 64, got 2"),
])
def test_bad_quality_input(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_a_thin_wrench_space_prints_its_epsilon_not_zero(capsys):
    """mu = 1e-9: the antipodal grasp's epsilon is mu / sqrt(mu^2 + 2) (docs/theory/quality.md's
    tetrahedron), not the 0 a rank test relative to 1e-9 gave."""
    assert main(["quality", "precision-grasp", "--mu", "1e-9", "--index", "epsilon"]) == 0
    value = float(capsys.readouterr().out.split()[-1])
    assert abs(value - 1e-9 / (1e-18 + 2) ** 0.5) < 1e-5 * 1e-9  # printed to six digits
