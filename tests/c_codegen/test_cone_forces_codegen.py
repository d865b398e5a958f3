"""The generated force stage's interior point (exact friction cones, and the margin objective over
pyramids or cones) against the Python path (forces.ForceTracker: Clarabel) on TALOS with feet
and hands: 200 random postures each, the statuses on infeasible and unbounded loads, and the
folder (no DAQP in it, byte-identical regeneration, make check)."""

import subprocess

import numpy as np
import pytest

import codegen
import fundamental as F
from codegen.force_call import ForceStep
from fundamental import forces
from fundamental.cli import main
from fundamental.robots.humanoid import Humanoid

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}
PAIRS = [("min_norm", "exact"), ("margin", "exact"), ("margin", "inner")]


@pytest.fixture(scope="module")
def talos():
    robot = Humanoid("talos")
    contacts = robot.feet() + robot.hands()
    stance = robot.stance(contacts)
    pb = F.posture_blocks(stance)
    cf = F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False))
    return robot, contacts, stance, pb, cf


@pytest.fixture(scope="module")
def folders(talos, tmp_path_factory):
    _, _, _, pb, cf = talos
    root = tmp_path_factory.mktemp("cones")
    out = {}
    for objective, cone in PAIRS:  # mx: the force stage is what is tested, and mx compiles faster
        out[objective, cone] = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="talos",
                                                shape="mx", out_dir=root / f"{objective}_{cone}", forces=objective,
                                                cone=cone)
    return out


def postures(robot, n=200, seed=3):
    rng = np.random.default_rng(seed)
    return [robot.q[7:] + 0.05 * rng.standard_normal(robot.n_q) for _ in range(n)]


@pytest.mark.parametrize("objective, cone", PAIRS)
def test_the_interior_point_matches_the_python_tracker_on_200_random_postures(talos, folders, objective, cone):
    """The margin's optimum is not unique with exact cones (the largest smallest margin is reached
    on a face of forces: Clarabel's own points at tolerances 1e-8 and 1e-11 differ by 1e-4 of the
    force scale), so there its value is compared, and the C's forces are checked to reach it; the
    min_norm optimum is strictly convex, and the margin's linear program over pyramids has a unique
    optimum at these postures: their forces are compared."""
    robot, contacts, stance, pb, _ = talos
    ev = codegen.load(folders[objective, cone])
    call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
    tracker = forces.ForceTracker(contacts, objective, cone)
    worst_f = worst_margin = 0.0
    statuses = []
    for q in postures(robot):
        call.inputs["q"][:, 0] = q
        out = call()
        got, ref = out.forces, tracker.solve(stance.f0, out.map("f", "q_r"), out.block("G_b"))
        statuses.append((got.status if got.code != 6 else "optimal", ref.status))
        if not (got.ok and ref.ok):
            continue
        size = np.abs(ref.f).max()
        worst_f = max(worst_f, np.abs(got.f - ref.f).max() / size)
        worst_margin = max(worst_margin, abs(got.margin - ref.margin) / size)
        # the C's own claims: f = f_0 + E z with E orthonormal in ker G_b, its margin at f itself
        assert np.allclose(got.E.T @ got.E, np.eye(got.E.shape[1]), atol=1e-12)
        assert np.abs(out.block("G_b") @ got.E).max() < 1e-9 * np.abs(out.block("G_b")).max()
        assert np.allclose(got.f, stance.f0 + got.E @ got.z, rtol=0, atol=1e-9 * size)
        assert got.margin == pytest.approx(tracker.cons.margins(got.f).min(), abs=1e-9 * got.scale)
    assert all(g == r for g, r in statuses), [s for s in statuses if s[0] != s[1]][:5]
    assert sum(r == "optimal" for _, r in statuses) >= 190
    assert worst_margin < 1e-6, worst_margin
    if (objective, cone) != ("margin", "exact"):
        assert worst_f < 1e-6, worst_f


def _step(folder):
    ev = codegen.load(folder)
    return ForceStep(ev.lib, ev.name, ev.meta["forces"])


