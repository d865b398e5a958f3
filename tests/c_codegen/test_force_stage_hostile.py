"""Hostile cases of the generated force stage (issue 23): each test here is a defect found by
attacking ``codegen.generate(..., forces=...)``, the CLI's --forces flags, the C of
templates/forces.c.j2 / _cones.c.j2 / _cones_call.c.j2 and the loaded evaluator's ForceStep, and
fails until it is fixed. The reference is the project's own: forces.ForceTracker (Clarabel, DAQP)
on the same blocks, and the project's rules (bad input refused by name before any work, statuses
verified, nothing silently ignored, generated folders that pass their own make check).

The folders are kernel calls (shape mx) of the small Allegro grasp: the force stage is what is
attacked, and they compile fastest."""

import json
import shutil
import subprocess

import numpy as np
import pytest

import codegen
import fundamental as F
from codegen import forces as force_stage
from codegen.force_call import ForceStep
from fundamental import forces
from fundamental.analysis.forces.constraints import tangents
from fundamental.cli import main
from fundamental.errors import ParameterError
from fundamental.robots.embedded import grasp_force_contacts

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}
F_MAX = 10.0


@pytest.fixture(scope="module")
def allegro():
    g = F.examples.allegro_sphere()
    return g, F.posture_blocks(g), F.canonical_form(g.system())


def _generate(allegro, out, **kwargs):
    g, pb, cf = allegro
    return codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="allegro", shape="mx",
                            out_dir=out, **kwargs)


def _step(folder):
    ev = codegen.load(folder)
    return ForceStep(ev.lib, ev.name, ev.meta["forces"])


def _call(step, f_0, R_f, G):
    f_0, R_f, G = np.ascontiguousarray(f_0, float), np.asfortranarray(R_f, float), np.asfortranarray(G, float)
    return step(f_0.ctypes.data, R_f.ctypes.data, G.ctypes.data)


def _blocks(folder, pb):
    ev = codegen.load(folder)
    out = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))()
    return np.array(out.map("f", "q_r")), np.array(out.block("G"))


# -- options: refused by name before any work, never silently ignored ---------------------------

def test_facets_with_exact_cones_are_refused_not_ignored(allegro, tmp_path):
    """The CLI refuses --facets with --cone exact ("--cone exact has none"); the Python API
    generates the folder and drops facets=8 without a word (codegen/forces.py options: facets is
    checked as a count, never against the cone)."""
    with pytest.raises(ParameterError, match="facets"):
        _generate(allegro, tmp_path / "x", forces="min_norm", cone="exact", facets=8)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("kwargs", [{"cone": "exact"}, {"facets": 8}, {"cone": "outer", "facets": 16}])
def test_cone_and_facets_without_forces_are_refused_not_ignored(allegro, tmp_path, kwargs):
    """mu, f_min, f_max and torsion without forces= are refused ("options of the force stage;
    give forces= too"), and so are --cone and --facets on the command line; the Python API takes
    cone= and facets= without forces= and generates a folder without any force stage
    (codegen/forces.py options returns None before looking at them)."""
    with pytest.raises(ParameterError, match="forces"):
        _generate(allegro, tmp_path / "x", forces=None, **kwargs)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["0.05", "0.1"])
