"""Figures a reviewer accepts (docs/gallery.md). Every figure the toolkit writes goes through
``figures.save``, which hands it, laid out, to ``figures._review`` just before writing it: here
that hook runs the review of tests/figure_review.py on every figure of every figure-writing
command of the gallery (docs/gallery.py) and of every figure function, and the review itself
is shown to fail figures made with each fault it names. The contact frames' labels are checked
against normals computed here from the examples' own geometry, the integer bars against the
counts of the data.
"""

from __future__ import annotations

import importlib.util
import inspect
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from figure_review import has_unit, review

from fundamental import figures
from fundamental.errors import FundamentalError

ROOT = Path(__file__).resolve().parent.parent


def _gallery():
    spec = importlib.util.spec_from_file_location("fundamental_docs_gallery", ROOT / "docs" / "gallery.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GALLERY = _gallery()
#: gallery commands left to the slow tier, with the reason (their figure functions are reviewed
#: in the default tier on their own inputs: test_every_figure_function_passes_the_review)
SLOW = {
    "humanoid push --out DIR": "loads TALOS and solves the push over six frictions, two sets, two cone models",
    "humanoid slope --out DIR": "loads TALOS and solves the slope grid (36 friction pairs)",
    "humanoid controllability --out DIR": "loads TALOS and its contact sets' canonical forms",
    "sweep talos-push --grid mu=0.1:0.8:4 --scheduler serial --out DIR": "loads TALOS",
}
#: the public figure functions: each draws one figure and saves it
DRAWERS = sorted(n for n, f in vars(figures).items()
                 if inspect.isfunction(f) and f.__module__ == figures.__name__ and not n.startswith("_")
                 and n not in ("pyplot", "save"))


def _drawer() -> str | None:
    """The public figure function drawing the figure ``save`` has: the outermost on the stack."""
    frame, found = inspect.currentframe(), None
    while frame is not None:
        if frame.f_globals.get("__name__") == figures.__name__ and frame.f_code.co_name in DRAWERS:
            found = frame.f_code.co_name
        frame = frame.f_back
    return found


@pytest.fixture
def reviewed(monkeypatch):
    """Every figure ``save`` writes while the test runs: (path, the review's findings, the figure
    function that drew it, the figure)."""
    seen = []

    def hook(fig, path):
        seen.append((Path(path), review(fig), _drawer(), fig))
    monkeypatch.setattr(figures, "_review", hook)
    return seen


def _clean(reviewed):
    bad = {str(p): problems for p, problems, _, _ in reviewed if problems}
    assert not bad, "\n".join(f"{p}:\n  " + "\n  ".join(v) for p, v in bad.items())


# -- every figure the commands write -------------------------------------------------------------
@pytest.mark.parametrize("command", [pytest.param(c, marks=pytest.mark.slow) if c in SLOW else c
                                     for _, c in GALLERY.COMMANDS])
def test_every_figure_a_command_writes_passes_the_review(command, tmp_path, reviewed):
    made = GALLERY.run(command, tmp_path / "out")
    assert made, f"fundamental {command} wrote no figure"
    # the hook saw every figure written, and nothing else: no figure bypasses save()
    assert sorted(p.resolve() for p, *_ in reviewed) == sorted(p.resolve() for p in made)
    _clean(reviewed)


def test_the_gallery_runs_every_command_that_writes_figures():
    """Every example, every humanoid study and manifold action that writes a figure, the taxonomy
    and the designs, and every sweep problem (each of a sweep's three figures: a map, a curve, a
    distribution) are in the gallery, and so in the review above."""
    from fundamental.studies.examples import EXAMPLES
    from fundamental.sweeps import PROBLEMS

    commands = [c.split() for _, c in GALLERY.COMMANDS]
    assert {c[1] for c in commands if c[0] == "example"} == set(EXAMPLES)
    assert {c[1] for c in commands if c[0] == "humanoid"} == {"push", "slope", "controllability"}
    assert {c[2] for c in commands if c[0] == "manifold"} == {"path", "regulation", "plan"}
    assert {c[1] for c in commands if c[0] == "sweep"} == set(PROBLEMS)
    assert {c[0] for c in commands} >= {"taxonomy", "design", "grasp-plan"}
    shapes = [(c.count("--grid"), c.count("--random")) for c in commands if c[0] == "sweep"]
    assert sorted(shapes) == [(0, 1), (1, 0), (2, 0)]


# -- every figure function, on inputs of its own ---------------------------------------------------
def _analysis(name, **kwargs):
    from fundamental.studies import examples
    from fundamental.studies.grasp_report import analyse

    return analyse(examples.load(name, **kwargs), name)


def _spatial():
    from fundamental.studies import sample_hands

    q_ref = np.array([0.6, 0.5, 0.0, 0.6, 0.5, 0.0, 0.6, 0.5])  # tests/studies/test_sample_hands.py
    return sample_hands.fingertip_sphere_grasp(sample_hands.three_fingered_chains(q_ref), "spatial")


def _sweep_tables():
    """(table, design, metric, units, integer) for each kind of sweep figure."""
    import pandas as pd

    from fundamental.sweeps import Design

    rng = np.random.default_rng(3)
    push = Design("talos-push", grid={"contacts": ("feet", "soles"), "mu": (0.3, 0.6)})
    rows = [{"contacts": c, "mu": m, "push": 50 + 10 * m, "tipping": float(c == "feet"), "status": "ok"}
            for c in ("feet", "soles") for m in (0.3, 0.6)]
    units = {"contacts": None, "mu": "1", "crouch": "1", "push": "N", "tipping": "1"}
    curve = Design("talos-push", grid={"mu": (0.2, 0.4, 0.8)})
    curve_rows = [{"mu": m, "push": 40 + m, "tipping": 1.0, "status": "ok"} for m in (0.2, 0.4, 0.8)]
    tasks = Design("precision-tasks", random={"n_s": (0.6, 4.4)}, samples=40)
    dims = rng.integers(1, 5, 40).astype(float)
    allegro = Design("allegro-compliance", random={"k_q": (0.5, 2.0)}, samples=50)
    return [(pd.DataFrame(rows), push, "push", units, False),
            (pd.DataFrame(rows), push, "tipping", units, True),
            (pd.DataFrame(curve_rows), curve, "push", units, False),
            (pd.DataFrame({"n_s": rng.uniform(0.6, 4.4, 40), "dim_internal": dims, "status": ["ok"] * 40}), tasks,
             "dim_internal", {"n_s": "1", "dim_internal": "1"}, True),
            (pd.DataFrame({"k_q": rng.uniform(0.5, 2, 50), "compliance_max_eig": rng.lognormal(0, 1, 50),
                           "status": ["ok"] * 49 + ["error"]}), allegro, "compliance_max_eig",
             {"k_q": "N m/rad", "compliance_max_eig": "SI: m/N, 1/N and rad/(N m) by block"}, False)]


def _manifold_records():
    """A path with every kind of event, a regulation run that reaches an exact zero error with the
    object still to round-off, a planned path: at the precision grasp's reference."""
    from fundamental.manifold import EquilibriumEquations, Event, Path, PlannedPath, Regulation
    from fundamental.studies import examples

    eqs = EquilibriumEquations(examples.load("precision-grasp"))
    ref = eqs.reference()
    events = [Event("pull", 0.3, 0, 0.0), Event("slip", 0.5, 1, 0.0), Event("singular", 0.7, None, 0.0),
              Event("pull", 0.8, 1, 0.0)]
    path = Path([0.0, 0.5, 1.0], [ref] * 3, events, "complete")
    run = Regulation([ref] * 4, [0.3, 1e-4, 1e-9, 0.0], [0.0, 1e-310, 2e-22, 1e-18], "reached")
    planned = PlannedPath([ref] * 3, np.zeros(3), np.array([1.0, 0.5, 0.8]), "Exact solution", 0.0, 1e-9)
    return eqs, path, run, planned


def test_every_figure_function_passes_the_review(tmp_path, reviewed, monkeypatch):
    """Each figure function on small inputs of its own, the cases the commands above do not draw
    included (a hand figure with a box, spatial ellipsoids, every kind of manifold event, every
    kind of sweep figure); reviewed, not written (the commands above write theirs)."""
    from fundamental.analysis.manipulability import ellipsoids
    from fundamental.analysis.taxonomy import taxonomy
    from fundamental.robots.objects import Box
    from fundamental.studies import examples
    from fundamental.studies.grasp_report import analyse
    from fundamental.studies.locomanipulation import Controllability, Push

    monkeypatch.setattr(figures.files, "write", lambda path, data, what="": path)  # drawn and reviewed only
    out = iter(tmp_path / f"{k}.png" for k in range(100))
    figures.grasp_figure(_analysis("precision-grasp"), next(out))
    spatial = _spatial()
    figures.grasp_figure_3d(analyse(spatial, "three fingers"), next(out))
    figures.hand_figure(spatial, next(out))
    figures.hand_figure(spatial, next(out), obj=Box(size=(0.04, 0.04, 0.04), pose=np.eye(4)))
    g = examples.load("precision-grasp")
    figures.labyrinth(taxonomy(g.system(), g.parameters()), next(out))
    figures.ellipsoids({"fully actuated": ellipsoids(g.system(), g.parameters())}, next(out), planar=True)
    figures.ellipsoids({"three fingers": ellipsoids(spatial.system(), spatial.parameters())}, next(out), planar=False)
    pushes = [Push(mu, s, c, f * mu ** 0.3, "tipping" if mu > 0.2 else "slipping", None)
              for c in ("exact", "inner 4-facet") for s, f in (("rigid", 60), ("compliant", 45)) for mu in (0.1, 0.3, 0.8)]
    figures.push(pushes, ("exact", "inner"), next(out))
    mus = np.array([0.1, 0.3, 0.8])
    curves = {(c, rc): np.degrees(np.arctan(mus)) * (1 if rc else 0.5) for c in ("exact", "inner") for rc in (True, False)}
    figures.slope(mus, curves, np.add.outer(mus, mus) * 20, next(out))
    figures.slope(mus, curves, None, next(out))
    figures.controllability([Controllability("feet", 24, 18, 6, 8, 6, 9, 9),
                             Controllability("feet + knee", 27, 21, 6, 10, 8, 12, 13)], next(out))
    for table, design, metric, units, integer in _sweep_tables():
        figures.sweep(table, design, metric, next(out), units=units, integer=integer)
    eqs, path, run, planned = _manifold_records()
    figures.manifold_path(eqs, path, 0.5, next(out))
    figures.manifold_path(eqs, path, None, next(out))
    figures.manifold_regulation(eqs, run, next(out))
    figures.manifold_plan(eqs, planned, next(out))
    assert {d for _, _, d, _ in reviewed} == set(DRAWERS)  # a new figure function must be drawn here
    _clean(reviewed)


# -- contact frames, labelled as they are -----------------------------------------------------------
def _arrow_direction(patch, tail) -> np.ndarray:
    """A drawn arrow's direction: from its tail to its farthest vertex (the tip)."""
    v = patch.get_path().vertices
    tip = v[np.argmax(np.linalg.norm(v - tail, axis=1))]
    return (tip - tail) / np.linalg.norm(tip - tail)


def _frame_panel(reviewed):
    fig = reviewed[-1][3]
    ax = fig.axes[0]
    labels = {t.get_text() for legend in fig.legends for t in legend.get_texts()}
    return ax, labels


def _expected_normal(grasp, i) -> np.ndarray:
    """The contact normal from the example's geometry, computed here: a circle's radius through
    the contact; at a square's corner, the perpendicular of the phalanx the corner leans on
    (from its joint, at the reference q = 0, to the contact)."""
    ct = grasp.contacts[i]
    p = np.asarray(ct.position, dtype=float)[:2]
    shape, centre = grasp.object_shape, np.asarray(grasp.object_position, dtype=float)[:2]
    if shape[0] == "circle":
        return (centre - p) / np.linalg.norm(centre - p)
    chain = next(c for c in grasp.chains if c.name == ct.chain)
    d = p - np.asarray(chain.joints[ct.link].point, dtype=float)[:2]
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    return n if n @ (centre - p) > 0 else -n


@pytest.mark.parametrize("name, normal_axis", [("precision-grasp", "x_c"), ("power-grasp", "y_c"),
                                               ("gripper with belts", "y_c")])
def test_contact_frames_are_labelled_by_the_geometry(name, normal_axis, tmp_path, reviewed):
    """The precision grasp's frames are aligned with the palm: at its side contacts x_c is along
    the normal, y_c along the tangent (the defect: y was labelled the normal). The power grasp's
    y_c is the phalanx's normal at each corner; so is the gripper's, whose contacts are the power
    grasp's on belts that slide along the phalanges (its geometry: the power grasp's)."""
    from fundamental.studies import examples
    from fundamental.studies.grasp_report import analyse

    grasp = examples.load(name) if name != "gripper with belts" else examples.power_grasp()
    assert all(ct.link is not None for ct in grasp.contacts) and np.allclose(grasp.chains[0].q_ref, 0)
    drawn = _analysis(name) if name != "gripper with belts" else analyse(examples.active_surface_gripper("all"))
    assert [ct.position for ct in drawn.grasp.contacts] == [ct.position for ct in grasp.contacts]
    figures.grasp_figure(drawn, tmp_path / "g.png")
    ax, labels = _frame_panel(reviewed)
    tangent_axis = {"x_c": "y_c", "y_c": "x_c"}[normal_axis]
    assert f"contact frame {normal_axis}: along the contact normal" in labels
    assert f"contact frame {tangent_axis}: along the contact tangent" in labels
    arrows = {p.get_gid(): p for p in ax.patches if p.get_gid()}
    lines = {ln.get_gid(): ln for ln in ax.lines if ln.get_gid()}
    for i, ct in enumerate(grasp.contacts):
        p = np.asarray(ct.position, dtype=float)[:2]
        n = _expected_normal(grasp, i)
        assert abs(_arrow_direction(arrows[f"contact {i} {normal_axis}"], p) @ n) == pytest.approx(1, abs=1e-6)
        assert abs(_arrow_direction(arrows[f"contact {i} {tangent_axis}"], p) @ n) == pytest.approx(0, abs=1e-6)
        ends = np.asarray(lines[f"contact {i} normal"].get_xydata())  # the normal drawn: along n, through p
        assert abs((ends[1] - ends[0]) @ n) == pytest.approx(np.linalg.norm(ends[1] - ends[0]))
        assert np.allclose(ends.mean(axis=0), p)


def test_a_frame_axis_along_neither_is_named_by_its_axis_only(tmp_path, reviewed):
    """A contact frame turned by 0.3 rad at one contact: its axes are neither the normal nor the
    tangent there, so the legend names them x_c and y_c alone; the normal is still drawn."""
    from fundamental.studies import examples
    from fundamental.studies.grasp_report import analyse

    grasp = examples.load("precision-grasp")
    grasp.contacts[0].frame = 0.3
    grasp.__post_init__()
    figures.grasp_figure(analyse(grasp, "turned"), tmp_path / "g.png")
    ax, labels = _frame_panel(reviewed)
    assert {"contact frame x_c", "contact frame y_c"} <= labels
    assert not any("along the" in label for label in labels)
    assert {"contact 0 normal", "contact 1 normal"} <= {ln.get_gid() for ln in ax.lines}
    _clean(reviewed)


def test_a_spatial_frame_is_called_the_normal_where_the_sphere_says_so(tmp_path, reviewed):
    """The three-fingered grasp's frames have z along the inward radius (K.frame_with_z): the
    legend says so; turned away from it at one contact, it names z_c alone."""
    from fundamental.studies.grasp_report import analyse

    grasp = _spatial()
    centre = np.asarray(grasp.object_position, dtype=float)
    for ct in grasp.contacts:  # the premise, from the geometry: z_c along centre - p
        p = np.asarray(grasp.hand.position(ct), dtype=float)
        assert np.asarray(ct.frame)[:, 2] @ (centre - p) / np.linalg.norm(centre - p) == pytest.approx(1)
    figures.grasp_figure_3d(analyse(grasp, "as built"), tmp_path / "a.png")
    labels = {t.get_text() for legend in reviewed[-1][3].legends for t in legend.get_texts()}
    assert "contact frame z_c: along the contact normal" in labels
    grasp.contacts[0].frame = np.asarray(grasp.contacts[0].frame) @ np.array([[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]])
    grasp.__post_init__()
    figures.grasp_figure_3d(analyse(grasp, "turned"), tmp_path / "b.png")
    labels = {t.get_text() for legend in reviewed[-1][3].legends for t in legend.get_texts()}
    assert "contact frame z_c" in labels and not any("along the" in label for label in labels)


# -- what the figures draw, against the data ------------------------------------------------------------
def test_an_integer_metric_is_a_bar_per_value_with_its_count(tmp_path, reviewed):
    """The distribution of a task dimension: one bar per value, as high as the instances that
    have it (counted here), at the value itself; no histogram."""
    table, design, metric, units, _ = _sweep_tables()[3]
    figures.sweep(table, design, metric, tmp_path / "s.png", units=units, integer=True)
    ax = reviewed[-1][3].axes[0]
    bars = {round(p.get_x() + p.get_width() / 2, 9): p.get_height() for p in ax.patches}
    assert bars == {float(k): float(v) for k, v in Counter(table[metric]).items()}
    assert ax.get_xlabel() == "dim_internal (1)" and ax.get_ylabel() == "instances (1)"
    figures.sweep(table, design, metric, tmp_path / "h.png", units=units, integer=False)  # told it is not
    assert any("histogram" in p for p in reviewed[-1][1])  # ... the review sees it is


def test_the_sweep_colour_bar_and_axes_carry_the_problems_units(tmp_path, reviewed):
    table, design, metric, units, _ = _sweep_tables()[0]
    figures.sweep(table, design, metric, tmp_path / "s.png", units=units)
    fig = reviewed[-1][3]
    cbar = next(ax for ax in fig.axes if getattr(ax, "_colorbar", None) is not None)
    assert cbar.get_ylabel() == "push (N)"
    assert fig.axes[0].get_xlabel() == "contacts" and fig.axes[0].get_ylabel() == "mu (1)"
    figures.sweep(*_sweep_tables()[1][:3], tmp_path / "t.png", units=units, integer=True)
    cbar = next(ax for ax in reviewed[-1][3].axes if getattr(ax, "_colorbar", None) is not None)
    ticks = [t for t in cbar.get_yticks() if cbar.get_ylim()[0] <= t <= cbar.get_ylim()[1]]
    assert ticks == [0.0, 1.0]  # an integer metric: one colour per value, ticked at the values


def test_every_sweep_problem_gives_units_to_its_parameters_and_metrics():
    from fundamental.sweeps import PROBLEMS, problem

    for name in PROBLEMS:
        prob = problem(name)
        assert set(prob.units) == set(prob.metrics), name
        assert set(prob.integers) <= set(prob.metrics), name
        for par, spec in prob.parameters.items():
            assert (spec.unit is None) == bool(spec.choices), (name, par)  # names have no unit, numbers one
            assert spec.unit is None or has_unit(f"{par} ({spec.unit})"), (name, par)
        assert all(has_unit(f"{m} ({u})") for m, u in prob.units.items()), name
    assert "rank_R_f" in problem("allegro-compliance").integers and "tipping" in problem("talos-push").integers


def test_round_off_is_not_stretched_over_a_log_axis(tmp_path, reviewed):
    """The regulation's error reaches an exact zero: it is drawn at 1e-12 of the largest, marked
    round-off; the displacement, the object held still to 1e-18, is on a linear axis."""
    eqs, _, run, _ = _manifold_records()
    figures.manifold_regulation(eqs, run, tmp_path / "r.png")
    fig = reviewed[-1][3]
    error, moved = fig.axes[0], fig.axes[1]
    assert error.get_yscale() == "log" and moved.get_yscale() == "linear"
    shown = np.concatenate([ln.get_ydata() for ln in error.lines])
    assert shown.min() == pytest.approx(figures.ROUND_OFF * max(run.errors))
    assert any("round-off" in t for t in error.get_legend_handles_labels()[1])
    assert np.array_equal(moved.lines[0].get_ydata(), run.displacements)
    _clean(reviewed)


def test_the_forces_table_gives_each_value_its_unit(monkeypatch):
    """The value of margin is a force (N), of min_norm a squared norm of forces (N^2), of the
    barrier a sum of 1/(2 s^2) over margins s in N (N^-2): docs/theory/forces.md."""
    from types import SimpleNamespace

    from fundamental.studies import humanoid_report as hr

    def side_by_side(stance, objective, cone, facets):
        r = SimpleNamespace(value=2.0, margin=1.0, q_r=np.zeros(2), cone=cone, set="rigid", status="optimal",
                            solver="x")
        return {"rigid": r}
    monkeypatch.setattr(hr, "side_by_side", side_by_side)
    lines = hr.forces_report(None, cones=("exact",)).splitlines()
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    at = head.index("value")
    assert head[at + 1] == "unit of the value"
    units = {row.split("|")[1].strip(): row.split("|")[at + 2].strip() for row in lines[2:]}
    assert units == {"margin": "N", "min_norm": "N^2", "barrier": "N^-2"}


# -- the review fails what it names, on figures made to have it -----------------------------------------
def _figure(**kw):
    plt = figures.pyplot()
    return plt.subplots(layout="constrained", **kw)


def test_a_unit_is_a_known_unit_in_parentheses_at_the_end():
    for good in ("x (m)", "mu (1)", "push per hand (N)", "C_g (SI: m/N, 1/N and rad/(N m) by block)",
                 "x (length unit)", "m_z (force unit x length unit)", "k_q (N m/rad)"):
        assert has_unit(good), good
    for bad in ("x", "x (tangent)", "y (normal)", "(m) x", "relative error", "u_x", "step ()"):
        assert not has_unit(bad), bad


def test_the_review_fails_an_axis_without_label_or_unit():
    fig, ax = _figure()
    ax.plot([0, 1], [0, 1])
    ax.set(title="t", xlabel="x (m)")
    assert review(fig) == ["panel 0 ('t'): the y axis has no label"]
    ax.set_ylabel("height")
    assert review(fig) == ["panel 0 ('t'): the y axis 'height' has no unit"]
    ax.set_ylabel("height (m)")
    assert review(fig) == []
    im = ax.imshow(np.eye(2))
    cb = fig.colorbar(im, ax=ax, label="value")
    assert review(fig) == ["panel 1: the colour bar 'value' has no unit"]
    cb.set_label("value (N)")
    assert review(fig) == []


def test_the_review_fails_a_3d_axis_without_unit_and_allows_an_axis_of_names():
    plt = figures.pyplot()
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    ax.plot([0, 1], [0, 1], [0, 1])
    ax.set(title="t", xlabel="x (m)", ylabel="y (m)", zlabel="z")
    assert review(fig) == ["panel 0 ('t'): the z axis 'z' has no unit"]
    t = np.linspace(-1, 1, 50)
    ax.plot(t, -t, t, label="across")
    ax.set_zlabel("z (m)")
    ax.legend(loc="center")  # over the projected lines
    assert any(p.startswith("a legend (across) covers Line3D") for p in review(fig))
    fig, ax = _figure()
    ax.bar([0, 1], [1, 2])
    ax.set_xticks([0, 1], ["feet", "hands"])
    ax.set(title="t", xlabel="contact set", ylabel="dimension (1)")
    assert review(fig) == []


def test_the_review_fails_two_panels_with_one_title():
    fig, axes = _figure(ncols=2)
    for ax in axes:
        ax.plot([0, 1], [0, 1])
        ax.set(xlabel="x (m)", ylabel="y (m)", title="kinematic ellipse")
    assert review(fig) == ["panels 0 and 1: the same title 'kinematic ellipse'"]


def test_the_review_fails_a_legend_over_data_and_passes_it_beside():
    fig, ax = _figure()
    t = np.linspace(0, 1, 50)
    ax.plot(t, t, label="rising")
    ax.plot(t, 1 - t, label="falling")
    ax.set(xlabel="t (s)", ylabel="y (m)", title="t")
    ax.legend(loc="center")  # where the two lines cross
    assert any(p.startswith("a legend (rising, falling) covers Line2D") for p in review(fig))
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1))
    assert review(fig) == []


