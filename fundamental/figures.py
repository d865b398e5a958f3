"""Every figure of the toolkit, drawn headless (matplotlib's Agg backend) into files the user
named: grasps (planar and spatial), the taxonomic labyrinth, manipulability ellipsoids, the
humanoid studies (push, slope, contact-force controllability), sweeps and the equilibrium
manifold.

Figure functions take the results they draw (duck-typed) and a path; ``save`` writes every one.
What each figure keeps, so that a reviewer can read it alone (tests/test_figures_review.py
checks every figure the commands write, in ``save``, before it is written):

* every axis names its quantity and its unit, "x (m)", a dimensionless one "(1)" (``ONE``);
  the planar thesis examples are in any consistent units: "length unit", "force unit";
* every colour has a legend entry, and legends sit beside the panels, never over data;
* no two panels share a title;
* a log axis spans only what lies above round-off (``ROUND_OFF``);
* a contact frame's axes are named x_c, y_c, z_c, and called the contact normal or tangent
  only where the geometry (the object's surface, or the finger's at a corner) says they are.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import checks, files
from .analysis.taxonomy import unique_patterns
from .checks import arguments
from .core.tolerance import numeric_rank
from .errors import ParameterError
from .robots import kinematics as K
from .robots.hands import frame_rotation


def pyplot():
    """matplotlib.pyplot on the Agg backend, imported on first use (a CLI run without figures
    does not pay for matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


#: the finest resolution a figure is written at: print quality is 300 to 600 dots per inch, and the
#: widest figure here (13 inches) stays well under matplotlib's 2^16 pixels a side
MAX_DPI = 2400

#: the unit of a dimensionless quantity, the same on every axis: "foot friction mu (1)"
ONE = "1"

#: a log axis shows what lies above this fraction of its largest value: below it is round-off (or
#: an exact zero), which a log axis would stretch over hundreds of decades and show as a jump
ROUND_OFF = 1e-12

#: the units of what a grasp figure draws. The planar grasps are the thesis examples, in any
#: consistent set of units (``studies.examples.UNITS``); the spatial ones are URDF hands and
#: SynGrasp's hand, in SI.
GRASP_UNITS = {True: {"length": "length unit", "force": "force unit", "moment": "force unit x length unit"},
               False: {"length": "m", "force": "N", "moment": "N m"}}

#: the unit of each command and stiffness input of the equilibrium manifold (joint and synergy
#: angles; the variable stiffness inputs p are factors)
INPUT_UNITS = {"q": "rad", "q_r": "rad", "sigma": "rad", "sigma_r": "rad", "p": ONE}


def _draws_to(param: str):
    """Check a figure function's file (its parameter ``param``) with ``checks.figure_format``
    before it draws: a suffix matplotlib cannot write is refused before the work, not by
    ``savefig`` after it."""
    import functools
    import inspect

    def wrap(fn):
        sig = inspect.signature(fn)

        @functools.wraps(fn)
        def checked(*args, **kwargs):
            checks.figure_format(sig.bind(*args, **kwargs).arguments[param], param)
            return fn(*args, **kwargs)
        return checked
    return wrap


def _review(fig, path) -> None:
    """Where ``save`` hands over every figure, laid out, just before it is written: nothing
    happens here. The figure review (tests/test_figures_review.py) listens at this one place,
    so that every figure the toolkit writes passes it."""


@arguments(paths=("path",), has={"fig": ("savefig", "tight_layout")}, counts={"dpi": (1, MAX_DPI)})
def save(fig, path, dpi: int = 120):
    """Lay out ``fig`` (a figure made with a layout engine keeps it; any other is laid out
    tight), write it to ``path`` and free it. The suffix of ``path`` chooses the format (none:
    PNG); one matplotlib cannot write is refused (``checks.figure_format``) and the figure is
    freed all the same."""
    try:
        fmt = checks.figure_format(path, "path")
        if getattr(fig, "get_layout_engine", lambda: None)() is None:
            fig.tight_layout()
        _review(fig, path)
        files.write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt), "figure")
    finally:
        pyplot().close(fig)


