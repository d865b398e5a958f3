"""The generated force stage of a grasp (codegen.generate(..., forces=...) with a Grasp's
kinematics): posture to the hand's forces on the object in C, checked against the Python path
(forces.ForceTracker on the grasp's adapted contacts and the same blocks, G in the place of a
stance's G_b) on the Allegro hand holding a sphere, and its statuses (infeasible, rank changed)
against what the Python path says."""

import json
import subprocess

import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental import forces
from fundamental.cli import main
from fundamental.errors import ModelError, ParameterError
from fundamental.robots.embedded import GRASP_F_MIN, GRASP_MU, grasp_force_contacts
from fundamental.robots.hands import Grasp, GraspContact
from fundamental.studies.examples import ALLEGRO_TIPS

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal"}


def _generate(grasp, out, name, **kwargs):
    pb = F.posture_blocks(grasp)
    cf = F.canonical_form(grasp.system())
    kwargs = {"forces": "min_norm", "cone": "pyramid", "shape": "sx"} | kwargs
    path = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name=name, out_dir=out, **kwargs)
    ev = codegen.load(path)
    call = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))
    return pb, cf, path, call


@pytest.fixture(scope="module")
def allegro(tmp_path_factory):
    g = F.examples.allegro_sphere()
    pb, cf, out, call = _generate(g, tmp_path_factory.mktemp("grasp_forces") / "allegro", "allegro")
    return g, pb, cf, out, call


def _jitter(call, g, pb, rng):
    """A posture near the reference: the joints by 0.05 rad, the object by 2 mm and its
    quaternion by 0.01 (the C normalizes it)."""
    call.inputs["q"][:, 0] = g.q_ref + 0.05 * rng.standard_normal(g.n_q)
    obj = pb.reference["object"] + np.r_[0.002 * rng.standard_normal(3), 0.01 * rng.standard_normal(4)]
    call.inputs["object"][:, 0] = obj


def _reset(call, pb):
    for name in ("q", "object", "f_0"):
        call.inputs[name][:, 0] = pb.reference[name]


def test_forces_match_the_python_tracker_on_200_random_postures(allegro):
    g, pb, _, _, call = allegro
    contacts = list(grasp_force_contacts(g))
    tracker = forces.ForceTracker(contacts, "min_norm", "inner")
    rng = np.random.default_rng(5)
    f_0 = g.preload_forces()
    worst, statuses = 0.0, []
    try:
        for _ in range(200):
            _jitter(call, g, pb, rng)
            out = call()
            G = out.block("G")
            ref = tracker.solve(f_0, out.map("f", "q_r"), G)
            got = out.forces
            statuses.append((got.status if got.code != 6 else "optimal", ref.status))
            if got.ok and ref.ok:
                worst = max(worst, np.abs(got.f - ref.f).max() / np.abs(ref.f).max())
                # the C's own claims: f = f_0 + E z, E orthonormal, G E = 0, the margin
                assert np.allclose(got.E.T @ got.E, np.eye(got.E.shape[1]), atol=1e-12)
                assert np.abs(G @ got.E).max() < 1e-9 * np.abs(G).max()
                assert np.allclose(got.f, f_0 + got.E @ got.z, rtol=0, atol=1e-9 * np.abs(got.f).max())
                assert got.margin == pytest.approx(tracker.cons.margins(got.f).min(), abs=1e-9 * got.scale)
                assert got.E.shape[1] == ref.z.shape[0] == 6  # every internal force of four fingertips
    finally:
        _reset(call, pb)
    assert all(g_ == r for g_, r in statuses), [s for s in statuses if s[0] != s[1]][:5]
    assert sum(r == "optimal" for _, r in statuses) >= 190  # the comparison is of solved problems
    assert worst < 1e-6, worst


CONIC = [("min_norm", "exact"), ("margin", "exact"), ("margin", "inner")]
F_MAX = 10.0  # N: the margin's optimum needs a bound (squeezing harder raises every margin)


@pytest.fixture(scope="module")
def conic(tmp_path_factory):
    """The interior point's folders (exact cones, and the margin over pyramids), kernel calls:
    the force stage is what is tested here, and they compile faster."""
    g = F.examples.allegro_sphere()
    root = tmp_path_factory.mktemp("grasp_cones")
    return g, {(o, c): _generate(g, root / f"{o}_{c}", "allegro", forces=o, cone=c, shape="mx",
                                 **({"f_max": F_MAX} if o == "margin" else {})) for o, c in CONIC}