def test_the_review_fails_a_legend_over_a_filled_patch_or_a_marker():
    fig, ax = _figure()
    ax.add_patch(figures.pyplot().Rectangle((0, 0), 1, 1, color="tab:blue", label="block"))
    ax.set(xlim=(-0.1, 1.1), ylim=(-0.1, 1.1), xlabel="x (m)", ylabel="y (m)", title="t")
    ax.legend(loc="center")  # inside the block: no edge crosses it, the fill does
    assert any("covers Rectangle" in p for p in review(fig))
    fig, ax = _figure()
    ax.plot([0, 1, 0.5], [0, 1, 0.52], "o", ms=30, label="points")
    ax.set(xlim=(-0.2, 1.2), ylim=(-0.2, 1.2), xlabel="x (m)", ylabel="y (m)", title="t")
    ax.legend(loc="center")
    assert any("covers Line2D" in p for p in review(fig))


def test_the_review_fails_a_colour_without_legend_entry():
    fig, ax = _figure()
    ax.plot([0, 1], [0, 1], color="tab:blue", label="a")
    ax.plot([0, 1], [1, 0], color="tab:red")
    ax.axhline(0, color="0.5")  # the axis's zero: a reference, no entry needed
    ax.set(xlabel="x (m)", ylabel="y (m)", title="t")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1))
    found = review(fig)
    assert len(found) == 1 and "the colour (0.839, 0.153, 0.157)" in found[0]
    fig, ax = _figure()
    ax.pcolormesh(np.eye(3))
    ax.set(xlabel="x (m)", ylabel="y (m)", title="t")
    assert review(fig) == ["panel 0 ('t'): QuadMesh is colour-mapped, without a colour bar"]


