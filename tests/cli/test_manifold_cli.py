"""``fundamental manifold``: the four actions from the command line, their figures written only
where asked, and bad input refused with one line and exit code 2 before any work."""

import pytest

from fundamental.cli import main


def test_equilibrium_reports_newton_and_the_prediction(capsys):
    assert main(["manifold", "precision-grasp", "equilibrium", "--load", "world", "--set", "q_r=0.02,0,0,0"]) == 0
    out = capsys.readouterr().out
    assert "load fixed in the world frame" in out and "Newton residual per iteration" in out
    miss = float(out.split("misses by ")[1].split()[0])
    assert miss < 1e-3  # second order in a 0.02 step


def test_path_regulation_and_plan_write_their_figures(tmp_path, capsys):
    runs = {"path": ["--friction", "1.2", "--set", "q_r=0.5,0.3,-0.5,-0.3"],
            "regulation": ["--vsa", "--scale", "0.9", "--entries", "0,0;2,2"],
            "plan": ["--friction", "1.5", "--time", "30"]}
    for action, extra in runs.items():
        out = tmp_path / action
        assert main(["manifold", "precision-grasp", action, *extra, "--out", str(out)]) == 0
        assert sorted(p.name for p in out.iterdir()) == [f"{action}.png"]
    text = capsys.readouterr().out
    assert "pull at t = 0.43" in text and "retraced back to the start: complete" in text
    assert "status: reached" in text
    assert "OMPL: Exact solution" in text


def test_a_path_that_starts_outside_the_cones_says_so(capsys):
    """With cones of 0.5 the precision grasp's reference forces (45 degrees) slip from the start."""
    assert main(["manifold", "precision-grasp", "path", "--friction", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "slip at t = 0.0000 (contact 0: -0.5; already at the start)" in out
    assert "slip at t = 0.0000 (contact 1: -0.5; already at the start)" in out


@pytest.mark.parametrize("argv, message", [
    (["manifold", "precision-grasp", "path", "--friction", "-1"], "argument --friction: expected a number in (0, 10], got -1"),
    (["manifold", "precision-grasp", "equilibrium", "--set", "sigma_r=0.1"], "unknown input 'sigma_r'"),
    (["manifold", "precision-grasp", "equilibrium", "--set", "q_r=0.1,x"], "--set q_r: expected comma-separated"),
    (["manifold", "precision-grasp", "path", "--rotate", "0.2"], "--rotate: not an option of manifold path"),
    (["manifold", "precision-grasp", "regulation", "--scale", "0"], "argument --scale: expected a number in (0, 1e+06], got 0"),
    (["manifold", "precision-grasp", "regulation", "--scale", "0.5", "--eigenvalues", "0.1"], "give one kind"),
    (["manifold", "precision-grasp", "regulation", "--entries", "0;1"], "groups of 2 numbers"),
    (["manifold", "precision-grasp", "regulation", "--directions", "1,0,0"], "give the target compliances"),
    (["manifold", "precision-grasp", "plan", "--seed", "0"], "argument --seed: expected an integer from 1 to 4294967295, got 0"),
    (["manifold", "precision-grasp", "plan", "--move", "0,0,0"], "--move: 2 values"),
    (["manifold", "precision-grasp", "plan", "--rotate", "1.2", "--move", "0,0"], "no equilibrium holds the object"),
    (["manifold", "no-such-grasp", "plan"], "invalid choice"),
    (["manifold", "power-grasp", "regulation", "--vsa", "--load", "sky"], "invalid choice"),
    # an index is an integer: 0.7 was truncated to 0 (the API refuses 0.5 by name)
    (["manifold", "precision-grasp", "regulation", "--entries", "0.7,0"], "--entries: expected comma-separated integers"),
    (["manifold", "precision-grasp", "regulation", "--entries", "0,0;;1,1"], "--entries '0,0;;1,1': an empty item"),
    # an empty item was dropped: 0,,-0.3 moved by (0, -0.3)
    (["manifold", "precision-grasp", "plan", "--move", "0,,-0.3"], "--move '0,,-0.3': an empty item"),
    (["manifold", "precision-grasp", "equilibrium", "--set", "q_r=.1,,0,0,0"], "--set q_r '.1,,0,0,0': an empty item"),
    # a repeated --set kept the last
    (["manifold", "precision-grasp", "equilibrium", "--set", "q_r=.1,0,0,0", "--set", "q_r=.2,0,0,0"],
     "--set q_r: given twice"),
    (["manifold", "precision-grasp", "path", "--set", "q_r=.1,0,0,0", "--set", " q_r=.2,0,0,0"], "--set q_r: given twice"),
])
def test_bad_input_exits_2_with_one_line(argv, message, capsys, tmp_path):
    out = tmp_path / "never"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists() or not any(out.iterdir())