def test_an_f_max_not_above_the_default_f_min_names_the_flag(tmp_path, capsys, value):
    """--f-max 0.05 passes the flag's own type (> 0) and is then refused by grasp_force_contacts
    as "f_max: expected a number in (0.1, 1e+100]": the Python field, not the flag, and a bound
    (the default f_min, 0.1 N) that the command line has no flag to change."""
    argv = ["codegen", "grasp", "--robot", "allegro_right_hand", "--forces", "margin", "--f-max", value,
            "--out", str(tmp_path / "c")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(("error: --f-max", "error: argument --f-max")), err
    assert not (tmp_path / "c").exists()


def test_an_infeasible_reference_posture_says_why(allegro):
    """A low friction (mu=1e-9, accepted: mu in (0, 10]) or f_max just above f_min makes the
    test posture's problem infeasible, and generation stops (after the derivation) with
    "the reference posture's force problem is infeasible (); ...": the detail is empty, since
    forces.ForceTracker gives none for an infeasible min_norm (codegen/forces.py reference)."""
    g, pb, _ = allegro
    problem = pb.force_problem(g.n_c, "min_norm", "inner", 4, mu=0.5)
    stage = force_stage.ForceStage(problem, g.n_c, g.n_q, 6, "R_f", "block_G")
    with pytest.raises(ParameterError) as caught:  # nothing to choose (R_f = 0) and the hand pulling
        force_stage.reference(stage, -g.preload_forces(), np.zeros((g.n_c, g.n_q)), np.zeros((6, g.n_c)))
    message = str(caught.value)
    assert "infeasible" in message
    assert "()" not in message, message


# -- the folder's life: regeneration -----------------------------------------------------------

def test_a_daqp_folder_regenerated_with_exact_cones_can_be_regenerated_again(allegro, tmp_path):
    """min_norm over pyramids writes the 26 DAQP files; regenerated in the same folder with exact
    cones (no DAQP), the new manifest no longer records them but they stay, and from then on
    every generation into the folder, the first one included, is refused: "holds files the
    generator did not write: ['DAQP_LICENSE', ...]" (they are the generator's; codegen/folder.py
    write_atomically never removes what the previous manifest recorded)."""
    out = tmp_path / "c"
    _generate(allegro, out, forces="min_norm", cone="pyramid")
    _generate(allegro, out, forces="min_norm", cone="exact")
    recorded = set(codegen.read_manifest(out)["files"]) | {".fundamental-codegen.json"}
    orphans = sorted(p.name for p in out.iterdir() if p.name not in recorded)
    assert not orphans, orphans
    _generate(allegro, out, forces="min_norm", cone="pyramid")  # the first command, again


# -- the trust boundary: the manifest's force stage ---------------------------------------------

def test_a_force_source_that_is_not_vendored_is_refused(allegro, tmp_path):
    """The manifest's forces.sources are compiled into the library; the check is only that each
    is a recorded .c file (codegen/folder.py _check_manifest), so an interior-point folder
    whose manifest lists its own allegro.c fails in the linker (RuntimeError, "multiple
    definition of allegro_eval") and one listing test_allegro_forces.c compiles the test program
    into the library. An interior-point folder has no sources; a DAQP folder only DAQP's."""
    out = _generate(allegro, tmp_path / "c", forces="margin", cone="exact", f_max=F_MAX)
    path = out / ".fundamental-codegen.json"
    pristine = path.read_text()
    for bad in (["allegro.c"], ["test_allegro_forces.c"], ["test_allegro.c"]):
        meta = json.loads(pristine)
        meta["forces"]["sources"] = bad
        path.write_text(json.dumps(meta))
        with pytest.raises(ParameterError, match="source"):
            codegen.read_manifest(out)


@pytest.mark.slow  # a compile of the evaluator
def test_a_manifest_without_its_force_stage_is_refused(allegro, tmp_path):
    """A manifest edited to drop "forces" (its hashes intact) loads as an evaluator without a
    force stage: the prepared call's .forces is None, silently, though the folder's recorded
    files are allegro_forces.h/.c and its header says so."""
    g, pb, _ = allegro
    out = _generate(allegro, tmp_path / "c", forces="margin", cone="exact", f_max=F_MAX)
    path = out / ".fundamental-codegen.json"
    meta = json.loads(path.read_text())
    meta.pop("forces")
    path.write_text(json.dumps(meta))
    try:
        ev = codegen.load(out)
    except ParameterError:
        return
    res = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))()
    pytest.fail(f"loaded without its force stage: forces = {res.forces!r}")


# -- the interior point ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def margin_exact(allegro, tmp_path_factory):
    """margin over exact cones, the README's grasp (mu 0.5, f_max 10 N)."""
    return _generate(allegro, tmp_path_factory.mktemp("hostile") / "margin_exact", forces="margin", cone="exact",
                     f_max=F_MAX)


