"""The generated force stage (codegen.generate(..., forces=...)): posture to contact forces in C,
checked against the Python path (forces.ForceTracker on the same blocks) on TALOS with feet and
hands, and its statuses (infeasible, rank changed) against what the Python path says."""

import subprocess

import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental import forces
from fundamental.cli import main
from fundamental.errors import FundamentalError, ParameterError
from fundamental.robots.humanoid import Humanoid

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}


@pytest.fixture(scope="module")
def talos(tmp_path_factory):
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    pb = F.posture_blocks(stance)
    cf = F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False))
    out = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="talos", shape="sx",
                           out_dir=tmp_path_factory.mktemp("forces") / "talos", forces="min_norm", cone="pyramid")
    ev = codegen.load(out)
    call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
    return robot, contacts, stance, pb, cf, out, call


def test_forces_match_the_python_tracker_on_200_random_postures(talos):
    robot, contacts, stance, _, _, _, call = talos
    tracker = forces.ForceTracker(contacts, "min_norm", "inner")
    rng = np.random.default_rng(3)
    worst, statuses = 0.0, []
    for _ in range(200):
        call.inputs["q"][:, 0] = robot.q[7:] + 0.05 * rng.standard_normal(robot.n_q)
        out = call()
        ref = tracker.solve(stance.f0, out.map("f", "q_r"), out.block("G_b"))
        got = out.forces
        statuses.append((got.status if got.code != 6 else "optimal", ref.status))
        if got.ok and ref.ok:
            worst = max(worst, np.abs(got.f - ref.f).max() / np.abs(ref.f).max())
            # the C's own claims, checked here: f = f_0 + E z, E orthonormal, G_b E = 0, the margin
            assert np.allclose(got.E.T @ got.E, np.eye(got.E.shape[1]), atol=1e-12)
            assert np.abs(out.block("G_b") @ got.E).max() < 1e-9 * np.abs(out.block("G_b")).max()
            assert np.allclose(got.f, stance.f0 + got.E @ got.z, rtol=0, atol=1e-9 * np.abs(got.f).max())
            margins = tracker.cons.margins(got.f)
            assert got.margin == pytest.approx(margins.min(), abs=1e-9 * got.scale)
    assert all(g == r for g, r in statuses), [s for s in statuses if s[0] != s[1]][:5]
    assert sum(r == "optimal" for _, r in statuses) >= 190  # the comparison is of solved problems
    assert worst < 1e-6, worst


def test_an_infeasible_load_is_reported_infeasible(talos):
    robot, contacts, stance, _, _, _, call = talos
    call.inputs["q"][:, 0] = robot.q[7:]
    call.inputs["f_0"][:, 0] = -stance.f0  # the robot pulling on the floor: no pushing force holds it
    try:
        out = call()
        ref = forces.ForceTracker(contacts, "min_norm", "inner").solve(-stance.f0, out.map("f", "q_r"),
                                                                       out.block("G_b"))
        assert ref.status == "infeasible"
        assert out.forces.status == "infeasible" and out.forces.f is None and np.isnan(out.forces.margin)
    finally:
        call.inputs["f_0"][:, 0] = stance.f0


def test_a_rank_change_is_flagged_and_still_solved(talos, monkeypatch):
    """The force stage's input R_f with half its columns zeroed has a smaller range: the basis
    loses columns, the call says so (code 6), and its forces are the tracker's on those blocks."""
    from codegen.force_call import ForceStep

    robot, contacts, stance, _, _, out_dir, call = talos
    call.inputs["q"][:, 0] = robot.q[7:]
    out = call()
    R_f, G_b = np.asfortranarray(out.map("f", "q_r")), np.asfortranarray(out.block("G_b"))
    step = ForceStep(call.ev.lib, "talos", call.ev.meta["forces"])
    f_0 = np.ascontiguousarray(stance.f0)
    first = step(f_0.ctypes.data, R_f.ctypes.data, G_b.ctypes.data)
    cut = R_f.copy(order="F")
    cut[:, ::2] = 0.0
    second = step(f_0.ctypes.data, cut.ctypes.data, G_b.ctypes.data)
    ref = forces.ForceTracker(contacts, "min_norm", "inner").solve(stance.f0, cut, G_b)
    assert first.code == 0 and second.status == "rank changed" and second.ok
    assert second.E.shape[1] < first.E.shape[1]
    assert second.E.shape[1] == ref.z.shape[0]
    assert np.abs(second.f - ref.f).max() < 1e-6 * np.abs(ref.f).max()
    third = step(f_0.ctypes.data, cut.ctypes.data, G_b.ctypes.data)  # the same rank again: optimal
    assert third.code == 0 and np.array_equal(third.f, second.f)