@pytest.mark.slow  # a minute to generate and compile the Allegro's interior point folders (TALOS's are in the default run)
@pytest.mark.parametrize("objective, cone", CONIC)
def test_the_interior_point_matches_the_python_tracker_on_200_random_postures(conic, objective, cone):
    """As the humanoid's (test_cone_forces_codegen): min_norm's forces compared (to 1e-6, or the C's
    point no worse than the reference's), and the margin's value (its forces are not unique with
    exact cones), with the C's forces checked to reach it."""
    g, folders = conic
    pb, _, _, call = folders[objective, cone]
    contacts = list(grasp_force_contacts(g, f_max=F_MAX if objective == "margin" else None))
    tracker = forces.ForceTracker(contacts, objective, cone)
    rng, f_0 = np.random.default_rng(5), g.preload_forces()
    worst_f = worst_margin = 0.0
    statuses = []
    try:
        for _ in range(200):
            _jitter(call, g, pb, rng)
            out = call()
            got, ref = out.forces, tracker.solve(f_0, out.map("f", "q_r"), out.block("G"))
            statuses.append((got.status if got.code != 6 else "optimal", ref.status))
            if got.ok and ref.ok:
                size = np.abs(ref.f).max()
                apart = np.abs(got.f - ref.f).max() / size
                if objective == "min_norm" and apart >= 1e-6:
                    # Clarabel's own points at tolerances 1e-10 and 1e-12 differ by up to 1.2e-5 here:
                    # the C's answer stands if it is as good (feasible, no larger ||f||^2 but by 1e-9 s^2,
                    # what the reference's own margins below 0, to 3e-11 s, may gain), hence as near the
                    # optimum (||f - f*||^2 <= ||f||^2 - ||f*||^2 on the feasible set)
                    assert got.f @ got.f <= ref.f @ ref.f + 1e-9 * got.scale**2 and got.margin >= -1e-9 * got.scale
                    apart = 0.0
                worst_f = max(worst_f, apart)
                worst_margin = max(worst_margin, abs(got.margin - ref.margin) / size)
                assert np.allclose(got.f, f_0 + got.E @ got.z, rtol=0, atol=1e-9 * size)
                assert got.margin == pytest.approx(tracker.cons.margins(got.f).min(), abs=1e-9 * got.scale)
    finally:
        _reset(call, pb)
    assert all(a == b for a, b in statuses), [s for s in statuses if s[0] != s[1]][:5]
    assert sum(r == "optimal" for _, r in statuses) >= 190
    assert worst_margin < 1e-6, worst_margin
    if (objective, cone) != ("margin", "exact"):
        assert worst_f < 1e-6, worst_f