@pytest.fixture(scope="module")
def margin_exact_mu10(allegro, tmp_path_factory):
    """margin over exact cones with the largest friction coefficient taken (mu = 10)."""
    return _generate(allegro, tmp_path_factory.mktemp("hostile") / "margin_exact_mu10", forces="margin",
                     cone="exact", mu=10.0, f_max=F_MAX)


def _apex_case(g):
    """Every fingertip pushing 1 N along its inward normal (the first 3 N), no tangential force,
    G_b = 0, and R_f moving only the first contact's tangential force: three cones keep a zero
    tail along every direction the interior point takes, so their heads c0 . f - t move along
    the cone's axis through its apex."""
    contacts = grasp_force_contacts(g, f_max=F_MAX)
    f_0 = np.concatenate([n * (3.0 if i == 0 else 1.0) for i, n in enumerate(g.inward_normals())])
    R_f = np.zeros((g.n_c, g.n_q))
    R_f[0:3, 0:2] = tangents(contacts[0].normal).T
    return contacts, f_0, R_f, np.zeros((6, g.n_c))


@pytest.mark.slow  # a generation and a compile
def test_a_cone_whose_tail_stays_zero_is_not_stepped_through_its_apex(allegro, margin_exact):
    """_cones.c.j2 max_step: a cone whose tail does not move has a double root (the line touches
    the cone only at its apex), which round-off turns into disc < 0, and the cone is skipped
    ("never on the boundary"); the step then takes the head below zero, the next scaling finds
    s outside the cone (s0 = -0.03, tail 0) and the call says "failed" after 2 iterations. The
    tracker solves it: margin 0.5 N (the other contacts' cones, 0.5 x 1 N)."""
    g = allegro[0]
    contacts, f_0, R_f, G = _apex_case(g)
    got = _call(_step(margin_exact), f_0, R_f, G)
    ref = forces.ForceTracker(list(contacts), "margin", "exact").solve(f_0, R_f, G)
    assert ref.status == "optimal" and ref.value == pytest.approx(0.5, abs=1e-6)
    assert got.status == "optimal", (got.status, got.solver_flag)
    assert got.margin == pytest.approx(ref.value, abs=1e-6)


@pytest.mark.slow  # a generation and a compile
def test_the_margin_with_a_high_friction_is_optimal_as_the_tracker_says(allegro, margin_exact_mu10):
    """mu = 10: the normal bounds alone fix the margin ((f_max - f_min) / 2 = 4.95 N) and the
    tangential forces are free on a face of optima. The normal matrix P + Ab^T Ab (P = 0, 1e-13
    on the diagonal, _cones.c.j2 normal) loses positive definiteness as the active rows' scaling
    grows, its Cholesky fails at a merit of 7.6e-8 (one step short of IPM_TOL 1e-9) and the call
    says "inaccurate", at the folder's own test posture and at 42 of 100 postures near it, where
    Clarabel says optimal (the margins agree to 2e-10). (TALOS feet and hands, margin exact:
    13 of 300 random blocks end the same way.)"""
    g, pb, _ = allegro
    R_f, G = _blocks(margin_exact_mu10, pb)
    f_0 = g.preload_forces()
    tracker = forces.ForceTracker(list(grasp_force_contacts(g, mu=10.0, f_max=F_MAX)), "margin", "exact")
    step, rng = _step(margin_exact_mu10), np.random.default_rng(2)
    statuses = []
    for k in range(20):
        R_k = R_f if k == 0 else R_f + 0.02 * rng.standard_normal(R_f.shape)
        f_k = f_0 if k == 0 else f_0 + 0.3 * rng.standard_normal(f_0.shape)
        got, ref = _call(step, f_k, R_k, G), tracker.solve(f_k, R_k, G)
        statuses.append((k, got.status if got.code != 6 else "optimal", ref.status))
    assert all(a == b for _, a, b in statuses), [s for s in statuses if s[1] != s[2]]