def test_the_folder_carries_daqp_with_its_licence_and_regenerates_byte_identical(talos, tmp_path):
    _, _, _, pb, cf, out, _ = talos
    meta = codegen.read_manifest(out)
    assert {"DAQP_LICENSE", "DAQP_SOURCE.md", "daqp_api.c", "talos_forces.c", "test_talos_forces.c"} <= set(meta["hashes"])
    assert "MIT License" in (out / "DAQP_LICENSE").read_text()
    assert meta["forces"]["rows"] == len(meta["forces"]["margins"]) == 50
    again = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="talos", shape="sx",
                             out_dir=tmp_path / "again", forces="min_norm", cone="pyramid")
    for name in meta["files"]:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    edited = tmp_path / "edited"
    subprocess.run(["cp", "-r", str(out), str(edited)], check=True)
    with open(edited / "daqp_api.c", "a") as fh:
        fh.write("/* edited */\n")
    with pytest.raises(ParameterError, match="daqp_api.c differs"):
        codegen.load(edited)


def test_force_options_are_refused_by_name_before_any_work(talos, tmp_path, capsys):
    _, _, _, pb, cf, _, _ = talos
    g = F.examples.load("precision-grasp")  # planar: its G is 3 x n_f
    cases = [(dict(kinematics=pb, forces="barrier"), "forces: 'barrier' is not generated"),
             (dict(kinematics=pb, forces="min_norm", facets=2), "facets"),
             (dict(kinematics=pb, forces="min_norm", cone="round"), "cone: unknown 'round'"),
             (dict(kinematics=pb, forces="min_norm", mu=0.5), "mu: a humanoid's contacts carry their own"),
             (dict(kinematics=pb, mu=0.5), "mu: options of the force stage; give forces= too"),
             (dict(sizes={"n_c": 6, "n_q": 5}, forces="min_norm"), "forces: the force stage is generated for a posture"),
             (dict(kinematics=F.posture_blocks(g), forces="min_norm"), "forces: precision-grasp is planar")]
    for kwargs, match in cases:
        system_cf = cf if "sizes" in kwargs or kwargs["kinematics"] is pb else F.canonical_form(g.system())
        with pytest.raises(FundamentalError, match=match):
            codegen.generate(system_cf, out_dir=tmp_path / "x", **kwargs)
    assert not (tmp_path / "x").exists()
    for argv, match in ((["--forces", "min_norm", "--sizes", "n_c=6,n_q=5"], "--forces"),
                        (["--robot", "talos", "--cone", "outer"], "--cone: options of the force stage"),
                        (["--robot", "talos", "--forces", "margin", "--cone", "exact", "--facets", "8"], "--facets"),
                        (["--robot", "talos", "--forces", "barrier"], "argument --forces")):
        assert main(["codegen", "humanoid", *argv, "--out", str(tmp_path / "y")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {match}") and err.count("\n") == 1, err


def test_the_layout_names_joints_and_contacts_as_pinocchio_and_the_stance_order_them(talos):
    robot, contacts, stance, _, _, out, _ = talos
    import json

    layout = json.loads((out / "layout.json").read_text())
    model = robot.model
    q = next(i for i in layout["inputs"] if i["name"] == "q")
    assert len(q["joints"]) == q["rows"] == robot.n_q
    for k, joint in enumerate(q["joints"]):  # q's entry k is pinocchio's configuration entry 7 + k
        assert model.joints[model.getJointId(joint)].idx_q == 7 + k, joint
    rows = [c["rows"] for c in layout["contacts"]]
    assert rows[0][0] == 0 and rows[-1][1] == stance.n_c and all(a[1] == b[0] for a, b in zip(rows[:-1], rows[1:], strict=True))
    for c, item in zip(contacts, layout["contacts"], strict=True):
        assert item["label"] == c.label and model.existFrame(item["frame"]) and len(item["components"]) == c.dim
    assert layout["forces"]["margins"] == list(forces.constraints(contacts, stance.n_c, "inner", 4).labels)
    assert "quaternion x y z w" in layout["conventions"]["pose"] and layout["units"]["force"] == "N"
    header = (out / "talos.h").read_text()
    assert all(j in header for j in q["joints"]) and "f[27..29] gripper_right_base_link" in header


def test_the_default_name_comes_from_the_model(tmp_path):
    from codegen.emit import default_name

    g = F.examples.allegro_sphere()
    assert default_name(F.canonical_form(g.system()), F.posture_blocks(g)) == "allegro_sphere"
    cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
    out = codegen.generate(cf, {"n_c": 6, "n_q": 5, "n_s": 2}, out_dir=tmp_path / "c")
    assert codegen.read_manifest(out)["name"] == "soft_synergy_elastic" and (out / "soft_synergy_elastic.h").exists()
    assert default_name(cf, F.posture_blocks(Humanoid("talos").stance(Humanoid("talos").feet()))) == "talos"


@pytest.mark.slow
def test_the_issue_command_builds_and_passes_make_check(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "humanoid", "--robot", "talos", "--contacts", "feet,hands", "--forces", "min_norm",
                 "--cone", "pyramid", "--out", str(out)]) == 0
    done = subprocess.run(["make", "-C", str(out), "check", "bench"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "talos_step (posture to forces):" in done.stdout and "us per call" in done.stdout
    assert "test_talos_forces" in done.stdout and "PASS: 0 failure(s)" in done.stdout.split("test_talos_forces")[-1]


def test_codegen_keeps_the_constraints_facet_limit():
    """codegen does not import the analysis (the import contract): its copy of the limit is checked here."""
    from codegen import forces as stage
    from fundamental.analysis.forces.constraints import MAX_FACETS

    assert stage.MAX_FACETS == MAX_FACETS


def test_a_zero_base_quaternion_is_refused_by_name(talos):
    """The C normalizes the base quaternion: a zero one was met as a singular pivot (and a hint to
    the dense solve); the prepared call now names the input, as the Python path does."""
    from codegen import posture
    from fundamental.robots.posture import QUATERNION_MIN

    assert posture.QUATERNION_MIN == QUATERNION_MIN  # codegen's copy of the robots' bound
    robot, _, _, _, _, _, call = talos
    call.inputs["q"][:, 0] = robot.q[7:]
    kept = call.inputs["base"][:, 0].copy()
    call.inputs["base"][3:, 0] = 0.0
    try:
        with pytest.raises(ParameterError, match=r"base: the quaternion \[0.0, 0.0, 0.0, 0.0\] .* is \(near\) zero"):
            call()
    finally:
        call.inputs["base"][:, 0] = kept
    assert call().forces.ok


def test_make_bench_prints_the_time_per_call(tmp_path):
    import re

    cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
    out = codegen.generate(cf, {"n_c": 6, "n_q": 5, "n_s": 2}, name="small", out_dir=tmp_path / "c")
    done = subprocess.run(["make", "-C", str(out), "bench"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    found = re.search(r"small_eval: ([0-9.]+) us per call \(median of 7 rounds of 1000; code 0\)", done.stdout)
    assert found and 0.0 < float(found.group(1)) < 1e4, done.stdout


def test_a_name_of_daqps_files_is_refused_and_a_tampered_force_manifest_too(talos, tmp_path, capsys):
    import json
    import shutil

    _, _, _, pb, cf, out, _ = talos
    for name in ("daqp", "daqp_api", "daqp_utils"):
        with pytest.raises(ParameterError, match="carries DAQP's"):
            codegen.generate(cf, kinematics=pb, outputs="f:q_r", forces="min_norm", name=name, out_dir=tmp_path / name)
        assert not (tmp_path / name).exists()
    assert main(["codegen", "humanoid", "--robot", "talos", "--forces", "min_norm", "--name", "daqp",
                 "--out", str(tmp_path / "cli")]) == 2
    assert capsys.readouterr().err.startswith("error: --name: name 'daqp'")
    for key, value in (("n_f", 10), ("rows", 10), ("n_q", 3), ("facets", 8), ("cone", "outer"), ("R_f", "R_u")):
        copy = tmp_path / f"tampered_{key}"
        shutil.copytree(out, copy, ignore=shutil.ignore_patterns("*.so", "*.o"))
        meta = json.loads((copy / ".fundamental-codegen.json").read_text())
        meta["forces"][key] = value  # a force step sized by n_f = 10 wrote past its buffers: a crash
        (copy / ".fundamental-codegen.json").write_text(json.dumps(meta))
        with pytest.raises(ParameterError, match="force stage disagrees with the header"):
            codegen.load(copy)


def test_the_readme_states_the_force_stages_memory(talos, tmp_path):
    """The README's state row is the state's own fields (the host's sizeof adds DAQP's two structs,
    a few hundred bytes), its heap row DAQP's setup for N_F variables and ROWS margins
    (codegen.footprint; checked against valgrind's count in tests/c_codegen/test_mcu.py)."""
    import re

    from oracles import host_sizeof

    from codegen import footprint

    out = talos[5]
    readme = (out / "README.md").read_text()
    rows = dict(re.findall(r"^\| (`talos_forces_state`|heap DAQP)[^|]*\| ([\d,]+) \|$", readme, flags=re.M))
    state, heap = (int(rows[k].replace(",", "")) for k in ("`talos_forces_state`", "heap DAQP"))
    host = host_sizeof(out, "talos_forces.h", "talos_forces_state", tmp_path)
    assert state < host < state + 1024
    meta = codegen.read_manifest(out)["forces"]
    assert heap == footprint.daqp_heap(meta["n_f"], meta["rows"],
                                       footprint.daqp_settings((out / "daqp_types.h").read_text()))