def test_the_margin_of_a_grasp_needs_a_force_bound(allegro, tmp_path, capsys):
    g, pb, cf, _, _ = allegro
    with pytest.raises(ParameterError, match="^f_max: the margin of a grasp's contacts grows without bound"):
        codegen.generate(cf, kinematics=pb, out_dir=tmp_path / "x", forces="margin", cone="exact")
    for value, match in (("0", "argument --f-max"), ("-1", "argument --f-max"), ("nan", "argument --f-max"),
                         ("x", "argument --f-max")):
        assert main(["codegen", "grasp", "--robot", "allegro_right_hand", "--forces", "margin", "--f-max", value,
                     "--out", str(tmp_path / "y")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {match}") and err.count("\n") == 1, err
    assert main(["codegen", "grasp", "--robot", "allegro_right_hand", "--forces", "margin", "--out",
                 str(tmp_path / "y")]) == 2
    assert "--f-max: the margin of a grasp's contacts grows without bound" in capsys.readouterr().err
    assert main(["codegen", "humanoid", "--robot", "talos", "--forces", "margin", "--f-max", "10", "--out",
                 str(tmp_path / "y")]) == 2
    assert capsys.readouterr().err.startswith("error: --f-max: a grasp contact's largest normal force")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_a_squeeze_is_feasible_and_a_pull_is_not(allegro):
    """The sign of the adapted contacts: the hand pushing along the inward normals (the preload,
    a squeeze) satisfies every margin, the hand pulling does not; with nothing to choose (R_f = 0:
    E has no columns) the C and the Python path both keep f_0 and say so."""
    from codegen.force_call import ForceStep

    g, pb, _, _, call = allegro
    contacts = list(grasp_force_contacts(g))
    cons = forces.constraints(contacts, g.n_c, "inner", 4)
    squeeze = g.preload_forces()
    assert all(np.asarray(n) @ squeeze[3 * i:3 * i + 3] > 0 for i, n in enumerate(g.inward_normals()))
    assert cons.margins(squeeze).min() > 0
    assert cons.margins(-squeeze).min() < 0
    out = call()
    G = np.asfortranarray(out.block("G"))
    zero = np.zeros((g.n_c, g.n_q), order="F")
    step = ForceStep(call.ev.lib, "allegro", call.ev.meta["forces"])
    tracker = forces.ForceTracker(contacts, "min_norm", "inner")
    for f_0, want in ((squeeze, "optimal"), (-squeeze, "infeasible"), (squeeze, "optimal")):
        f_0 = np.ascontiguousarray(f_0)
        got = step(f_0.ctypes.data, zero.ctypes.data, G.ctypes.data)
        ref = tracker.solve(f_0, zero, G)
        assert got.status == ref.status == want and got.rank == 0
        if want == "optimal":
            assert np.array_equal(got.f, f_0) and np.array_equal(ref.f, f_0) and got.E is None
            assert got.margin == pytest.approx(ref.margin, abs=1e-12)
        else:
            assert got.f is None and np.isnan(got.margin) and ref.f is None


def test_a_rank_change_is_flagged_and_still_solved(allegro):
    """R_f with all but three columns zeroed has a smaller range: the basis loses columns, the
    call says so (code 6), and its forces are the tracker's on those blocks."""
    from codegen.force_call import ForceStep

    g, pb, _, _, call = allegro
    out = call()
    R_f, G = np.asfortranarray(out.map("f", "q_r")), np.asfortranarray(out.block("G"))
    step = ForceStep(call.ev.lib, "allegro", call.ev.meta["forces"])
    f_0 = np.ascontiguousarray(g.preload_forces())
    first = step(f_0.ctypes.data, R_f.ctypes.data, G.ctypes.data)
    cut = np.zeros_like(R_f, order="F")
    cut[:, [1, 5, 13]] = R_f[:, [1, 5, 13]]  # a flexion joint of the index, the middle finger and the thumb
    second = step(f_0.ctypes.data, cut.ctypes.data, G.ctypes.data)
    ref = forces.ForceTracker(list(grasp_force_contacts(g)), "min_norm", "inner").solve(f_0, cut, G)
    assert first.code == 0 and second.status == "rank changed" and second.ok and ref.ok
    assert second.E.shape[1] == ref.z.shape[0] == 3 < first.E.shape[1]
    assert np.abs(second.f - ref.f).max() < 1e-6 * np.abs(ref.f).max()
    third = step(f_0.ctypes.data, cut.ctypes.data, G.ctypes.data)  # the same rank again: optimal
    assert third.code == 0 and np.array_equal(third.f, second.f)


def test_an_infeasible_load_is_reported_infeasible(allegro):
    """The hand pulling (f_0 the reversed preload) with R_f cut to three columns: the forces three
    joints can add do not turn the pull into a push within the cones, in C (DAQP) as in Python."""
    from codegen.force_call import ForceStep

    g, pb, _, _, call = allegro
    out = call()
    R_f, G = out.map("f", "q_r"), np.asfortranarray(out.block("G"))
    cut = np.zeros_like(R_f, order="F")
    cut[:, [1, 5, 13]] = R_f[:, [1, 5, 13]]
    step = ForceStep(call.ev.lib, "allegro", call.ev.meta["forces"])
    pull = np.ascontiguousarray(-g.preload_forces())
    got = step(pull.ctypes.data, cut.ctypes.data, G.ctypes.data)
    ref = forces.ForceTracker(list(grasp_force_contacts(g)), "min_norm", "inner").solve(pull, cut, G)
    assert ref.status == got.status == "infeasible" and got.rank == 3
    assert got.f is None and np.isnan(got.margin)
    call.inputs["f_0"][:, 0] = pull  # with every joint, the same pull is undone by squeezing
    try:
        res = call()
        ref = forces.ForceTracker(list(grasp_force_contacts(g)), "min_norm", "inner").solve(
            pull, res.map("f", "q_r"), res.block("G"))
        assert res.forces.ok and ref.ok and np.abs(res.forces.f - ref.f).max() < 1e-6 * np.abs(ref.f).max()
    finally:
        _reset(call, pb)


def test_a_low_friction_turns_loads_infeasible_in_c_and_in_python(tmp_path):
    """With mu = 0.05 the fingertips hold the sphere nearly by their normal forces alone: a
    displaced posture's load (the preload no longer internal to its G) or a pull can defeat that;
    C and Python agree on which."""
    g = F.examples.allegro_sphere()
    pb, _, out, call = _generate(g, tmp_path / "low", "low", mu=0.05)
    assert all(c["mu"] == 0.05 for c in json.loads((out / "layout.json").read_text())["forces"]["contacts"])
    tracker = forces.ForceTracker(list(grasp_force_contacts(g, mu=0.05)), "min_norm", "inner")
    rng = np.random.default_rng(11)
    seen = []
    for k in range(40):
        if k:
            _jitter(call, g, pb, rng)
        f_0 = g.preload_forces() * (-1 if k % 2 else 1)
        call.inputs["f_0"][:, 0] = f_0
        res = call()
        ref = tracker.solve(f_0, res.map("f", "q_r"), res.block("G"))
        got = res.forces.status if res.forces.code != 6 else "optimal"
        assert got == ref.status, (k, got, ref.status)
        if ref.ok:
            assert np.abs(res.forces.f - ref.f).max() < 1e-6 * np.abs(ref.f).max()
        else:
            assert res.forces.f is None and np.isnan(res.forces.margin)
        seen.append(ref.status)
    assert {"optimal", "infeasible"} <= set(seen), seen


def test_the_folder_regenerates_byte_identical_and_lays_out_the_contacts(allegro, tmp_path):
    g, pb, cf, out, _ = allegro
    meta = codegen.read_manifest(out)
    assert meta["forces"]["G_b"] == "block_G" and meta["forces"]["R_f"] == "R_f" and meta["forces"]["n_w"] == 6
    assert meta["forces"]["rows"] == len(meta["forces"]["margins"]) == 4 * (1 + 4)
    again = codegen.generate(cf, kinematics=pb, outputs="f:q_r", structure=DIAGONAL, name="allegro", shape="sx",
                             out_dir=tmp_path / "again", forces="min_norm", cone="pyramid")
    for name in meta["files"]:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    layout = json.loads((out / "layout.json").read_text())
    assert "quaternion x y z w" in layout["conventions"]["pose"] and layout["units"]["force"] == "N"
    assert "hand on object, in the contact frames" in layout["conventions"]["f"]
    for item, ct, n in zip(layout["contacts"], g.contacts, g.inward_normals(), strict=True):
        assert item["frame"] == ct.chain and item["components"] == ["fx", "fy", "fz"]
        assert np.allclose(item["inward_normal"], n)
    bounds = layout["forces"]["contacts"]
    assert [b["label"] for b in bounds] == [c["label"] for c in layout["contacts"]]
    assert all(b["mu"] == GRASP_MU and b["f_min"] == GRASP_F_MIN and b["f_max"] is None for b in bounds)
    assert all(np.allclose(b["normal"], -n) for b, n in zip(bounds, g.inward_normals(), strict=True))
    assert layout["forces"]["equilibrium"] == "block_G"
    header = (out / "allegro_forces.h").read_text()
    assert "/* equilibrium: the output block_G, N_W x N_F */" in header
    assert "link_15.0_tip: normal (0.0, 0.0, -1.0), mu 0.5, f_min 0.1 N" in header
    assert "f[9..11] link_15.0_tip: frame link_15.0_tip, hard_finger, fx fy fz" in (out / "allegro.h").read_text()


def test_a_tampered_equilibrium_block_is_refused(allegro, tmp_path):
    import shutil

    out = allegro[3]
    copy = tmp_path / "tampered"
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("*.so", "*.o"))
    meta = json.loads((copy / ".fundamental-codegen.json").read_text())
    meta["forces"]["G_b"] = "R_f"  # the stage would read R_f's storage as G
    (copy / ".fundamental-codegen.json").write_text(json.dumps(meta))
    with pytest.raises(ParameterError, match=r"force stage disagrees with the header on \['G_b'\]"):
        codegen.load(copy)


@pytest.mark.parametrize("mu, match", [(float("nan"), "mu: expected a finite number"),
                                       (-0.5, r"mu: expected a number in \(0, 10\]"),
                                       (0.0, r"mu: expected a number in \(0, 10\]"),
                                       (1e6, r"mu: expected a number in \(0, 10\]"),
                                       ("0.5", "mu: expected a real number, got str"),
                                       (True, "mu: expected a real number, got bool")])
def test_a_bad_mu_is_refused_by_name_before_any_work(allegro, tmp_path, mu, match):
    _, pb, cf, _, _ = allegro
    with pytest.raises(ParameterError, match=match):
        codegen.generate(cf, kinematics=pb, out_dir=tmp_path / "x", forces="min_norm", mu=mu)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["nan", "-0.5", "0", "1e6", "inf", "abc", ""])