@pytest.mark.slow  # a compile of the test program
def test_a_high_friction_margin_folder_passes_its_own_make_check(margin_exact_mu10):
    """The folder generated with mu=10 fails make check: "call 0: code 5, ... forces relative
    error 4.07e-01, smallest margin 4.95 N (Python 4.95) ... FAIL: 2 failure(s)". Two causes:
    the status above, and test_forces.c.j2 comparing the margin's forces with the reference's to
    1e-6, though they are not unique (the tests of the margin compare its value)."""
    done = subprocess.run(["make", "-C", str(margin_exact_mu10), "check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-1500:] + done.stderr[-1500:]


@pytest.mark.slow  # a generation and a compile
def test_tiny_blocks_are_refused_or_solved_not_called_infeasible(allegro, margin_exact):
    """NAME_forces refuses values past MAX_MAGNITUDE but not nonzero ones below MIN_MAGNITUDE
    (the evaluator's own inputs are held to NAME_IN_RANGE; forces.c.j2 forces_finite checks only
    the top): with R_f scaled by 1e-160 the QR's sums of squares are subnormal, E is wrong, and
    the call says "infeasible" (min_norm: the same) where the tracker, on the same blocks, says
    optimal. Either code 2 (bad input) or the tracker's answer would be right."""
    g, pb, _ = allegro
    R_f, G = _blocks(margin_exact, pb)
    rng = np.random.default_rng(3)
    f_0 = g.preload_forces() + 0.3 * rng.standard_normal(g.n_c)
    ref = forces.ForceTracker(list(grasp_force_contacts(g, f_max=F_MAX)), "margin", "exact").solve(
        f_0, R_f * 1e-160, G)
    got = _call(_step(margin_exact), f_0, R_f * 1e-160, G)
    assert ref.status == "optimal"
    assert got.status in ("bad input", "optimal"), (got.status, got.margin, ref.value)
    if got.status == "optimal":
        assert got.margin == pytest.approx(ref.value, abs=1e-6 * got.scale)


# -- DAQP's workspace --------------------------------------------------------------------------

@pytest.mark.slow  # a generation, a compile of the test program and valgrind
def test_the_daqp_workspace_is_freed(allegro, tmp_path):
    """NAME_forces_free calls free_daqp_workspace only; the LDP that setup_daqp allocated
    (sense, Rinv, RinvD, v, the scaling's M, Mu, dupper, dlower) needs free_daqp_ldp too.
    valgrind on test_allegro_forces: "definitely lost: 3,360 bytes in 8 blocks", from
    allocate_daqp_ldp under allegro_forces_init; every ForceStep (each prepared call) leaks it."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed")
    out = _generate(allegro, tmp_path / "daqp", forces="min_norm", cone="pyramid")
    built = subprocess.run(["make", "-C", str(out), "test_allegro_forces"], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-2000:]
    done = subprocess.run([valgrind, "--leak-check=full", "--errors-for-leak-kinds=definite", "--error-exitcode=9",
                           "./test_allegro_forces"], cwd=out, capture_output=True, text=True)
    assert "PASS: 0 failure(s)" in done.stdout
    assert done.returncode == 0, done.stderr[-2500:]


# -- the command line --------------------------------------------------------------------------

def test_two_fingertips_exit_2_with_one_line(tmp_path):
    """--contacts of two fingertips (the help says two leave the sphere free to turn): the
    command exits 2, but stderr holds three lines: a UserWarning with its file, line and source
    text (fundamental/robots/posture.py:234, "params = grasp.parameters()"), then the error.
    (Not the force stage's own: the same without --forces.) Run as a process: pytest would
    capture the warning itself."""
    import os
    import sys
    from pathlib import Path

    root = str(Path(F.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, "-m", "fundamental", "codegen", "grasp", "--robot", "allegro_right_hand",
                           "--contacts", "link_3.0_tip,link_7.0_tip", "--forces", "min_norm",
                           "--out", str(tmp_path / "c")], capture_output=True, text=True, env=env)
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "c").exists()