def test_the_review_fails_a_log_axis_over_round_off():
    fig, ax = _figure()
    ax.semilogy([0, 1, 2], [1e-9, 1e-300, 1e-10])
    ax.set(xlabel="step (1)", ylabel="|u| (m)", title="t")
    assert review(fig) == ["panel 0 ('t'): a log y axis over round-off (1.0e-300 to 1.0e-09)"]
    fig, ax = _figure()
    figures._semilogy(ax, [0, 1, 2], [1.0, 1e-300, 0.0])  # the figures' own: round-off at the floor
    ax.set(xlabel="step (1)", ylabel="error (1)", title="t")
    figures._legend_beside(ax)
    assert review(fig) == []


def test_the_review_fails_an_integer_metric_as_a_histogram():
    fig, ax = _figure()
    ax.hist([1, 2, 2, 3, 4], bins=30)
    ax.set(xlabel="rank (1)", ylabel="instances (1)", title="t")
    assert review(fig) == ["panel 0 ('t'): integer values drawn as a histogram of 30 bins of width 0.1; draw a "
                           "bar per value"]
    fig, ax = _figure()
    ax.hist(np.random.default_rng(0).normal(0.37, 0.01, 50), bins=30)  # continuous values: a histogram
    ax.set(xlabel="compliance (m/N)", ylabel="instances (1)", title="t")
    assert review(fig) == []