def test_a_bad_mu_flag_exits_2_with_one_line(tmp_path, capsys, value):
    argv = ["codegen", "grasp", "--robot", "allegro_right_hand", "--forces", "min_norm", f"--mu={value}",
            "--out", str(tmp_path / "c")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: argument --mu: ") and err.count("\n") == 1, err
    assert not (tmp_path / "c").exists()


def test_the_mu_flag_is_refused_where_it_means_nothing(tmp_path, capsys):
    for argv, match in ((["grasp", "--robot", "allegro_right_hand", "--mu", "0.5"], "--mu: options of the force stage"),
                        (["humanoid", "--robot", "talos", "--forces", "min_norm", "--mu", "0.5"],
                         "--mu: a grasp's friction coefficient")):
        assert main(["codegen", *argv, "--out", str(tmp_path / "y")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {match}") and err.count("\n") == 1, err
    assert not (tmp_path / "y").exists()


def test_grasp_force_options_are_refused_by_name(allegro, tmp_path):
    """A humanoid's contacts carry their own friction; a planar grasp, a frictionless contact and a
    soft finger without its torsion coefficient are refused, each by name, before any work."""
    from fundamental.robots.humanoid import Humanoid

    _, pb, cf, _, _ = allegro
    robot = Humanoid("talos")
    stance = robot.stance(robot.feet())
    talos_cf = F.canonical_form(F.models.humanoid("elastic", geometric=True, com=False))
    planar = F.examples.load("precision-grasp")
    cases = [
        (talos_cf, F.posture_blocks(stance), dict(mu=0.5), ParameterError, "mu: a humanoid's contacts carry their own"),
        (talos_cf, F.posture_blocks(stance), dict(f_min=1.0), ParameterError, "f_min: a humanoid's contacts"),
        (cf, pb, dict(torsion=0.01), ParameterError, "torsion: a soft finger's torsion coefficient; allegro-sphere has no"),
        (cf, pb, dict(f_min=-1.0), ParameterError, r"f_min: expected a number in \[0"),
        (F.canonical_form(planar.system()), F.posture_blocks(planar), {}, ModelError,
         "forces: precision-grasp is planar"),
    ]
    for system_cf, kinematics, kwargs, error, match in cases:
        with pytest.raises(error, match=match):
            codegen.generate(system_cf, kinematics=kinematics, out_dir=tmp_path / "x", forces="min_norm", **kwargs)
    with pytest.raises(ParameterError, match="mu: options of the force stage; give forces= too"):
        codegen.generate(cf, kinematics=pb, out_dir=tmp_path / "x", mu=0.5)
    assert not (tmp_path / "x").exists()


def _with_models(models) -> Grasp:
    g = F.examples.allegro_sphere()
    contacts = [GraspContact(c.chain, frame=c.frame, model=m, stiffness=1000.0) for c, m in zip(g.contacts, models,
                                                                                                 strict=True)]
    out = Grasp(None, contacts, object_position=g.object_position, joint_stiffness=1.0, name="mixed", hand=g.hand)
    out.object_shape = g.object_shape
    return out


def test_contact_models_soft_finger_taken_with_its_torsion_frictionless_refused():
    soft = _with_models(["soft_finger", "hard_finger", "hard_finger", "soft_finger"])
    with pytest.raises(ParameterError, match=r"torsion: the soft fingers \['link_3.0_tip', 'link_15.0_tip'\] need"):
        grasp_force_contacts(soft)
    contacts = grasp_force_contacts(soft, mu=0.8, torsion=0.005)
    assert [c.dim for c in contacts] == [4, 3, 3, 4] and contacts[0].torsion == 0.005 and contacts[1].torsion is None
    cons = forces.constraints(list(contacts), 14, "inner", 4)
    assert sum("torsion" in label for label in cons.labels) == 4
    f = np.zeros(14)
    f[[2, 6, 9, 12]] = 1.0  # every normal pushing 1 N
    f[3] = 0.004  # the first soft finger's moment about its normal, within 0.005 N m
    assert cons.margins(f).min() >= 0
    f[3] = 0.006
    assert cons.margins(f).min() < 0
    with pytest.raises(ModelError, match=r"mixed has link_7.0_tip \(frictionless\)"):
        grasp_force_contacts(_with_models(["hard_finger", "frictionless", "hard_finger", "hard_finger"]))
    with pytest.raises(ModelError, match=r"link_3.0_tip \(complete\)"):
        grasp_force_contacts(_with_models(["complete", "hard_finger", "hard_finger", "hard_finger"]))


def test_a_synergy_grasp_reads_r_f_of_the_synergy_references():
    """With synergies the canonical form's reference is sigma_r: the stage reads M[f, sigma_r]."""
    from codegen import forces as stage

    g = F.examples.allegro_sphere(synergies="two")
    cf = F.canonical_form(g.system())
    assert "sigma_r" in cf.inputs
    chosen = stage.options("min_norm", "pyramid", 4, F.posture_blocks(g), tuple(cf.inputs))
    assert (chosen["equilibrium"], chosen["command"]) == ("G", "sigma_r")
    assert stage.needs("named", (), chosen["equilibrium"], chosen["command"]) == ("named", ("G",))
    assert stage.needs("f:q_r", ("J",), "G", "sigma_r") == (["f:q_r", "f:sigma_r"], ("J", "G"))


@pytest.mark.slow
def test_the_issue_command_builds_and_passes_make_check(tmp_path):
    out = tmp_path / "c"
    assert main(["codegen", "grasp", "--robot", "allegro_right_hand", "--contacts", ",".join(ALLEGRO_TIPS),
                 "--forces", "margin", "--cone", "exact", "--mu", "0.6", "--f-max", "10", "--out", str(out)]) == 0
    done = subprocess.run(["make", "-C", str(out), "check", "bench"], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "allegro_sphere_step (posture to forces):" in done.stdout and "us per call" in done.stdout
    assert "PASS: 0 failure(s)" in done.stdout.split("test_allegro_sphere_forces")[-1]
    g = F.examples.allegro_sphere()
    pb = F.posture_blocks(g)
    ev = codegen.load(out)
    res = ev.prepare(pb.evaluator_params([i.name for i in ev.inputs]))()
    ref = forces.ForceTracker(list(grasp_force_contacts(g, mu=0.6, f_max=10.0)), "margin", "exact").solve(
        g.preload_forces(), res.map("f", "q_r"), res.block("G"))
    assert res.forces.ok and ref.ok and abs(res.forces.margin - ref.margin) < 1e-6 * np.abs(ref.f).max()
    assert all(c["mu"] == 0.6 for c in json.loads((out / "layout.json").read_text())["forces"]["contacts"])


@pytest.mark.slow
def test_a_synergy_grasp_generates_and_matches_the_tracker(tmp_path):
    """The Allegro hand with two synergies: R_f = M[f, sigma_r] (two columns), E of two columns."""
    g = F.examples.allegro_sphere(synergies="two")
    pb, cf = F.posture_blocks(g), F.canonical_form(g.system())
    out = codegen.generate(cf, kinematics=pb, structure={**DIAGONAL, "K_sigma": "diagonal"}, name="synergies",
                           out_dir=tmp_path / "s", forces="min_norm")
    assert codegen.read_manifest(out)["forces"]["n_q"] == 2
    call = codegen.load(out).prepare(pb.evaluator_params([i.name for i in codegen.load(out).inputs]))
    res = call()
    ref = forces.ForceTracker(list(grasp_force_contacts(g)), "min_norm", "inner").solve(
        g.preload_forces(), res.map("f", "sigma_r"), res.block("G"))
    assert res.forces.ok and ref.ok and res.forces.E.shape == (12, 2)
    assert np.abs(res.forces.f - ref.f).max() < 1e-6 * np.abs(ref.f).max()
    done = subprocess.run(["make", "-C", str(out), "check"], capture_output=True, text=True)
    assert done.returncode == 0 and "PASS: 0 failure(s)" in done.stdout.split("test_synergies_forces")[-1]
