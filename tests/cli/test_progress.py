"""Progress: each long command tells its named stages on standard error, in order, as one
``progress:`` line each, and its standard output is what the library gives without progress;
a refusal comes alone, before any stage; the printer never fails a run (standard error closed,
a broken pipe); the library prints nothing unless asked."""

import io
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fundamental as F
from fundamental import checks
from fundamental.analysis.verification import DEFAULT_TOL, compare
from fundamental.cli import main
from fundamental.cli.common import stage

POLICIES = ("displacement_method", "force_method", "identity_first", "primitive_first")
#: the tree under test, for the subprocesses
ENV = {**os.environ, "PYTHONPATH": str(Path(F.__file__).resolve().parents[1])}


def _derivation(columns: int) -> list:
    """The stages of a derivation: each pivot order's elimination, then its measure."""
    out = []
    for k, policy in enumerate(POLICIES, 1):
        out += [rf"pivot order {k} of 4 \({policy}\): eliminating {columns} block columns",
                rf"pivot order {k} of 4 \({policy}\): factoring its \d+ maps and \d+ definitions? to measure "
                r"their printed length"]
    return out


def _stages(err: str) -> list:
    """The stage lines of standard error; every line of it must be one."""
    lines = err.splitlines()
    assert all(line.startswith("progress: ") for line in lines), err[-800:]
    return [line.removeprefix("progress: ") for line in lines]


def _in_order(stages: list, expected: list):
    assert len(stages) == len(expected), "\n".join(stages)
    for got, want in zip(stages, expected, strict=True):
        assert re.fullmatch(want, got), (got, want)


def test_derive_tells_each_pivot_order_then_the_printing(capsys):
    assert main(["derive", "grasp", "--levels", "rigid"]) == 0
    out, err = capsys.readouterr()
    _in_order(_stages(err), _derivation(5) + ["printing the maps"])
    assert out == F.canonical_form(F.models.grasp("rigid")).text() + "\n"  # the derivation, without progress


def test_derive_with_check_tells_the_instances_too(capsys):
    assert main(["derive", "grasp", "--levels", "rigid", "--check", "2"]) == 0
    out, err = capsys.readouterr()
    instances = [rf"instance {k} of 2: symbolic, replay against the dense solve" for k in (1, 2)]
    _in_order(_stages(err), _derivation(5) + ["printing the maps"] + instances)
    cf = F.canonical_form(F.models.grasp("rigid"))
    table = compare(cf, 2, 0, None, DEFAULT_TOL).table(cf.system.named_blocks)
    assert out == cf.text() + "\n\n" + table + "\n"