def test_the_review_fails_a_legend_over_a_title():
    fig, axes = _figure(ncols=2)
    for ax, title in zip(axes, ("left", "right"), strict=True):
        ax.plot([0, 1], [0, 1], label=title)
        ax.set(xlabel="x (m)", ylabel="y (m)", title=title)
    fig.suptitle("a long title over both panels of the figure, right across")
    fig.legend(loc="upper center")  # where the title is
    assert any("covers the text 'a long title" in p for p in review(fig))


# -- hostile callers of the sweep figure's new arguments --------------------------------------------------
@pytest.mark.parametrize("units", ["N", {"push": 3}, {1: "N"}, ["push", "N"]])
def test_the_sweep_figure_refuses_units_that_are_not_a_dict_of_text(units, tmp_path):
    table, design, metric, _, _ = _sweep_tables()[2]
    with pytest.raises(FundamentalError, match="units"):
        figures.sweep(table, design, metric, tmp_path / "s.png", units=units)
    assert not (tmp_path / "s.png").exists()


def test_the_sweep_figure_refuses_an_integer_metric_with_a_fraction(tmp_path):
    """A bar per value would round 2.5 to a value the data do not have: refused, naming the flag."""
    table, design, metric, units, _ = _sweep_tables()[3]
    table.loc[0, metric] = 2.5
    with pytest.raises(FundamentalError, match=r"integer: the metric dim_internal .* 2\.5"):
        figures.sweep(table, design, metric, tmp_path / "s.png", units=units, integer=True)
    assert not (tmp_path / "s.png").exists()