def _legend_beside(ax, **kw) -> None:
    """The legend of ``ax`` right of it, outside the data (the layout makes room for it)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, **kw)


def _figure_legend(fig, axes, below: bool = False) -> None:
    """One legend for panels that share their colours, right of them all or ``below`` them (clear
    of a figure's title; the constrained layout makes room), each label once."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    if entries:
        fig.legend(list(entries.values()), list(entries), fontsize=7, loc="outside lower center" if below
                   else "outside right upper", ncol=min(3, len(entries)) if below else 1)


def _semilogy(ax, x, y, **kw) -> None:
    """``y`` on a log axis over the decades that carry information: a value below ``ROUND_OFF``
    of the largest (round-off, or an exact zero) is drawn at that floor, as an open triangle
    labelled so, not hundreds of decades further down."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    finite = np.isfinite(y)  # NaN and inf are not drawn (a singular FGM's condition is inf)
    top = float(np.abs(y[finite]).max(initial=0.0))
    if not top > 0:  # nothing above zero: a log axis has nothing to show
        ax.plot(x, np.where(finite, y, np.nan), **kw)
        return
    floor = ROUND_OFF * top
    line, = ax.semilogy(x, np.where(finite, np.maximum(y, floor), np.nan), **kw)
    low = finite & (y < floor)
    if low.any():
        ax.semilogy(x[low], np.full(low.sum(), floor), "v", mfc="none", color=line.get_color(), ls="none",
                    label=f"below {ROUND_OFF:g} of the largest (round-off or zero), drawn there")


# -- grasps -------------------------------------------------------------------------------------
def _chain_points(grasp, chain) -> list:
    """Joint points of a planar chain at its reference configuration."""
    g = np.eye(4)
    points = []
    for joint, q in zip(chain.joints, chain.q_ref, strict=True):
        p = np.append(np.asarray(joint.point, dtype=float)[:2], [0.0, 1.0])
        points.append((g @ p)[:2])
        g = g @ K.exp_twist(joint.screw(True), q)
    return points


FORCE_COLORS = ("tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
FRAME_COLORS = ("tab:red", "tab:green", "teal")  # a contact frame's x_c, y_c, z_c (the fingers are blue)


def _squeeze_sign(grasp, basis, centre) -> np.ndarray:
    """Each basis direction's sign, chosen so that it squeezes (points towards the centre)."""
    totals = np.zeros(basis.shape[1])
    at = 0
    for ct, B in zip(grasp.contacts, grasp.B, strict=True):
        c = B.shape[1]
        R = frame_rotation(ct.frame, True, "contact frame")[:2, :2]
        inward = centre - np.asarray(ct.position, dtype=float)[:2]
        totals += [(R @ (B[[0, 1, 5], :] @ basis[at:at + c, k])[:2]) @ inward for k in range(basis.shape[1])]
        at += c
    return np.where(totals < 0, -1.0, 1.0)


def _unit(v) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return np.asarray(v, dtype=float) / n if n > 0 else None


def _phalanx_normal(grasp, ct, towards) -> np.ndarray | None:
    """The normal of the link a planar contact lies on (its segment at the reference), turned
    ``towards`` the object (for a belt, a chain of prismatic joints on a phalanx: the phalanx's);
    None for a link that is not a segment between revolute joints."""
    by_name = {c.name: c for c in grasp.chains}
    chain, link = by_name.get(ct.chain), ct.link
    if chain is not None and chain.parent is not None and all(j.kind == "prismatic" for j in chain.joints):
        chain, link = by_name.get(chain.parent[0]), chain.parent[1]
    if chain is None or link is None or any(j.kind != "revolute" for j in chain.joints):
        return None
    pts = _chain_points(grasp, chain) + [np.asarray(ct.position, dtype=float)[:2]]
    d = _unit(pts[link + 1] - pts[link]) if link + 1 < len(pts) else None
    if d is None:
        return None
    n = np.array([-d[1], d[0]])
    return n if n @ towards >= 0 else -n


def _planar_normal(grasp, ct, shape, centre) -> np.ndarray | None:
    """The contact normal at a planar contact, into the object, from the geometry alone (not
    from the contact frame): the object's surface normal where its outline is smooth (a circle,
    a side of a square); at a corner of a square, the finger's (the phalanx's normal, which must
    lie between the two sides' normals); None where the geometry does not say."""
    p = np.asarray(ct.position, dtype=float)[:2]
    if shape and shape[0] == "circle":
        return _unit(centre - p)
    if shape and shape[0] == "square":
        r = p - centre
        on = np.isclose(np.abs(r), shape[1], rtol=1e-9, atol=1e-12 * shape[1])
        inward = -np.sign(r) * on  # the inward normals of the sides the point is on
        if on.sum() == 1:
            return inward.astype(float)
        if on.sum() == 2:
            n = _phalanx_normal(grasp, ct, centre - p)
            return n if n is not None and np.all(n * inward >= -1e-9) else None
    return None


def _frame_axis_label(name: str, axes_and_normals) -> str:
    """A contact frame axis's legend entry: ``name``, and what it is where it is the same at
    every contact: along the contact normal (parallel to it) or along a tangent (orthogonal)."""
    cosines = [None if n is None else abs(float(a @ n)) for a, n in axes_and_normals]
    if cosines and all(c is not None and c > 1 - 1e-6 for c in cosines):
        return f"contact frame {name}: along the contact normal"
    if cosines and all(c is not None and c < 1e-6 for c in cosines):
        return f"contact frame {name}: along the contact tangent"
    return f"contact frame {name}"


def _object_2d(ax, shape, centre, plt, **kw) -> None:
    """The object's outline (a circle or a square) and its frame's origin."""
    if shape and shape[0] == "circle":
        ax.add_patch(plt.Circle(centre, shape[1], fill=False, color="0.4", lw=2, label="object", **kw))
    if shape and shape[0] == "square":
        h = shape[1]
        ax.add_patch(plt.Rectangle(centre - h, 2 * h, 2 * h, fill=False, color="0.4", lw=2, label="object", **kw))
    ax.plot(*centre, "k+", ms=10, label="object frame origin")


def _hand_2d(ax, grasp, **kw) -> None:
    """The planar fingers at the reference: links from joint to joint, up to the fingertip (a
    chain of prismatic joints only, a belt on a phalanx, is that phalanx: not drawn again)."""
    for chain in grasp.chains:
        if all(j.kind == "prismatic" for j in chain.joints):
            continue
        pts = _chain_points(grasp, chain)
        last = len(chain.joints) - 1
        on_last = {chain.name} | {c.name for c in grasp.chains if c.parent is not None and tuple(c.parent) ==
                                  (chain.name, last)}  # the fingertip, or a belt on it
        tips = [np.asarray(ct.position, dtype=float)[:2] for ct in grasp.contacts
                if ct.chain in on_last and (ct.chain != chain.name or ct.link == last)]
        xy = np.array(pts + tips[:1])
        ax.plot(xy[:, 0], xy[:, 1], "-o", color="tab:blue", label="links and joints", **kw)


def _grasp_scale(shape, points) -> float:
    """The length arrows are drawn to: the object's radius (or half side), else a quarter of
    the drawing."""
    if shape:
        return float(shape[1])
    return max(0.25 * float(np.ptp(np.asarray(points, dtype=float), axis=0).max()), 1e-9)


def _contact_frames_2d(ax, grasp, shape, centre, scale) -> None:
    """Each contact frame's x_c and y_c, labelled by what they are (``_frame_axis_label``), and
    the contact normal from the geometry as a dashed line through the contact."""
    rotations = [frame_rotation(ct.frame, True, "contact frame")[:2, :2] for ct in grasp.contacts]
    normals = [_planar_normal(grasp, ct, shape, centre) for ct in grasp.contacts]
    labels = [_frame_axis_label(f"{'xy'[a]}_c", [(R[:, a], n) for R, n in zip(rotations, normals, strict=True)])
              for a in (0, 1)]
    for i, (ct, R, n) in enumerate(zip(grasp.contacts, rotations, normals, strict=True)):
        p = np.asarray(ct.position, dtype=float)[:2]
        for a in (0, 1):
            ax.arrow(*p, *(0.45 * scale * R[:, a]), color=FRAME_COLORS[a], width=0.012 * scale,
                     head_width=0.09 * scale, length_includes_head=True, gid=f"contact {i} {'xy'[a]}_c",
                     label=labels[a] if i == 0 else None, zorder=4)  # over the links they may lie along
        if n is not None:
            ends = np.array([p - 0.7 * scale * n, p + 0.7 * scale * n])
            ax.plot(ends[:, 0], ends[:, 1], "--", color="k", lw=1, gid=f"contact {i} normal",
                    label="contact normal (from the surfaces)", zorder=3)


def _internal_force_2d(ax, grasp, direction, k) -> None:
    """One direction of the controllable internal forces: at each contact, the force of the
    hand on the object, all to one scale (the largest 0.8 of the object's radius)."""
    shape = getattr(grasp, "object_shape", None)
    at, arrows = 0, []
    for ct, B in zip(grasp.contacts, grasp.B, strict=True):
        c = B.shape[1]
        R = frame_rotation(ct.frame, True, "contact frame")[:2, :2]
        arrows.append((np.asarray(ct.position, dtype=float)[:2], R @ (B[[0, 1, 5], :] @ direction[at:at + c])[:2]))
        at += c
    longest = max(float(np.linalg.norm(w)) for _, w in arrows)
    scale = 0.8 * _grasp_scale(shape, [p for p, _ in arrows]) / max(longest, 1e-12)
    for i, (p, w) in enumerate(arrows):
        ax.arrow(*p, *(scale * w), color=FORCE_COLORS[k % len(FORCE_COLORS)], width=0.02 * scale * longest,
                 head_width=0.1 * scale * longest, length_includes_head=True, zorder=4,
                 label=f"internal force direction {k + 1}" if i == 0 else None)


@arguments(paths=("path",), has={"analysis": ("grasp", "numeric", "label")})
@_draws_to("path")
def grasp_figure(analysis, path):
    """Planar grasps: a panel of the links, the object and the contact frames (their axes named
    x_c, y_c and said to lie along the contact normal or tangent only where they do), then one
    panel per direction of a basis of the controllable internal forces."""
    plt = pyplot()

    grasp = analysis.grasp
    R_f = analysis.numeric.named("controllable_internal_forces")
    U, _, _ = np.linalg.svd(R_f)
    basis = U[:, : numeric_rank(R_f)]
    centre = np.asarray(grasp.object_position, dtype=float)[:2]
    basis = basis * _squeeze_sign(grasp, basis, centre)
    shape = getattr(grasp, "object_shape", None)
    panels = 1 + basis.shape[1]
    cols = min(panels, 3)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.9 * rows + 1.0), squeeze=False, layout="constrained")
    axes = list(axes.ravel())
    for ax in axes[panels:]:
        fig.delaxes(ax)
    axes = axes[:panels]
    scale = _grasp_scale(shape, [ct.position[:2] for ct in grasp.contacts] + [centre])
    unit = GRASP_UNITS[True]["length"]
    for k, ax in enumerate(axes):
        _object_2d(ax, shape, centre, plt)
        _hand_2d(ax, grasp, lw=4 if k == 0 else 2, ms=6 if k == 0 else 3, alpha=1.0 if k == 0 else 0.5)
        if k == 0:
            _contact_frames_2d(ax, grasp, shape, centre, scale)
            ax.set_title("links, object and contact frames", fontsize=9)
        else:
            _internal_force_2d(ax, grasp, basis[:, k - 1], k - 1)
            ax.set_title(f"internal force direction {k} of {basis.shape[1]}\n(hand on object; a unit vector of "
                         "range R_f)", fontsize=9)
        ax.set(xlabel=f"x ({unit})", ylabel=f"y ({unit})")
    _same_view(axes)
    _figure_legend(fig, axes, below=True)
    fig.suptitle(f"{grasp.name}, {analysis.label}: " + ("contact frames and the controllable internal forces"
                                                        if basis.shape[1] else "no controllable internal forces"))
    save(fig, path, dpi=120)


