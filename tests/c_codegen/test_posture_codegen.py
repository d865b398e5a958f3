"""Posture-to-blocks evaluators: one generated C function from the posture (q, object or base
pose, f_0) and the stiffnesses to the canonical maps and the blocks, checked against the
numeric path (pinocchio or the screws, then the symbolic canonical form); strict compile,
valgrind, determinism, error codes. Allegro and TALOS compile for a minute each: ``-m slow``."""

import subprocess

import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental.cli import main
from fundamental.robots.humanoid import Humanoid


def rel(a, b):
    return np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300)


def names(ev):
    return [i.name for i in ev.inputs]


def check_against_numeric_path(out, pb, cf, inputs_list):
    ev = codegen.load(out)
    for v in inputs_list:
        params, numeric = pb.evaluator_params(names(ev), **v), pb.numeric(**v)
        got, want = ev(params), cf.evaluate({k: x for k, x in numeric.items() if k in cf.system.parameters})
        for out_, inp in got.pairs():
            expected = numeric[out_] if inp == "" else want.map(out_, inp)
            assert rel(got.map(out_, inp), expected) < 1e-10, (out_, inp, rel(got.map(out_, inp), expected))
    return ev


def make_check(out):
    r = subprocess.run(["make", "-s", "check"], cwd=out, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr  # -std=c99 -Wall -Wextra -Werror -pedantic
    assert "PASS: 0 failure(s)" in r.stdout and "non-finite instance: return code 2 (expected 2)" in r.stdout
    return r.stdout


@pytest.fixture(scope="module")
def precision(tmp_path_factory):
    out = tmp_path_factory.mktemp("precision") / "c"
    assert main(["codegen", "grasp", "--example", "precision-grasp", "--blocks", "G,J,Q,U", "--name", "pg",
                 "--structure", "K_c=diagonal,K_q=diagonal", "--out", str(out)]) == 0
    g = F.examples.load("precision-grasp")
    return out, F.posture_blocks(g), F.canonical_form(g.system())


def test_precision_grasp_from_the_posture(precision):
    out, pb, cf = precision
    text = make_check(out)
    assert "block_Q    relative error" in text
    rng = np.random.default_rng(4)
    postures = [{"q": pb.reference["q"] + 0.2 * rng.standard_normal(4),
                 "object": pb.reference["object"] + 0.01 * rng.standard_normal(3),
                 "f_0": pb.reference["f_0"] + rng.standard_normal(4)} for _ in range(3)]
    ev = check_against_numeric_path(out, pb, cf, postures)
    assert [i.name for i in ev.inputs] == ["q", "object", "f_0", "K_c", "K_q"]
    assert ev.meta["shape"] == "sx"  # auto: the composed code is small
    assert ev(pb.evaluator_params(names(ev))).block("G").shape == (3, 4)


def test_posture_evaluator_refuses_bad_input_and_runs_clean_under_valgrind(precision):
    out, pb, _ = precision
    ev = codegen.load(out)
    params = pb.evaluator_params(names(ev))
    with pytest.raises(F.ParameterError, match=r"q: expected shape \(4, 1\), got \(4,\)"):
        ev({**params, "q": pb.reference["q"]})
    with pytest.raises(F.ParameterError, match="q"):
        ev({**params, "q": np.full((4, 1), np.nan)})
    with pytest.raises(F.ParameterError, match="K_c"):
        ev({**params, "K_c": np.eye(3)})
    with pytest.raises(F.ParameterError, match="block 'Sigma' was not generated"):
        ev(params).block("Sigma")
    subprocess.run(["make", "-s", "test_pg"], cwd=out, check=True)
    r = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full", "-q", "./test_pg"],
                       cwd=out, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_posture_generation_is_deterministic(precision, tmp_path):
    out, pb, cf = precision
    again = codegen.generate(cf, kinematics=pb, blocks=("G", "J", "Q", "U"), name="pg", out_dir=tmp_path / "c",
                             structure={"K_c": "diagonal", "K_q": "diagonal"})
    for name in ("pg.c", "pg.h", "test_pg.c"):
        assert (out / name).read_bytes().replace(b"fundamental codegen grasp", b"") != b""
        assert (again / name).read_text().split("*/", 1)[1] == (out / name).read_text().split("*/", 1)[1], name


def test_posture_codegen_bad_input_is_one_line(tmp_path, capsys):
    cases = [
        (["codegen", "grasp", "--robot", "allegro_rigt_hand"], "closest: ['allegro_right_hand'"),
        (["codegen", "grasp", "--robot", "allegro_right_hand", "--contacts", "link_3.0_tip,link_15.0_tipp"],
         "no frame 'link_15.0_tipp' in this robot; closest: ['link_15.0_tip'"),
        (["codegen", "humanoid", "--robot", "talos", "--contacts", "feet,hand"], "contacts: unknown ['hand']"),
        (["codegen", "grasp", "--example", "precision-grasp", "--sizes", "n_c=5"], "n_c=5 given, but the grasp"),
        (["codegen", "grasp", "--example", "precision-grasp", "--blocks", "G_b"], "blocks: ['G_b'] are not produced"),
        (["codegen", "grasp", "--example", "precision-grasp", "--structure", "Q=zero"],
         "computed from the posture and cannot be declared"),
        (["codegen", "grasp", "--example", "precision-grasp", "--levels", "rigid"], "fixes its model"),
        (["codegen", "grasp", "--example", "precision-grasp", "--no-com"], "--no-com: options of the humanoid model"),
        (["codegen", "grasp"], "--sizes: required, unless --robot or --example"),
    ]
    for argv, message in cases:
        assert main([*argv, "--out", str(tmp_path / "never")]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "never").exists()


@pytest.mark.slow
def test_allegro_posture_evaluator(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "grasp", "--robot", "allegro_right_hand", "--blocks", "G,J,Q,U", "--shape", "sx",
                 "--structure", "K_c=diagonal,K_q=diagonal", "--out", str(out)]) == 0
    make_check(out)
    g = F.examples.allegro_sphere()
    pb = F.posture_blocks(g)
    rng = np.random.default_rng(5)
    check_against_numeric_path(out, pb, F.canonical_form(g.system()), [
        {"q": pb.reference["q"] + 0.2 * rng.standard_normal(16), "f_0": pb.reference["f_0"]} for _ in range(2)])


@pytest.mark.slow
def test_talos_posture_evaluator(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "humanoid", "--robot", "talos", "--contacts", "feet,hands", "--outputs", "f:q_r,u:w_e",
                 "--blocks", "G_b,J,Q,U_b", "--structure", "K_c=diagonal,K_q=diagonal", "--out", str(out)]) == 0
    make_check(out)
    robot = Humanoid("talos")
    stance = robot.stance(robot.feet() + robot.hands())
    pb = F.posture_blocks(stance)
    rng = np.random.default_rng(6)
    check_against_numeric_path(out, pb, F.canonical_form(F.models.humanoid("elastic", geometric=True, com=True)), [
        {"q": pb.reference["q"] + 0.05 * rng.standard_normal(robot.n_q)} for _ in range(2)])


def test_auto_shape_falls_back_to_loop_kernels_past_the_limit(precision, tmp_path, monkeypatch):
    from codegen import posture

    _, pb, cf = precision
    monkeypatch.setattr(posture, "POSTURE_SX_LIMIT", 10)
    out = codegen.generate(cf, kinematics=pb, name="pgm", out_dir=tmp_path / "c")
    assert codegen.read_manifest(out)["shape"] == "kernel"
    make_check(out)