def test_an_integer_metric_over_a_wide_range_is_drawn_quickly_and_reviewed(tmp_path, reviewed):
    """A count from 0 to 5000: no tick (no colour) per value, integer ticks; bars and map alike."""
    import time

    import pandas as pd

    from fundamental.sweeps import Design

    rng = np.random.default_rng(1)
    counts = rng.integers(0, 5001, 300).astype(float)
    random = Design("precision-tasks", random={"n_s": (0.6, 4.4)}, samples=300)
    grid = Design("talos-push", grid={"mu": (0.2, 0.5, 0.8), "crouch": (0.6, 1.0)})
    start = time.perf_counter()
    figures.sweep(pd.DataFrame({"n_s": 1.0, "dim_internal": counts, "status": "ok"}), random, "dim_internal",
                  tmp_path / "a.png", units={"n_s": "1", "dim_internal": "1"}, integer=True)
    figures.sweep(pd.DataFrame({"mu": [0.2, 0.5, 0.8] * 2, "crouch": [0.6] * 3 + [1.0] * 3, "tipping": counts[:6],
                                "status": "ok"}), grid, "tipping", tmp_path / "b.png",
                  units={"mu": "1", "crouch": "1", "tipping": "1"}, integer=True)
    assert time.perf_counter() - start < 20
    _clean(reviewed)