def _same_view(axes) -> None:
    """One view, equal scale, on every panel: all that any of them draws."""
    boxes = [ax.dataLim for ax in axes]
    x0, x1 = min(b.x0 for b in boxes), max(b.x1 for b in boxes)
    y0, y1 = min(b.y0 for b in boxes), max(b.y1 for b in boxes)
    pad = 0.05 * max(x1 - x0, y1 - y0, 1e-9)
    for ax in axes:
        ax.set(xlim=(x0 - pad, x1 + pad), ylim=(y0 - pad, y1 + pad))
        ax.set_aspect("equal", adjustable="box")


def _equal_3d(ax, points):
    """Equal scale on the three axes (a sphere looks round): one cube around the points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    centre, half = (pts.max(0) + pts.min(0)) / 2, max(float(np.ptp(pts, axis=0).max()) / 2, 1e-9)
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(centre[2] - half, centre[2] + half))
    ax.set_box_aspect((1, 1, 1))


def _spatial_normal(shape, centre, p) -> np.ndarray | None:
    """The contact normal into a sphere (radial, from the geometry); None for another object."""
    return _unit(centre - p) if shape and shape[0] == "sphere" else None


def _xyz_labels(ax, unit: str) -> None:
    ax.set(xlabel=f"x ({unit})", ylabel=f"y ({unit})", zlabel=f"z ({unit})")


@arguments(paths=("path",), has={"analysis": ("grasp", "numeric", "label")})
@_draws_to("path")
def grasp_figure_3d(analysis, path):
    """Spatial grasps: the fingers' joints up to each contact, the object, each contact frame's
    z_c axis (said to lie along the contact normal where the sphere's geometry says so) and a
    basis of controllable internal forces (the first three directions)."""
    plt = pyplot()

    grasp = analysis.grasp
    fig = plt.figure(figsize=(8.5, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    R_f = analysis.numeric.named("controllable_internal_forces")
    U, _, _ = np.linalg.svd(R_f)
    basis = U[:, : min(numeric_rank(R_f), 3)]
    centre = np.asarray(grasp.object_position, dtype=float)
    shape = getattr(grasp, "object_shape", None)
    scale = shape[1] if shape else 0.05
    drawn = [centre - scale, centre + scale]
    if shape and shape[0] == "sphere":
        a, b = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
        ax.plot_wireframe(centre[0] + scale * np.cos(a) * np.sin(b), centre[1] + scale * np.sin(a) * np.sin(b),
                          centre[2] + scale * np.cos(b), color="0.7", lw=0.5, label="object")
    points = [np.asarray(grasp.hand.position(ct), dtype=float) for ct in grasp.contacts]
    frames = [frame_rotation(ct.frame, False, "contact frame") for ct in grasp.contacts]
    z_label = _frame_axis_label("z_c", [(R[:, 2], _spatial_normal(shape, centre, p))
                                        for R, p in zip(frames, points, strict=True)])
    at = 0
    for i, (ct, B, p, R) in enumerate(zip(grasp.contacts, grasp.B, points, frames, strict=True)):
        if hasattr(grasp.hand, "chain_points"):
            pts = grasp.hand.chain_points(ct)
            drawn.append(pts)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="tab:blue", lw=3, ms=3,
                    label="finger joints" if i == 0 else None)
        ax.quiver(*p, *(0.5 * scale * R[:, 2]), color=FRAME_COLORS[2],
                  label=z_label if i == 0 else None)
        c = B.shape[1]
        for k in range(basis.shape[1]):
            f = R @ (B @ basis[at:at + c, k])[:3]
            ax.quiver(*p, *(scale * f / max(np.abs(basis[:, k]).max(), 1e-12)), color=FORCE_COLORS[k],
                      label=f"internal force direction {k + 1}" if i == 0 else None)
        at += c
    _xyz_labels(ax, GRASP_UNITS[False]["length"])
    ax.set_title(f"{grasp.name}, {analysis.label}:\ncontrollable internal forces (first three directions, "
                 "hand on object)", fontsize=10)
    _equal_3d(ax, np.vstack([np.reshape(d, (-1, 3)) for d in drawn]))
    _figure_legend(fig, [ax])
    save(fig, path, dpi=120)


# -- the taxonomy -------------------------------------------------------------------------------
@arguments(paths=("path",), has={"tax": ("levels", "feasible")})
@_draws_to("path")
def labyrinth(tax, path):
    """The labyrinth: one row of nodes per level (each level's own pattern), edges between
    patterns that extend one another."""
    plt = pyplot()

    levels = list(tax.levels)
    own = {}  # node id -> (depth, label)
    for depth, level in enumerate(levels):
        names = tax.levels[level]
        for p in unique_patterns(tax.feasible[level], names):
            own[(depth, tuple(p[v] for v in names))] = "\n".join(f"{v}{'≠0' if p[v] else '=0'}" for v in names)
    pos, per_depth = {}, {}
    for (depth, bits) in sorted(own):
        per_depth.setdefault(depth, []).append(bits)
    for depth, items in per_depth.items():
        for i, bits in enumerate(items):
            pos[depth, bits] = ((i + 1) / (len(items) + 1), -depth)
    fig, ax = plt.subplots(figsize=(max(8, 1.6 * max(len(v) for v in per_depth.values())), 2.2 * len(levels)))
    drawn = set()
    for depth in range(1, len(levels)):
        for p in tax.feasible[levels[depth]]:
            a = (depth - 1, tuple(p[v] for v in tax.levels[levels[depth - 1]]))
            b = (depth, tuple(p[v] for v in tax.levels[levels[depth]]))
            if (a, b) not in drawn and a in pos and b in pos:
                drawn.add((a, b))
                ax.plot(*zip(pos[a], pos[b], strict=True), color="0.7", lw=0.8, zorder=1)
    for node, (x, y) in pos.items():
        ax.text(x, y, own[node], ha="center", va="center", fontsize=7,
                bbox=dict(boxstyle="round", fc="white", ec="tab:blue"), zorder=2)
    for depth, level in enumerate(levels):
        ax.text(-0.02, -depth, level, ha="right", va="center", fontsize=10, weight="bold")
    ax.set_xlim(-0.15, 1.05)
    ax.set_ylim(-len(levels) + 0.5, 0.5)
    ax.set_title("the taxonomic labyrinth: feasible patterns of nullity per level (edges: one extends the other)")
    ax.axis("off")
    save(fig, path, dpi=110)


# -- manipulability -----------------------------------------------------------------------------
def _ellipsoid_names(planar: bool) -> dict:
    """Each coordinate of an ellipsoid's space, by kind and row: its name and unit."""
    u = GRASP_UNITS[planar]
    if planar:
        return {"kinematic": {0: ("u_x", u["length"]), 1: ("u_y", u["length"]), 2: ("alpha", "rad")},
                "force": {0: ("f_x", u["force"]), 1: ("f_y", u["force"]), 2: ("m_z", u["moment"])}}
    return {"kinematic": {**{i: (f"u_{a}", u["length"]) for i, a in enumerate("xyz")},
                          **{3 + i: (f"phi_{a}", "rad") for i, a in enumerate("xyz")}},
            "force": {**{i: (f"f_{a}", u["force"]) for i, a in enumerate("xyz")},
                      **{3 + i: (f"m_{a}", u["moment"]) for i, a in enumerate("xyz")}}}


def _named(names: dict, i: int) -> str:
    return f"{names[i][0]} ({names[i][1]})"


ELLIPSOIDS_TITLE = "manipulability: the images of the inputs' unit ball, one colour per design"


def _ellipsoids_3d(ellipsoids_by_design: dict, path):
    """Spatial grasps: 3-D projections of each 6-D ellipsoid on the translations and on the
    rotations (the images of the unit sphere under the projected maps)."""
    plt = pyplot()

    a, b = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    sphere = np.stack([np.cos(a) * np.sin(b), np.sin(a) * np.sin(b), np.cos(b)])
    names = _ellipsoid_names(False)
    fig = plt.figure(figsize=(10, 10), layout="constrained")
    axes = []
    for row, kind in enumerate(("kinematic", "force")):
        for col, (rows, title) in enumerate((([0, 1, 2], "translations" if kind == "kinematic" else "forces"),
                                            ([3, 4, 5], "rotations" if kind == "kinematic" else "moments"))):
            ax = fig.add_subplot(2, 2, 2 * row + col + 1, projection="3d")
            axes.append(ax)
            for k, (name, ells) in enumerate(ellipsoids_by_design.items()):
                U, s, _ = np.linalg.svd(ells[kind].map[rows, :], full_matrices=False)
                shape = np.diag(np.concatenate([s, np.zeros(3 - len(s))])[:3])
                basis = np.hstack([U, np.zeros((3, 3 - U.shape[1]))])[:, :3]
                pts = np.einsum("ij,jkl->ikl", basis @ shape, sphere)
                ax.plot_wireframe(pts[0], pts[1], pts[2], color=f"C{k}", lw=0.4, label=name)
            ax.set(xlabel=_named(names[kind], rows[0]), ylabel=_named(names[kind], rows[1]),
                   zlabel=_named(names[kind], rows[2]), title=f"{kind} ellipsoid: {title}")
            _equal_3d(ax, list(itertools.product(ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())))
    _figure_legend(fig, axes, below=True)
    fig.suptitle(ELLIPSOIDS_TITLE)
    save(fig, path, dpi=110)


@arguments(paths=("path",))
@_draws_to("path")
def ellipsoids(ellipsoids_by_design: dict, path, planar: bool):
    """Side-by-side ellipses, one colour per design: planar grasps as 2-D ellipses (the
    (u_x, u_y) and (u_x, alpha) projections), spatial ones as 3-D ellipsoid projections."""
    if not planar:
        return _ellipsoids_3d(ellipsoids_by_design, path)
    plt = pyplot()

    planes = [(0, 1), (0, 2)]
    names = _ellipsoid_names(True)
    kinds = ("kinematic", "force")
    fig, axes = plt.subplots(len(kinds), len(planes), figsize=(4.5 * len(planes), 4 * len(kinds) + 0.8),
                             layout="constrained")
    t = np.linspace(0, 2 * np.pi, 200)
    circle = np.vstack([np.cos(t), np.sin(t)])
    for row, kind in enumerate(kinds):
        for col, (i, j) in enumerate(planes):
            ax = axes[row, col]
            for k, (name, ells) in enumerate(ellipsoids_by_design.items()):
                a = ells[kind].map[[i, j], :]
                # the projection of {A x : |x| <= 1} onto two coordinates is {a x}: its boundary
                U, s, _ = np.linalg.svd(a, full_matrices=False)
                pts = U @ np.diag(s) @ circle[: len(s)] if len(s) == 2 else np.outer(U[:, 0], s[0] * np.cos(t))
                ax.plot(pts[0], pts[1], color=f"C{k}", label=name)
            ax.set(xlabel=_named(names[kind], i), ylabel=_named(names[kind], j),
                   title=f"{kind} ellipse in ({names[kind][i][0]}, {names[kind][j][0]})")
            ax.set_aspect("equal", adjustable="datalim")
    _figure_legend(fig, axes.ravel(), below=True)
    fig.suptitle(ELLIPSOIDS_TITLE)
    save(fig, path, dpi=110)


# -- humanoids ---------------------------------------------------------------------------------
def _rows(rows, name: str, fields: tuple):
    """A study's rows: a list of records with those fields."""
    if isinstance(rows, (str, bytes)) or not isinstance(rows, (list, tuple)) or not all(
            all(hasattr(r, f) for f in fields) for r in rows):
        raise ParameterError(f"{name}: expected a list of records with {', '.join(fields)}, got {type(rows).__name__} "
                             f"{rows!r:.60}")


@arguments(paths=("path",))
@_draws_to("path")
def push(rows, cones, path):
    """The largest push per hand over foot friction, per set and cone model."""
    _rows(rows, "rows (studies.locomanipulation.push)", ("mu", "set", "cone", "force", "binding"))
    if isinstance(cones, (str, bytes)) or not isinstance(cones, (list, tuple)) or not all(
            isinstance(c, str) for c in cones):
        raise ParameterError(f"cones: expected a list of cone models, got {type(cones).__name__} {cones!r:.60}")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    combos = [(c, s) for c in cones for s in ("rigid", "compliant")]
    for (cone, which), style in zip(combos, itertools.cycle(["-", "--", ":", "-."])):
        pts = [r for r in rows if r.cone.startswith(cone) and r.set == which and r.force is not None]
        ax.plot([r.mu for r in pts], [r.force for r in pts], style, label=f"{which}, {pts[0].cone if pts else cone}")
        for r in pts:
            ax.plot(r.mu, r.force, "s" if r.binding == "tipping" else "o", color=ax.lines[-1].get_color())
    for marker, what in (("s", "square: tipping binds"), ("o", "circle: slipping binds")):
        ax.plot([], [], marker, color="0.3", ls="none", label=what)
    ax.set(xlabel=f"foot friction mu ({ONE})", ylabel="push per hand (N)",
           title="the largest push per hand over the foot friction")
    _legend_beside(ax)
    save(fig, path)


@arguments(paths=("path",))
@_draws_to("path")
def slope(mus, curves, table, path):
    """The steepest slope over friction, and over left/right friction when ``table`` is given."""
    mus = checks.real_array(mus, "mus", ndim=1)
    if not len(mus):
        raise ParameterError("mus: expected at least one friction coefficient, got none")
    if not isinstance(curves, dict):
        raise ParameterError(f"curves: expected a dict (cone, re-centred) -> slopes, got {type(curves).__name__}")
    curves = {k: checks.real_array(v, f"curves[{k!r}] (one slope per mu of mus)", shape=mus.shape) for k, v in curves.items()}
    if table is not None:
        table = checks.real_array(table, "table (one slope per left and right mu of mus)", shape=(len(mus), len(mus)))
    plt = pyplot()
    fig, axes = plt.subplots(1, 2 if table is not None else 1, figsize=(13 if table is not None else 8, 4.2),
                             layout="constrained")
    ax = axes[0] if table is not None else axes
    ax.plot(mus, np.degrees(np.arctan(mus)), "k:", label="atan(mu)")
    for (cone, rc), v in curves.items():
        ax.plot(mus, v, "-o" if rc else "--x", label=f"{cone}{', CoM re-centred' if rc else ''}")
    ax.set(xlabel=f"foot friction mu ({ONE})", ylabel="steepest slope (deg)",
           title="standing on a slope: the steepest one over the foot friction")
    _legend_beside(ax)
    if table is not None:
        im = axes[1].imshow(table, origin="lower", extent=(0, len(mus), 0, len(mus)), cmap="viridis")
        axes[1].set_xticks(np.arange(len(mus)) + 0.5, [f"{m:g}" for m in mus])
        axes[1].set_yticks(np.arange(len(mus)) + 0.5, [f"{m:g}" for m in mus])
        axes[1].set(xlabel=f"right foot mu ({ONE})", ylabel=f"left foot mu ({ONE})",
                    title="the steepest slope, the two feet's friction apart")
        fig.colorbar(im, ax=axes[1], label="steepest slope (deg)")
    save(fig, path)


@arguments(paths=("path",))
@_draws_to("path")
def controllability(rows, path):
    """Per contact set: the internal forces (n_c - 6), the steerable ones (R_f's part in ker G_b)
    and every direction the joints move the forces in (rank R_f, geometric terms included)."""
    _rows(rows, "rows (studies.locomanipulation.controllability)", ("case", "internal", "rank_internal",
                                                                     "rank_geometric"))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(11, 4.2), layout="constrained")
    x = np.arange(len(rows))
    ax.bar(x - 0.27, [r.internal for r in rows], 0.27, label="n_c - 6 = dim ker G_b (internal forces)")
    ax.bar(x, [r.rank_internal for r in rows], 0.27, label="steerable internal forces (R_f on ker G_b)")
    ax.bar(x + 0.27, [r.rank_geometric for r in rows], 0.27, label="rank R_f (all force changes, geometric terms)")
    ax.set_xticks(x, [r.case for r in rows], rotation=20, ha="right", fontsize=8)
    ax.set(xlabel="contact set", ylabel=f"dimension ({ONE})",
           title="contact-force controllability from the joint references q_r")
    _legend_beside(ax)
    save(fig, path)


# -- sweeps ------------------------------------------------------------------------------------
def _column_units(units) -> dict:
    """A sweep figure's units: column name -> its unit (text), or None for a named axis."""
    if units is None:
        return {}
    if not isinstance(units, dict) or not all(isinstance(k, str) and (v is None or isinstance(v, str))
                                              for k, v in units.items()):
        raise ParameterError(f"units: expected a dict of column name -> unit text (or None), got "
                             f"{type(units).__name__} {units!r:.60}")
    return units


@arguments(paths=("path",), has={"table": ("columns",)})
@_draws_to("path")
def sweep(table, design, metric: str, path, units: dict | None = None, integer: bool = False):
    """The main metric of a sweep: a heat map over two grid axes, a curve over one, else its
    distribution: a bar per value for an ``integer`` metric (a rank, a dimension, a flag), a
    histogram otherwise. ``units``: each column's unit (the parameters' and the metric's; None
    for an axis of names, such as contact sets); a column without one is labelled by its name
    alone (``sweeps.runner`` gives every one)."""
    checks.choice(metric, "metric", [c for c in table.columns if c != "status"])
    units = _column_units(units)
    integer = checks.flag(integer, "integer")
    ok = table[table["status"] == "ok"]
    if integer:
        _integers(ok[metric], metric)

    def label(column):
        return f"{column} ({units[column]})" if units.get(column) else column
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    axes = list(design.grid)
    if len(axes) == 2 and not design.random:
        _sweep_map(fig, ax, ok, design, axes, metric, label(metric), integer)
        ax.set(xlabel=label(axes[0]), ylabel=label(axes[1]))
    elif len(axes) == 1 and not design.random:
        ax.plot(ok[axes[0]], ok[metric], "-o")
        ax.set(xlabel=label(axes[0]), ylabel=label(metric))
        if integer:
            _integer_ticks(ax.yaxis, np.unique(ok[metric].dropna().to_numpy(float)))
    elif integer:  # one bar per value: a histogram's bins would split the integers' scale in fractions
        values, counts = np.unique(ok[metric].dropna().to_numpy(float), return_counts=True)
        ax.bar(values, counts, width=0.6, color="tab:blue")
        _integer_ticks(ax.xaxis, values)
        ax.set(xlabel=label(metric), ylabel=f"instances ({ONE})")
    else:
        ax.hist(ok[metric].dropna(), bins=30, color="tab:blue")
        ax.set(xlabel=label(metric), ylabel=f"instances ({ONE})")
    failed = int((table["status"] != "ok").sum())
    ax.set_title(f"{design.problem}: {metric} over {len(table)} instances" + (f" ({failed} failed)" if failed else ""))
    save(fig, path)


#: an integer metric over at most this many values gets a tick (a colour, on a map) per value
MAX_INTEGER_TICKS = 20


def _integers(values, metric: str) -> None:
    """Refuse a metric said to be ``integer`` whose values are not whole numbers: a bar per
    value would round them (before any drawing)."""
    v = values.dropna().to_numpy(float)
    odd = v[np.isfinite(v) & (v != np.round(v))]
    if odd.size or not np.all(np.isfinite(v)):
        shown = odd[0] if odd.size else v[~np.isfinite(v)][0]
        raise ParameterError(f"integer: the metric {metric} is drawn as integers, but takes the value {shown:g}")


def _integer_ticks(axis, values) -> None:
    """Ticks at an integer quantity's values, or (more than ``MAX_INTEGER_TICKS``) at integers."""
    from matplotlib.ticker import MaxNLocator

    if len(values) <= MAX_INTEGER_TICKS:
        axis.set_ticks(values)
    else:
        axis.set_major_locator(MaxNLocator(integer=True))


def _sweep_map(fig, ax, ok, design, axes, metric, metric_label, integer):
    """A metric over two grid axes as a heat map (an integer one in one colour per value)."""
    x, y = (sorted(set(design.grid[a])) for a in axes)
    grid = np.full((len(y), len(x)), np.nan)
    col = {v: i for i, v in enumerate(x)}  # one look-up per row: list.index would be quadratic
    row = {v: i for i, v in enumerate(y)}
    grid[[row[v] for v in ok[axes[1]]], [col[v] for v in ok[axes[0]]]] = ok[metric].to_numpy(float)
    # a named axis (a contact set) is drawn at positions 0, 1, ... with its names as ticks
    at = [v if all(isinstance(t, float) for t in v) else list(range(len(v))) for v in (x, y)]
    norm, ticks = None, None
    finite = grid[np.isfinite(grid)]
    if integer and finite.size and finite.max() - finite.min() < MAX_INTEGER_TICKS:  # a colour per value
        from matplotlib.colors import BoundaryNorm
        lo, hi = int(finite.min()), int(finite.max())
        norm, ticks = BoundaryNorm(np.arange(lo - 0.5, hi + 1.5), 256), list(range(lo, hi + 1))
    elif integer:
        from matplotlib.ticker import MaxNLocator
        ticks = MaxNLocator(integer=True)
    im = ax.pcolormesh(at[0], at[1], grid, shading="nearest", cmap="viridis", norm=norm)
    for values, positions, set_ticks in ((x, at[0], ax.set_xticks), (y, at[1], ax.set_yticks)):
        if positions is not values:
            set_ticks(positions, values)
    fig.colorbar(im, ax=ax, label=metric_label, ticks=ticks)


# -- the equilibrium manifold ----------------------------------------------------------------------
EVENT_COLORS = {"singular": "k", "pull": "tab:red", "slip": "tab:orange"}


def _event_lines(ax, events):
    """Each event as a dashed vertical line, one legend entry per kind."""
    seen = set()
    for e in events:
        ax.axvline(e.t, color=EVENT_COLORS[e.kind], ls="--", lw=1,
                   label=None if e.kind in seen else f"event: {e.kind}")
        seen.add(e.kind)


def _pose_unit(eqs) -> str:
    """The object displacement's units: its lengths', and its angles' (radians)."""
    return f"{GRASP_UNITS[eqs.planar]['length']}; {'angle' if eqs.planar else 'rx, ry, rz'}: rad"


def _pose_label(eqs) -> str:
    return f"u ({_pose_unit(eqs)})"


def _pose_names(eqs) -> list:
    return ["x", "y", "angle"] if eqs.planar else ["x", "y", "z", "rx", "ry", "rz"]


@arguments(paths=("out",), has={"path": ("t", "equilibria", "events", "status")})  # path: the continuation's record
@_draws_to("out")
def manifold_path(eqs, path, friction, out):
    """A continuation path: object displacement, normal forces (and friction margins), the FGM's
    condition, against the path parameter; events as dashed lines (red pull, orange slip); no
    friction margins with ``friction`` None."""
    if friction is not None:
        friction = checks.positive(friction, "friction", high=checks.MAX_MAGNITUDE)
    plt = pyplot()
    t = np.array(path.t)
    u = np.array([eqs.displacement(e) for e in path.equilibria])
    fn = np.array([eqs.normal_forces(e.forces) for e in path.equilibria])
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2), layout="constrained")
    for k, n in enumerate(_pose_names(eqs)):
        axes[0].plot(t, u[:, k], "-o", ms=3, label=f"u {n}")
    for i in range(fn.shape[1]):  # one dash per contact: a symmetric grasp's equal forces stay apart
        axes[1].plot(t, fn[:, i], ("-", "--", "-.")[i % 3], marker="o", ms=3, label=f"normal force, contact {i}")
        if friction is not None:
            m = np.array([eqs.friction_margins(e.forces, friction)[i] for e in path.equilibria])
            axes[1].plot(t, m, ":", label=f"friction margin, contact {i}")
    axes[1].axhline(0, color="0.5", lw=0.8)
    _semilogy(axes[2], t, [e.condition for e in path.equilibria], marker="o", ms=3)
    force = GRASP_UNITS[eqs.planar]["force"]
    for ax, title, ylabel in zip(axes, ("object displacement (from the reference)", "contact forces",
                                        "condition number of the FGM"),
                                 (_pose_label(eqs), f"force ({force})", f"condition number ({ONE})"), strict=True):
        _event_lines(ax, path.events)
        ax.set(xlabel=f"path parameter t ({ONE})", ylabel=ylabel, title=title)
        _legend_beside(ax)
    fig.suptitle(f"{eqs.grasp.name}: continuation ({path.status})")
    save(fig, out)


