"""The command line, run in-process and as a real subprocess."""

import subprocess
import sys

import pytest

import fundamental as F
from fundamental.cli import main


def test_derive_prints_definitions_and_named_blocks(capsys):
    assert main(["derive", "grasp", "--levels", "soft_synergy_elastic", "--no-preload"]) == 0
    out = capsys.readouterr().out
    assert "K := (" in out and "C_u := (G K G^T)^-1" in out
    assert "M[f, sigma_r] = (I - K G^T C_u G) K J S   # controllable_internal_forces R_f" in out


def test_derive_writes_files_only_where_asked(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tex, md = tmp_path / "out" / "fge.tex", tmp_path / "fge.md"
    tex.parent.mkdir()
    assert main(["derive", "grasp", "--inputs", "w_e,sigma_r", "--latex", str(tex), "--markdown", str(md),
                 "--trace"]) == 0
    out = capsys.readouterr().out
    assert "policy" in out and "column u" in out  # the trace
    assert "\\documentclass" in tex.read_text() and "$$" in md.read_text()
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["fge.md", "fge.tex"]


@pytest.mark.parametrize("flag, first, last", [("--latex", "\\documentclass", "\\end{document}"),
                                               ("--markdown", "# Canonical form", "$$")])
def test_a_document_on_stdout_is_all_that_goes_there(flag, first, last, capsys):
    assert main(["derive", "grasp", "--levels", "rigid", flag, "-", "--trace", "--check", "2"]) == 0
    out, err = capsys.readouterr()
    body = "\n".join(line for line in out.splitlines() if not line.startswith("%")).strip()  # the banner's comments
    assert body.startswith(first) and body.endswith(last), out[:300]
    assert "M[c_o, w_e] =" in err and "policy" in err and "PASS" in err  # the text, the trace, the check
    assert "M[c_o, w_e] =" not in out and "PASS" not in out


def test_a_document_on_stdout_leaves_the_wrote_line_to_stderr(tmp_path, capsys):
    tex = tmp_path / "cf.tex"
    assert main(["derive", "grasp", "--levels", "rigid", "--markdown", "-", "--latex", str(tex)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("# Canonical form") and out.strip().endswith("$$") and f"wrote LaTeX to {tex}" in err
    assert "\\documentclass" in tex.read_text()


def test_two_documents_on_stdout_are_refused(capsys):
    assert main(["derive", "grasp", "--levels", "rigid", "--latex", "-", "--markdown", "-"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --latex -, --markdown -: both to standard output") and len(err.splitlines()) == 1


def test_derive_with_check_is_the_main_job(capsys):
    assert main(["derive", "grasp", "--check", "3", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "worst error" in out and "PASS" in out


@pytest.mark.parametrize("levels", ["rigid", "elastic", "hard_synergy", "soft_synergy",
                                    "elastic_joints,synergy,elastic_synergy"])
def test_compare_passes(levels, capsys):
    assert main(["compare", "grasp", "--levels", levels, "--random", "3", "--seed", "2",
                 "--sizes", "n_c=7,n_q=5"]) == 0
    out = capsys.readouterr().out
    assert "controllable_internal_forces" in out and "PASS" in out


def test_compare_planar_and_given_sizes(capsys):
    assert main(["compare", "grasp", "--planar", "--no-preload", "--random", "2",
                 "--sizes", "n_c=4,n_q=4,n_s=1,n_w=3"]) == 0
    assert "n_c=4, n_q=4, n_s=1" in capsys.readouterr().out


def test_compare_fails_above_its_tolerance(capsys):
    assert main(["compare", "grasp", "--random", "2", "--tol", "1e-30"]) == 1
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["compare", "grasp", "--levels", "soft"], "unknown stack 'soft'"),
    (["compare", "grasp", "--sizes", "n_c=9,n_x=2"], "unknown size(s) ['n_x']"),
    (["compare", "grasp", "--sizes", "n_c=nine"], "expected name=positive-integer"),
    (["compare", "grasp", "--sizes", "n_w=3"], "n_w is fixed to 6"),
    (["compare", "grasp", "--random", "0"], "argument --random: expected an integer from 1 to 1000000, got 0"),
    (["compare", "grasp", "--tol", "-1"], "argument --tol: expected a number in (0, 1), got -1"),
    (["derive", "grasp", "--inputs", "u,q"], "total size"),
    # '²'.isdigit() is True but int('²') raises: a traceback and exit 1 before; int('٣') is 3
    (["compare", "grasp", "--random", "2", "--seed", "1", "--sizes", "n_c=\u00b2"], "got 'n_c=\u00b2'"),
    (["compare", "grasp", "--random", "2", "--sizes", "n_c=\u0663"], "got 'n_c=\u0663'"),
    (["codegen", "grasp", "--sizes", "n_c=\u00b2,n_q=4", "--out", "never"], "got 'n_c=\u00b2'"),
    (["compare", "grasp", "--random", "\u00b2"], "argument --random: expected an integer"),
    (["compare", "grasp", "--random", "1_0"], "argument --random: expected an integer"),
    (["compare", "grasp", "--tol", "\u0661e-3"], "argument --tol: expected a number"),
    # an empty item is refused, not dropped
    (["compare", "grasp", "--random", "2", "--sizes", "n_c=9,,n_q=8"], "--sizes 'n_c=9,,n_q=8': an empty item"),
    (["codegen", "grasp", "--sizes", "n_c=3,n_q=4,n_s=1", "--structure", "K_c=diagonal,", "--out", "never"],
     "--structure 'K_c=diagonal,': an empty item"),
    (["codegen", "grasp", "--sizes", "n_c=3,n_q=4,n_s=1", "--outputs", "f:sigma_r,,u:sigma_r", "--out", "never"],
     "an empty item"),
    (["humanoid", "push", "--mu", "0.1,,0.5"], "--mu '0.1,,0.5': an empty item"),
])
def test_bad_input_exits_2_with_a_message(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()


def test_console_entry_point_runs():
    r = subprocess.run([sys.executable, "-m", "fundamental", "derive", "grasp", "--levels", "elastic"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "grasp_compliance" in r.stdout


def test_numbers_in_text_are_ascii_digits_only():
    """checks.number_text, under every number a flag reads: Python's int() and float() read other
    scripts' digits ('\u0663' is 3) and digit groups ('1_0' is 10), and '\u00b2'.isdigit() is True
    though int('\u00b2') fails; none of them is refused by a parse, each is refused by name here."""
    from fundamental import checks

    for text, kind, value in (("12", int, 12), (" -3 ", int, -3), ("+7", int, 7), ("2.5e-3", float, 0.0025),
                              ("-1", float, -1.0), (".5", float, 0.5)):
        assert checks.number_text(text, "n", kind) == value and type(checks.number_text(text, "n", kind)) is kind
    for text, kind in (("\u00b2", int), ("\u0663", int), ("1_0", int), ("2.0", int), ("", int), ("\u0661.\u0665", float),
                       ("1_0.5", float), ("x", float), ("\uff18", float)):
        with pytest.raises(F.ParameterError, match="^n: expected"):
            checks.number_text(text, "n", kind)