def test_an_infinite_or_missing_condition_number_is_left_out_of_the_log_axis(tmp_path, reviewed):
    """A singular FGM's condition is inf, a moved state's NaN: neither is drawn (nor taken for
    the largest value that sets the round-off floor)."""
    import dataclasses

    from fundamental.manifold import Path as Continuation

    eqs, path, _, _ = _manifold_records()
    ref = path.equilibria[0]
    states = [dataclasses.replace(ref, condition=c) for c in (50.0, np.inf, np.nan, 80.0)]
    figures.manifold_path(eqs, Continuation([0.0, 0.3, 0.6, 1.0], states, path.events, "complete"), None,
                          tmp_path / "p.png")
    ax = reviewed[-1][3].axes[2]
    shown = np.concatenate([ln.get_ydata() for ln in ax.lines if ln.get_transform().contains_branch(ax.transData)])
    assert sorted(shown[np.isfinite(shown)]) == [50.0, 80.0]
    _clean(reviewed)


# -- the gallery's hook ------------------------------------------------------------------------------------
def test_the_gallery_captions_every_figure_with_the_command_that_wrote_it(tmp_path, monkeypatch):
    """docs/gallery.py's builder-inited hook on two of its commands (a folder's, a file's): every
    figure written is on the page, captioned with its command; a second run into the same source
    folder is refused; a command that fails fails the build, naming it."""
    from types import SimpleNamespace

    two = (("Grasp examples", "example precision-grasp --out DIR"), ("Tasks", "taxonomy precision-grasp --plot FILE"))
    monkeypatch.setattr(GALLERY, "COMMANDS", two)
    GALLERY.draw(SimpleNamespace(srcdir=str(tmp_path)))
    written = sorted(p.relative_to(tmp_path).as_posix() for p in (tmp_path / "_gallery").rglob("*.png"))
    assert len(written) == 3  # the example's two variants and the labyrinth
    text = (tmp_path / "_gallery" / "figures.md").read_text()
    figures_on_page = [line.split(" ", 1)[1] for line in text.splitlines() if line.startswith("```{figure}")]
    assert figures_on_page == written
    assert text.count("`fundamental example precision-grasp --out DIR` writes `precision-grasp-") == 2
    assert "`fundamental taxonomy precision-grasp --plot FILE` writes FILE" in text
    assert text.index("## Grasp examples") < text.index("## Tasks")
    with pytest.raises(RuntimeError, match="exists"):
        GALLERY.draw(SimpleNamespace(srcdir=str(tmp_path)))
    monkeypatch.setattr(GALLERY, "COMMANDS", (("Broken", "example no-such-example --out DIR"),))
    with pytest.raises(RuntimeError, match="no-such-example"):
        GALLERY.draw(SimpleNamespace(srcdir=str(tmp_path / "other")))