def _inputs_label(names) -> str:
    """The controls' axis: their variation, in their units (``INPUT_UNITS``)."""
    units = sorted({INPUT_UNITS.get(n, ONE) for n in names}) or [ONE]
    if len(units) == 1:
        return f"control variation ({units[0]})"
    return "control variation (" + "; ".join(f"{n}: {INPUT_UNITS.get(n, ONE)}" for n in names) + ")"


@arguments(paths=("out",), has={"run": ("errors", "displacements", "equilibria", "status")})
@_draws_to("out")
def manifold_regulation(eqs, run, out):
    """A compliance regulation run: relative error and the largest du per step, the stiffness inputs.

    The error falls by decades: a log axis, over what lies above round-off. The displacement is
    the object held still, at the solver's round-off: a linear axis, where it shows its true size
    in the length unit (a log axis would stretch an exact zero and 1e-9 into 300 decades)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2), layout="constrained")
    steps = np.arange(len(run.errors))
    _semilogy(axes[0], steps, run.errors, marker="o", ms=3)
    axes[0].set(xlabel=f"step ({ONE})", ylabel=f"relative error of C_g ({ONE})", title="compliance error")
    axes[1].plot(steps, run.displacements, "-o", ms=3)
    axes[1].set(xlabel=f"step ({ONE})", ylabel=f"largest entry of |u - u_start| ({_pose_unit(eqs)})",
                title="object displacement from the start")
    names = [n for n, _ in eqs.inputs if n != "w_e"]
    for j, name in enumerate(names):
        values = np.array([e.inputs[name] for e in run.equilibria])
        for k in range(values.shape[1]):
            if values.shape[1] <= 4:
                axes[2].plot(steps, values[:, k], lw=1, label=f"{name}[{k}]")
            else:  # too many to tell apart: one colour per input, one entry
                axes[2].plot(steps, values[:, k], lw=1, color=f"C{j}",
                             label=f"{name} (all {values.shape[1]} entries)" if k == 0 else None)
    axes[2].set(xlabel=f"step ({ONE})", ylabel=_inputs_label(names), title="controls (variations from the reference)")
    for ax in axes:
        _legend_beside(ax, ncol=2 if len(ax.get_legend_handles_labels()[0]) > 8 else 1)
    fig.suptitle(f"{eqs.grasp.name}: compliance regulation ({run.status})")
    save(fig, out)


@arguments(paths=("out",), has={"planned": ("equilibria", "margins", "status")})
@_draws_to("out")
def manifold_plan(eqs, planned, out):
    """A planned motion: the hand and object at a few states (planar grasps), the object pose and
    the smallest margin along the path."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2 if not eqs.planar else 3, figsize=(16 if eqs.planar else 11, 4.2),
                             layout="constrained")
    u = np.array([eqs.displacement(e) for e in planned.equilibria])
    s = np.linspace(0, 1, len(u))
    for k, n in enumerate(_pose_names(eqs)):
        axes[-2].plot(s, u[:, k], label=f"u {n}")
    axes[-2].set(xlabel=f"path fraction ({ONE})", ylabel=_pose_label(eqs),
                 title="object pose (body twist from the reference)")
    axes[-1].plot(s, planned.margins)
    axes[-1].axhline(0, color="0.5", lw=0.8)
    force = GRASP_UNITS[eqs.planar]["force"]
    axes[-1].set(xlabel=f"path fraction ({ONE})", ylabel=f"smallest margin ({force}; at a limit: rad, or {ONE} for p)",
                 title="smallest margin (friction, limits)")
    if eqs.planar:
        _planar_snapshots(axes[0], eqs, planned.equilibria, plt)
    for ax in axes:
        _legend_beside(ax)
    fig.suptitle(f"{eqs.grasp.name}: a motion through equilibria (OMPL, {planned.status})")
    save(fig, out)