def test_compare_on_c_tells_generation_and_compilation(capsys):
    import codegen

    argv = ["compare", "grasp", "--levels", "rigid", "--no-preload", "--random", "2", "--backend", "c"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    generation = [r"lowering the canonical form to CasADi \(flattened scalar code\)",
                  r"the test program's reference instance \(seed 0\)",
                  r"CasADi writing the C of \d+ instructions \(flattened scalar code\)",
                  r"the sources from the templates, written to .*fundamental-compare-.*",
                  r"compiling the C evaluator"]
    instances = [rf"instance {k} of 2: symbolic, replay, c against the dense solve" for k in (1, 2)]
    _in_order(_stages(err), _derivation(5) + generation + instances)
    cf = F.canonical_form(F.models.grasp("rigid", preload=False))
    sizes = F.analysis.verification.default_sizes(cf.system)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        ev = codegen.load(codegen.generate(cf, sizes=sizes, outputs="all", name="compare_eval", out_dir=tmp))
        table = compare(cf, 2, 0, None, DEFAULT_TOL, extra={"c": ev}).table(cf.system.named_blocks)
    assert out == table + "\n"


def _folder(path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(path.iterdir()) if p.is_file()}


def test_codegen_tells_its_stages_writes_what_the_api_writes_and_its_makefile_says_what_it_does(tmp_path, capsys):
    import codegen

    cli, api = tmp_path / "cli", tmp_path / "api"
    argv = ["codegen", "grasp", "--levels", "rigid", "--no-preload", "--planar", "--sizes", "n_c=3,n_q=3",
            "--out", str(cli)]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    _in_order(_stages(err), _derivation(5) + [
        r"lowering the canonical form to CasADi \(flattened scalar code\)",
        r"the test program's reference instance \(seed 0\)",
        r"CasADi writing the C of \d+ instructions \(flattened scalar code\)",
        rf"the sources from the templates, written to {re.escape(str(cli))}"])
    cf = F.canonical_form(F.models.grasp("rigid", preload=False, n_w=3))
    codegen.generate(cf, sizes={"n_c": 3, "n_q": 3}, structure={}, out_dir=api)  # the CLI's defaults, silent
    assert _folder(cli) == _folder(api)
    assert out.splitlines() == [
        f"wrote rigid.h, rigid.c, test_rigid.c, CMakeLists.txt, Makefile, README.md to {cli}",
        "inputs G, J, K_c",
        "shape sx; outputs C_g = M[u, w_e], T_f = M[f, w_e], R_f = M[f, q], R_u = M[u, q]",
        f"build and test: make -C {cli} check"]
    made = subprocess.run(["make", "-C", str(cli), "check"], capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stdout[-2000:] + made.stderr[-2000:]
    lines = made.stdout.splitlines()
    said = [i for i, line in enumerate(lines) if line.startswith(("compiling rigid.c: the evaluator",
                                                                  "running test_rigid: the reference instance"))]
    assert re.fullmatch(r"compiling rigid.c: the evaluator, \d+ kB of C \(the longest step\)", lines[said[0]])
    assert len(said) == 2 and "-o rigid.o rigid.c" in lines[said[0] + 1] and lines[said[1] + 1] == "./test_rigid"
    assert lines[-2] == "PASS: 0 failure(s)"


def test_a_posture_evaluator_tells_the_lowering_composed_with_the_kinematics(tmp_path, capsys):
    out_dir = tmp_path / "p"
    assert main(["codegen", "grasp", "--example", "precision-grasp", "--out", str(out_dir)]) == 0
    err = capsys.readouterr().err
    _in_order(_stages(err), _derivation(6) + [  # the elastic FGE: 6 dependents
        r"lowering the canonical form to CasADi \(flattened scalar code\), composed with the grasp kinematics",
        r"the test program's reference instance \(seed 0\)",
        r"CasADi writing the C of \d+ instructions \(flattened scalar code\)",
        rf"the sources from the templates, written to {re.escape(str(out_dir))}"])


def test_the_symbolic_example_tells_its_steps_and_the_derivation_between(capsys):
    from fundamental.studies.grasp_report import symbolic_example

    assert main(["example", "precision-grasp", "--symbolic"]) == 0
    out, err = capsys.readouterr()
    _in_order(_stages(err), [r"precision-grasp: GEROME-B on FGE \[elastic\] .*"] + _derivation(6) + [
        r"precision-grasp: the named blocks on the explicit G, J, K_c, K_q \(exact rational functions\)",
        r"precision-grasp: 4 named blocks in closed form"])
    assert out == symbolic_example("precision-grasp").text()


def test_a_humanoid_study_tells_itself_after_the_robot_line(capsys):
    from fundamental.robots.humanoid import Humanoid
    from fundamental.studies import humanoid_report as hr

    assert main(["humanoid", "stance", "--contacts", "feet"]) == 0
    out, err = capsys.readouterr()
    _in_order(_stages(err), ["the stance on feet: equilibrium, finite differences, ranks"])
    robot = Humanoid("talos")
    head = f"talos: {robot.n_q} joints, {robot.mass:.2f} kg, posture {robot.info['posture']}"
    assert out == head + "\n" + hr.stance_report(robot.stance(robot.contact_set(["feet"]))) + "\n"


@pytest.mark.parametrize("argv, message", [
    (["compare", "grasp", "--random", "1", "--sizes", "n_zz=3"], "--sizes: unknown size(s) ['n_zz']"),
    (["compare", "grasp", "--levels", "rigid", "--random", "1", "--backend", "c", "--sizes", "n_c=9000,n_q=9000"],
     "--sizes"),
    (["derive", "grasp", "--check", "1", "--sizes", "n_w=3"], "--sizes: size n_w is fixed to 6"),
    (["codegen", "grasp", "--levels", "rigid", "--sizes", "n_c=3,n_q=3", "--outputs", "f:nothing", "--out", "never"],
     "output f:nothing is not a map"),
    (["codegen", "grasp", "--example", "precision-grasp", "--outputs", "u:nothing", "--out", "never"],
     "output u:nothing is not a map"),
    (["codegen", "grasp", "--example", "precision-grasp", "--out", "/proc/fundamental-progress/never"],
     "cannot make"),
    (["codegen", "grasp", "--example", "precision-grasp", "--blocks", "G_b", "--out", "never"],
     "blocks: ['G_b'] are not produced"),
    (["codegen", "grasp", "--example", "precision-grasp", "--sizes", "n_c=5", "--out", "never"], "n_c=5 given"),
    (["codegen", "humanoid", "--robot", "talos", "--structure", "G_b=zero", "--out", "never"],
     "computed from the posture and cannot be declared"),
    (["humanoid", "stance", "--contacts", "wings"], "wings"),
])
def test_a_refusal_comes_alone_before_any_stage(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and message in err, err[-600:]
    assert not (tmp_path / "never").exists()


def test_the_printer_never_fails_a_run(monkeypatch, capsys):
    class Broken(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stderr", None)  # python 2>&-: print(file=None) would go to stdout
    stage("nothing")
    closed = io.StringIO()
    closed.close()
    for stream in (closed, Broken()):
        monkeypatch.setattr(sys, "stderr", stream)
        stage("nothing")  # ValueError, BrokenPipeError: swallowed
    monkeypatch.undo()
    assert capsys.readouterr() == ("", "")


@pytest.mark.parametrize("how", ["closed", "pipe-left"])
def test_a_command_runs_to_its_end_without_standard_error(how, tmp_path):
    """``2>&-`` and ``2> >(head -c 0)``: the result on stdout, whole, and exit 0."""
    argv = [sys.executable, "-m", "fundamental", "derive", "grasp", "--levels", "rigid"]
    if how == "closed":
        r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, timeout=300, env=ENV,
                           preexec_fn=lambda: os.close(2))
    else:
        p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        p.stderr.close()  # the reader leaves before the first stage
        out = p.stdout.read()
        p.wait(timeout=300)
        r = subprocess.CompletedProcess(argv, p.returncode, out, "")
    assert r.returncode == 0
    assert r.stdout == F.canonical_form(F.models.grasp("rigid")).text() + "\n"


def test_ctrl_c_mid_derivation_leaves_the_stages_then_the_one_line(tmp_path):
    """SIGINT after the first stage of derive humanoid-box (35 s): exit 130, the stages told so
    far, then the interruption's line; nothing on standard output."""
    p = subprocess.Popen([sys.executable, "-m", "fundamental", "derive", "humanoid-box"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=ENV,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # a background shell ignores it
    try:
        first = p.stderr.readline()
        p.send_signal(signal.SIGINT)
        out, rest = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    lines = [first.rstrip("\n")] + rest.splitlines()
    assert p.returncode == 130 and out == "", (p.returncode, lines)
    assert first.startswith("progress: pivot order 1 of 4") and all(line.startswith("progress: ") for line in lines[:-1])
    assert lines[-1] == "error: interrupted; files are written whole or not at all"


@pytest.mark.parametrize("value", [True, 1.0, float("nan"), 1 + 2j, "print", b"x", [print], lambda: None],
                         ids=["True", "1.0", "nan", "complex", "text", "bytes", "list", "no-argument"])
def test_the_library_refuses_a_progress_that_is_not_a_callable(value, tmp_path):
    import codegen

    system = F.models.grasp("rigid", preload=False, n_w=3)
    for call in (lambda: checks.progress(value), lambda: F.canonical_form(system, progress=value),
                 lambda: compare(F.canonical_form(system), 1, progress=value),
                 lambda: codegen.generate(F.canonical_form(system), sizes={"n_c": 3, "n_q": 3}, out_dir=tmp_path / "g",
                                          progress=value)):
        with pytest.raises(F.ParameterError, match=r"^progress: expected"):
            call()
    assert not (tmp_path / "g").exists()


def test_the_library_prints_nothing_unless_asked(capsys):
    system = F.models.grasp("rigid", preload=False, n_w=3)
    cf = F.canonical_form(system)
    compare(cf, 2)
    assert capsys.readouterr() == ("", "")
    heard = []
    F.canonical_form(system, progress=heard.append)
    assert len(heard) == 2 * len(POLICIES) and capsys.readouterr() == ("", "")
    p = F.random_params(system, {"n_c": 3, "n_q": 3}, np.random.default_rng(0))
    assert np.array_equal(F.canonical_form(system, progress=heard.append).evaluate(p).named("grasp_compliance"),
                          cf.evaluate(p).named("grasp_compliance"))