def _both(step, tracker, f_0, R_f, G_b):
    f_0, R_f, G_b = np.ascontiguousarray(f_0), np.asfortranarray(R_f), np.asfortranarray(G_b)
    return step(f_0.ctypes.data, R_f.ctypes.data, G_b.ctypes.data), tracker.solve(f_0, R_f, G_b)


@pytest.mark.parametrize("objective, cone", PAIRS)
def test_infeasible_and_unbounded_loads_are_reported_as_the_tracker_reports_them(talos, folders, objective, cone):
    robot, contacts, stance, pb, _ = talos
    ev = codegen.load(folders[objective, cone])
    call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
    call.inputs["q"][:, 0] = robot.q[7:]
    out = call()
    R_f, G_b = out.map("f", "q_r"), out.block("G_b")
    step, tracker = _step(folders[objective, cone]), forces.ForceTracker(contacts, objective, cone)
    # the robot pulling on the floor: no pushing force holds it
    got, ref = _both(step, tracker, -stance.f0, R_f, G_b)
    assert got.status == ref.status == "infeasible"
    if objective == "margin":  # the best point is kept: how far from feasible, as the tracker says
        assert ref.value < 0 and got.margin == pytest.approx(ref.value, rel=1e-6) and got.f is not None
    else:
        assert got.f is None and np.isnan(got.margin)
    # every force free (R_f = I, G_b = 0): the margins grow without bound, the smallest norm is 0
    free = np.zeros(R_f.shape)
    free[:, : R_f.shape[0]] = np.eye(R_f.shape[0])
    got, ref = _both(step, tracker, stance.f0, free, np.zeros(G_b.shape))
    assert got.status == ref.status == ("unbounded" if objective == "margin" else "optimal")
    if objective == "min_norm":
        assert np.abs(got.f).max() < 1e-6 * np.abs(stance.f0).max()


def test_the_interior_point_folder_carries_no_daqp_and_passes_make_check(folders):
    out = folders["margin", "exact"]
    meta = codegen.read_manifest(out)
    assert meta["forces"]["sources"] == [] and meta["forces"]["solver"] == "ipm"
    assert not any(name.lower().startswith("daqp") for name in meta["files"])
    assert "daqp" not in (out / "talos_forces.h").read_text().lower().replace("daqp's", "")
    assert meta["forces"]["rows"] == len(meta["forces"]["margins"]) == 20  # 10 normal bounds, 10 cones
    done = subprocess.run(["make", "-C", str(out), "check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "PASS: 0 failure(s)" in done.stdout.split("test_talos_forces")[-1]


@pytest.mark.slow  # a second generation (the pyramids' folder's regeneration is in the default run)
def test_the_interior_point_folder_regenerates_byte_identical(talos, folders, tmp_path):
    _, _, _, pb, cf = talos
    out = folders["margin", "exact"]
    again = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="talos", shape="mx",
                             out_dir=tmp_path / "again", forces="margin", cone="exact")
    for name in codegen.read_manifest(out)["files"]:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


@pytest.mark.slow
def test_the_exact_cone_command_builds_and_passes_make_check(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "humanoid", "--robot", "talos", "--contacts", "feet,hands", "--forces", "margin",
                 "--cone", "exact", "--out", str(out)]) == 0
    done = subprocess.run(["make", "-C", str(out), "check", "bench"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "talos_step (posture to forces):" in done.stdout


def test_the_interior_point_folders_readme_states_its_state_and_no_heap(folders, tmp_path):
    """The interior point keeps every buffer in its state: the README's row is the state's fields
    (the host's sizeof adds at most padding), and there is no heap row."""
    import re

    from oracles import host_sizeof

    out = folders["margin", "exact"]
    readme = (out / "README.md").read_text()
    state = int(re.search(r"^\| `talos_forces_state`: every buffer[^|]*\| ([\d,]+) \|$", readme, flags=re.M)
                .group(1).replace(",", ""))
    assert "heap" not in readme.split("## Memory and code size")[1] and "allocates nothing." in readme
    assert state <= host_sizeof(out, "talos_forces.h", "talos_forces_state", tmp_path) < state + 64