def _planar_snapshots(ax, eqs, equilibria, plt):
    """The fingers and the object at the start, the middle and the end of a path."""
    grasp = eqs.grasp
    shape = getattr(grasp, "object_shape", None)
    picks = [equilibria[0], equilibria[len(equilibria) // 2], equilibria[-1]]
    for step, (eq, alpha) in enumerate(zip(picks, (0.3, 0.6, 1.0), strict=True)):
        hand = grasp.hand.at(eq.q)
        last = step == len(picks) - 1  # one legend entry per colour: the solid, final state's
        for chain in hand.chains:
            pts = _chain_points(grasp, chain)
            tip = next((K.pose(np.eye(3), np.r_[ct.position[:2], 0.0]) for ct in grasp.contacts
                        if ct.chain == chain.name and ct.link == len(chain.joints) - 1), None)
            if tip is not None:
                ct = next(c for c in grasp.contacts if c.chain == chain.name and c.link == len(chain.joints) - 1)
                g = hand.link_pose(ct, eq.q) @ K.inverse(grasp.hand.link_pose(ct, grasp.q_ref)) @ tip
                pts = pts + [g[:2, 3]]
            xy = np.array(pts)
            ax.plot(xy[:, 0], xy[:, 1], "-o", color="tab:blue", alpha=alpha, lw=3, ms=4,
                    label="fingers (faint to solid: start, middle, end)" if last and chain is hand.chains[0] else None)
        c = eq.pose[:2, 3]
        if shape and shape[0] == "circle":
            ax.add_patch(plt.Circle(c, shape[1], fill=False, color="0.3", alpha=alpha, lw=1.5,
                                    label="object" if last else None))
        tip = c + 0.5 * eq.pose[:2, 0]
        ax.plot([c[0], tip[0]], [c[1], tip[1]], color="tab:red", alpha=alpha,
                label="the object's x axis" if last else None)
    ax.set_aspect("equal")
    length = GRASP_UNITS[True]["length"]
    ax.set(xlabel=f"x ({length})", ylabel=f"y ({length})", title="hand and object at the start, middle and end")


# -- hands, objects and forces in 3-D --------------------------------------------------------------
def _object_wireframe(ax, obj, shape, centre):
    """A primitive object (``robots.objects``) or the grasp's ``object_shape`` as a wireframe."""
    kind = type(obj).__name__ if obj is not None else (shape[0].capitalize() if shape else None)
    pose = obj.pose if obj is not None else K.pose(None, centre)
    a, b = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
    if kind == "Sphere":
        r = obj.radius if obj is not None else shape[1]
        local = np.stack([r * np.cos(a) * np.sin(b), r * np.sin(a) * np.sin(b), r * np.cos(b)])
    elif kind == "Cylinder":
        t, z = np.mgrid[0:2 * np.pi:24j, -0.5:0.5:6j]
        local = np.stack([obj.radius * np.cos(t), obj.radius * np.sin(t), obj.height * z])
    elif kind == "Box":
        corners = np.array([[x, y, z] for x in (-.5, .5) for y in (-.5, .5) for z in (-.5, .5)]) * obj.size
        world = corners @ pose[:3, :3].T + pose[:3, 3]
        for i, j in [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6), (5, 7), (6, 7)]:
            ax.plot(*world[[i, j]].T, color="0.6", lw=1, label="object" if (i, j) == (0, 1) else None)
        return world
    else:
        return np.zeros((0, 3))
    world = np.einsum("ij,jkl->ikl", pose[:3, :3], local) + pose[:3, 3][:, None, None]
    ax.plot_wireframe(world[0], world[1], world[2], color="0.7", lw=0.5, label="object")
    return world.reshape(3, -1).T


def _finger_points(grasp) -> list:
    """Each finger's link points at the grasp's reference posture (palm frame)."""
    chains = getattr(grasp.hand, "chains", None)
    if chains is not None and all(c.points is not None for c in chains):
        out = []
        for c in chains:
            g, pts = np.eye(4), []
            for joint, qk, p in zip(c.joints, c.q_ref, c.points[:-1], strict=True):
                pts.append((g @ np.append(p, 1.0))[:3])
                g = g @ K.exp_twist(joint.screw(grasp.planar), qk)
            pts.append((g @ np.append(c.points[-1], 1.0))[:3])
            out.append(np.array(pts))
        return out
    if hasattr(grasp.hand, "chain_points"):
        return [grasp.hand.chain_points(ct) for ct in grasp.contacts]
    return []


@arguments(paths=("path",))
@_draws_to("path")
def hand_figure(grasp, path, obj=None, forces=None, title=None):
    """A spatial grasp in 3-D, equal aspect: the fingers' links, the object (a primitive of
    ``robots.objects`` or the grasp's sphere), the contact points and the contact forces (``forces``,
    hand on object in the contact frames; default the preload), labelled."""
    plt = pyplot()
    fig = plt.figure(figsize=(8.5, 6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    centre = np.asarray(grasp.object_position, dtype=float)
    drawn = [centre[None]]
    drawn.append(_object_wireframe(ax, obj, getattr(grasp, "object_shape", None), centre))
    for i, pts in enumerate(_finger_points(grasp)):
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="tab:blue", lw=3, ms=3,
                label="fingers (links, joints)" if i == 0 else None)
        drawn.append(pts)
    f = grasp.preload_forces() if forces is None else np.asarray(forces, dtype=float)
    frames = grasp._object_contact_frames()
    size = max(float(np.ptp(np.vstack(drawn), axis=0).max()), 1e-3)
    scale = 0.3 * size / max(float(np.abs(f).max()), 1e-12)
    at = 0
    for i, (B, g) in enumerate(zip(grasp.B, frames, strict=True)):
        p, c = g[:3, 3], B.shape[1]
        ax.scatter(*p, color="tab:red", s=25, label="contacts" if i == 0 else None)
        w = g[:3, :3] @ (B @ f[at:at + c])[:3]
        ax.quiver(*p, *(scale * w), color="tab:purple", label="contact forces (hand on object)" if i == 0 else None)
        at += c
    _xyz_labels(ax, GRASP_UNITS[False]["length"])
    ax.set_title(title or f"{grasp.name}: contact forces of the hand on the object")
    _equal_3d(ax, np.vstack(drawn))
    _figure_legend(fig, [ax])
    save(fig, path, dpi=120)
