"""The example pipeline: numbers, capabilities, and files only where asked."""

import numpy as np
import pytest

from fundamental import examples
from fundamental.cli import main
from fundamental.studies.grasp_report import analyse, rank, run_example


def test_precision_grasp_capabilities_against_independent_ranks():
    """Fully actuated: every squeeze of ker G is controllable and the object moves in all
    3 planar directions; two synergies keep the squeeze and lose two object motions."""
    full = analyse(examples.load("precision-grasp")).capabilities()
    syn = analyse(examples.load("precision-grasp", synergies=examples.TWO_SYNERGIES)).capabilities()
    g = examples.load("precision-grasp")
    p = g.parameters()
    assert full["internal forces (dim ker G)"] == 4 - np.linalg.matrix_rank(p["G"]) == 1
    assert full["controllable internal forces (rank R_f)"] == 1
    assert full["controllable object displacements (rank R_u)"] == 3
    assert syn["controllable internal forces (rank R_f)"] == 1
    assert syn["controllable object displacements (rank R_u)"] == 1
    assert syn["inputs"] == 2


def test_report_files_only_where_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = run_example("precision-grasp")
    assert "What the actuation keeps and loses" in text and list(tmp_path.iterdir()) == []
    out = tmp_path / "report"
    run_example("precision-grasp", out)
    names = sorted(p.name for p in out.iterdir())
    assert names == ["precision-grasp-fully-actuated.png", "precision-grasp-two-synergies.png", "report.md"]
    assert (out / names[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![fully actuated](precision-grasp-fully-actuated.png)" in (out / "report.md").read_text()


def test_cli_example(capsys, tmp_path):
    assert main(["example", "precision-grasp"]) == 0
    out = capsys.readouterr().out
    assert "worst relative error" in out and "controllable internal forces (rank R_f)" in out


def test_rank_is_scale_aware():
    a = np.diag([1e6, 1.0, 1e-12])
    assert rank(a) == 2 and rank(1e-20 * a) == 2


def test_symbolic_precision_grasp_agrees_with_the_screw_model():
    """G and J written from the geometry with SymPy symbols, at L = R = 1, theta = pi/3 and
    k = 10, equal what the screw machinery computes; and the explicit grasp compliance from
    the canonical form equals the numeric one."""
    import sympy as sp

    import fundamental as F

    system, params, s = examples.precision_grasp_symbolic()
    values = {s["L"]: 1, s["R"]: 1, s["theta"]: sp.pi / 3, s["k_c"]: 10, s["k_q"]: 10}
    numeric = examples.load("precision-grasp", preload=None).parameters()
    for key in ("G", "J", "K_c", "K_q"):
        assert np.allclose(np.array(params[key].subs(values), dtype=float), numeric[key]), key
    cf = F.canonical_form(system)
    form = cf.explicit(params, simplify=False, pairs=[("u", "w_e")])
    C_g = np.array(form.named("grasp_compliance").subs(values).evalf(), dtype=float)
    assert np.allclose(C_g, cf.evaluate(numeric).named("grasp_compliance"))
    assert form.named("grasp_compliance").free_symbols <= {s["L"], s["R"], s["theta"], s["k_c"], s["k_q"]}


def test_power_grasp_geometry_and_pipeline():
    """Contacts on inner phalanges and fingertips; the preload is a pure squeeze (G f = 0);
    the contact normals point into the square; the canonical form matches the dense solve."""
    from oracles import assert_blocks_close

    import fundamental as F

    g = examples.load("power-grasp")
    assert sorted(ct.link for ct in g.contacts) == [0, 0, 1, 1]
    p = g.parameters()
    assert np.allclose(p["G"] @ g.preload_forces(), 0)
    centre = np.array(g.object_position)
    for ct in g.contacts:  # the frame's y axis (planar normal) points towards the centre
        normal = np.array([-np.sin(ct.frame), np.cos(ct.frame)])
        assert normal @ (centre - np.array(ct.position)) > 0
    sys = g.system()
    num, ref = F.canonical_form(sys).evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], 1e-9)
    caps = analyse(g).capabilities()
    assert caps["internal forces (dim ker G)"] == 8 - np.linalg.matrix_rank(p["G"]) == 5
    R_f = num.named("controllable_internal_forces")
    assert caps["controllable internal forces (rank R_f)"] == np.linalg.matrix_rank(R_f, tol=1e-9 * np.abs(R_f).max())


def test_allegro_sphere_pipeline():
    """Four fingertip contacts of the real Allegro URDF: a pure internal preload, inward
    normals, the canonical form against the dense solve, and what two synergies keep."""
    from oracles import assert_blocks_close

    import fundamental as F

    pytest.importorskip("pinocchio")
    g = examples.load("allegro-sphere")
    p = g.parameters()
    assert p["G"].shape == (6, 12) and p["J"].shape == (12, 16)
    assert np.allclose(p["G"] @ g.preload_forces(), 0, atol=1e-12)
    centre = np.array(g.object_position)
    for ct in g.contacts:
        assert ct.frame[:, 2] @ (centre - g.hand.position(ct)) > 0  # z axis = inward normal
    for synergies in (None, "two"):
        g = examples.load("allegro-sphere", synergies=synergies)
        p, sys = g.parameters(), g.system()
        num, ref = F.canonical_form(sys).evaluate(p), F.numeric_canonical_form(sys, p)
        assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], 1e-8)
    caps = analyse(examples.load("allegro-sphere", synergies="two")).capabilities()
    assert caps["controllable internal forces (rank R_f)"] == 2 and caps["inputs"] == 2


def test_allegro_report_has_3d_figures(tmp_path):
    pytest.importorskip("pinocchio")
    run_example("allegro-sphere", tmp_path)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["allegro-sphere-fully-actuated.png", "allegro-sphere-two-synergies.png"]
    assert all((tmp_path / n).stat().st_size > 10_000 for n in pngs)


def test_examples_refuse_unknown_names_and_keywords():
    """An unknown example or keyword is refused with the known ones, not a TypeError."""
    import fundamental as F

    for name in ("grip", None, 3):
        with pytest.raises(F.ModelError, match=r"unknown example .*; examples are \['allegro-sphere'"):
            examples.load(name)
    with pytest.raises(F.ParameterError, match=r"^keyword of example precision-grasp: unknown 'k_x'.*'k_c'"):
        examples.load("precision-grasp", k_x=1.0)
    with pytest.raises(F.ParameterError, match=r"^keyword of example paradigmatic-hand: unknown 'synergy'"):
        examples.load("paradigmatic-hand", synergy=2)
    for name, value in (("L", True), ("L", -1.0), ("R", "1"), ("theta", float("nan")), ("theta", 1e308)):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            examples.load("precision-grasp", **{name: value})
    g = examples.load("precision-grasp")
    for kw, name in ((dict(gain=-1.0), "gain"), (dict(lower=True), "lower"), (dict(upper="2"), "upper"),
                     (dict(lower=2.0, upper=1.0), "lower, upper")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            examples.with_variable_stiffness(g, **kw)


def test_reports_refuse_unknown_examples_and_unsafe_folders(tmp_path):
    """An unknown example is refused before any analysis; a report folder that is a symbolic link
    or a file is refused by the one writer's folder check, not written through."""
    import fundamental as F
    from fundamental.studies.grasp_report import symbolic_example

    for name in ("grip", None, 3):
        with pytest.raises(F.ModelError, match=r"unknown example"):
            run_example(name)
    (tmp_path / "file").write_text("x")
    (tmp_path / "link").symlink_to(tmp_path / "elsewhere")
    for target, pattern in ((tmp_path / "file", "is a file"), (tmp_path / "link", "symbolic link")):
        with pytest.raises(F.FundamentalError, match=rf"^out_dir .*{pattern}"):
            run_example("precision-grasp", target)
    assert not (tmp_path / "elsewhere").exists()
    for value in ("grasp", None):
        with pytest.raises(F.ParameterError, match=r"^grasp: expected a Grasp"):
            analyse(value)
    with pytest.raises(F.ParameterError, match=r"^label\b"):
        analyse(examples.load("precision-grasp"), label=3)
    with pytest.raises(F.ParameterError, match=r"^progress\b"):
        symbolic_example("precision-grasp", progress="yes")


def test_the_manifold_example_is_refused_by_name():
    """An unknown example was a KeyError; flags and the load frame are checked."""
    import fundamental as F
    from fundamental.studies.manifold_report import grasp_for

    for kw, error, pattern in ((dict(name="grip"), F.ModelError, "^unknown example 'grip'"),
                               (dict(name=None), F.ModelError, "^unknown example"),
                               (dict(synergies=1), F.ParameterError, "^synergies"),
                               (dict(vsa="yes"), F.ParameterError, "^vsa"),
                               (dict(load="sky"), F.ParameterError, r"^load: unknown 'sky'")):
        with pytest.raises(error, match=pattern):
            grasp_for(**({"name": "precision-grasp"} | kw))
    assert grasp_for("precision-grasp", load="world").load == "world"


def test_summary_and_coincide_refuse_what_is_not_theirs():
    import fundamental as F
    from fundamental.analysis.coincidence import coincide
    from fundamental.studies.grasp_report import summary

    for value in ([], None, ["analysis"]):
        with pytest.raises(F.ParameterError, match=r"^analyses\b"):
            summary(value)
    for args, name in (((None, None), "grasp_cf"), ((F.canonical_form(F.models.humanoid()), "cf"), "humanoid_cf")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            coincide(*args)
