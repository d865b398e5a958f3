"""Every figure of the toolkit, drawn headless (matplotlib's Agg backend) into files the user
named: grasps (planar and spatial), the taxonomic labyrinth, manipulability ellipsoids, and the
humanoid studies (push, slope, contact-force controllability).

Figure functions take the results they draw (duck-typed) and a path; ``save`` writes every one.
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


@arguments(paths=("path",), has={"fig": ("savefig", "tight_layout")}, counts={"dpi": (1, MAX_DPI)})
def save(fig, path, dpi: int = 120):
    """Lay out ``fig``, write it to ``path`` and free it. The suffix of ``path`` chooses the
    format (none: PNG); one matplotlib cannot write is refused (``checks.figure_format``) and
    the figure is freed all the same."""
    try:
        fmt = checks.figure_format(path, "path")
        fig.tight_layout()
        files.write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt), "figure")
    finally:
        pyplot().close(fig)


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


@arguments(paths=("path",), has={"analysis": ("grasp", "numeric", "label")})
@_draws_to("path")
def grasp_figure(analysis, path):
    """Planar grasps: links, object, contact frames, a basis of controllable internal forces."""
    plt = pyplot()

    grasp = analysis.grasp
    fig, ax = plt.subplots(figsize=(6, 5))
    R_f = analysis.numeric.named("controllable_internal_forces")
    U, s, _ = np.linalg.svd(R_f)
    basis = U[:, : numeric_rank(R_f)]
    centre = np.asarray(grasp.object_position, dtype=float)[:2]
    basis = basis * _squeeze_sign(grasp, basis, centre)
    shape = getattr(grasp, "object_shape", None)
    if shape and shape[0] == "circle":
        ax.add_patch(plt.Circle(centre, shape[1], fill=False, color="0.4", lw=2))
    if shape and shape[0] == "square":
        h = shape[1]
        ax.add_patch(plt.Rectangle(centre - h, 2 * h, 2 * h, fill=False, color="0.4", lw=2))
    ax.plot(*centre, "k+", ms=10)
    for chain in grasp.chains:
        pts = _chain_points(grasp, chain)
        tips = [np.asarray(ct.position, dtype=float)[:2] for ct in grasp.contacts
                if ct.chain == chain.name and ct.link == len(chain.joints) - 1]
        xy = np.array(pts + tips[:1])
        ax.plot(xy[:, 0], xy[:, 1], "-o", color="tab:blue", lw=4, ms=6,
                label="links and joints" if chain is grasp.chains[0] else None)
    at = 0
    for ct, B in zip(grasp.contacts, grasp.B, strict=True):
        p = np.asarray(ct.position, dtype=float)[:2]
        R = frame_rotation(ct.frame, True, "contact frame")[:2, :2]
        for axis, color, what in ((0, "tab:red", "x (tangent)"), (1, "tab:green", "y (normal)")):
            ax.arrow(*p, *(0.25 * R[:, axis]), color=color, width=0.005, head_width=0.04,
                     label=f"contact frame {what}" if ct is grasp.contacts[0] else None)
        c = B.shape[1]
        for k in range(basis.shape[1]):
            w = B[[0, 1, 5], :] @ basis[at:at + c, k]
            ax.arrow(*p, *(0.8 * R @ w[:2]), color=FORCE_COLORS[k % len(FORCE_COLORS)],
                     width=0.012, head_width=0.07,
                     label=f"internal force {k + 1}" if ct is grasp.contacts[0] else None)
        at += c
    ax.set_aspect("equal")
    ax.set(xlabel="x (length unit of the example)", ylabel="y", title=f"{grasp.name}, {analysis.label}:\n"
           "a basis of the controllable internal forces")
    ax.legend(loc="lower right", fontsize=7)
    save(fig, path, dpi=120)


def _equal_3d(ax, points):
    """Equal scale on the three axes (a sphere looks round): one cube around the points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    centre, half = (pts.max(0) + pts.min(0)) / 2, max(float(np.ptp(pts, axis=0).max()) / 2, 1e-9)
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(centre[2] - half, centre[2] + half))
    ax.set_box_aspect((1, 1, 1))


@arguments(paths=("path",), has={"analysis": ("grasp", "numeric", "label")})
@_draws_to("path")
def grasp_figure_3d(analysis, path):
    """Spatial grasps: the fingers' joints up to each contact, the object, the contact
    normals and a basis of controllable internal forces (the first three directions)."""
    plt = pyplot()

    grasp = analysis.grasp
    fig = plt.figure(figsize=(6, 6))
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
    at = 0
    for i, (ct, B) in enumerate(zip(grasp.contacts, grasp.B, strict=True)):
        if hasattr(grasp.hand, "chain_points"):
            pts = grasp.hand.chain_points(ct)
            drawn.append(pts)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="tab:blue", lw=3, ms=3,
                    label="finger joints" if i == 0 else None)
        p = np.asarray(grasp.hand.position(ct), dtype=float)
        R = frame_rotation(ct.frame, False, "contact frame")
        ax.quiver(*p, *(0.5 * scale * R[:, 2]), color="tab:green", label="contact normal (z)" if i == 0 else None)
        c = B.shape[1]
        for k in range(basis.shape[1]):
            f = R @ (B @ basis[at:at + c, k])[:3]
            ax.quiver(*p, *(scale * f / max(np.abs(basis[:, k]).max(), 1e-12)), color=FORCE_COLORS[k],
                      label=f"internal force {k + 1}" if i == 0 else None)
        at += c
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)",
           title=f"{grasp.name}, {analysis.label}:\ncontrollable internal forces (first three directions)")
    _equal_3d(ax, np.vstack([np.reshape(d, (-1, 3)) for d in drawn]))
    ax.legend(loc="upper left", fontsize=7)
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
def _ellipsoids_3d(ellipsoids_by_design: dict, path):
    """Spatial grasps: 3-D projections of each 6-D ellipsoid on the translations and on the
    rotations (the images of the unit sphere under the projected maps)."""
    plt = pyplot()

    a, b = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    sphere = np.stack([np.cos(a) * np.sin(b), np.sin(a) * np.sin(b), np.cos(b)])
    fig = plt.figure(figsize=(10, 9))
    for row, kind in enumerate(("kinematic", "force")):
        for col, (rows, title) in enumerate((([0, 1, 2], "translations" if kind == "kinematic" else "forces"),
                                            ([3, 4, 5], "rotations" if kind == "kinematic" else "moments"))):
            ax = fig.add_subplot(2, 2, 2 * row + col + 1, projection="3d")
            for k, (name, ells) in enumerate(ellipsoids_by_design.items()):
                U, s, _ = np.linalg.svd(ells[kind].map[rows, :], full_matrices=False)
                shape = np.diag(np.concatenate([s, np.zeros(3 - len(s))])[:3])
                basis = np.hstack([U, np.zeros((3, 3 - U.shape[1]))])[:, :3]
                pts = np.einsum("ij,jkl->ikl", basis @ shape, sphere)
                ax.plot_wireframe(pts[0], pts[1], pts[2], color=f"C{k}", lw=0.4, label=name)
            names = ("u_x", "u_y", "u_z") if rows == [0, 1, 2] else ("phi_x", "phi_y", "phi_z")
            if kind == "force":
                names = ("f_x", "f_y", "f_z") if rows == [0, 1, 2] else ("m_x", "m_y", "m_z")
            ax.set(xlabel=names[0], ylabel=names[1], zlabel=names[2], title=f"{kind} ellipsoid: {title}")
            _equal_3d(ax, list(itertools.product(ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())))
            ax.legend(fontsize=7)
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
    labels = {"kinematic": {0: "u_x", 1: "u_y", 2: "alpha"}, "force": {0: "f_x", 1: "f_y", 2: "m_z"}}
    kinds = ("kinematic", "force")
    fig, axes = plt.subplots(len(kinds), len(planes), figsize=(4.5 * len(planes), 4 * len(kinds)))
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
            ax.set_xlabel(labels[kind][i])
            ax.set_ylabel(labels[kind][j])
            ax.set_title(f"{kind} ellipse")
            ax.set_aspect("equal", adjustable="datalim")
            ax.legend(fontsize=7)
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
    fig, ax = plt.subplots(figsize=(6, 4))
    combos = [(c, s) for c in cones for s in ("rigid", "compliant")]
    for (cone, which), style in zip(combos, itertools.cycle(["-", "--", ":", "-."])):
        pts = [r for r in rows if r.cone.startswith(cone) and r.set == which and r.force is not None]
        ax.plot([r.mu for r in pts], [r.force for r in pts], style, label=f"{which}, {pts[0].cone if pts else cone}")
        for r in pts:
            ax.plot(r.mu, r.force, "s" if r.binding == "tipping" else "o", color=ax.lines[-1].get_color())
    ax.set(xlabel="foot friction mu", ylabel="push per hand (N)",
           title="largest push (square: tipping binds, circle: slipping)")
    ax.legend(fontsize=8)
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
    fig, axes = plt.subplots(1, 2 if table is not None else 1, figsize=(11 if table is not None else 6, 4.2))
    ax = axes[0] if table is not None else axes
    ax.plot(mus, np.degrees(np.arctan(mus)), "k:", label="atan(mu)")
    for (cone, rc), v in curves.items():
        ax.plot(mus, v, "-o" if rc else "--x", label=f"{cone}{', CoM re-centred' if rc else ''}")
    ax.set(xlabel="foot friction mu", ylabel="steepest slope (deg)", title="standing on a slope")
    ax.legend(fontsize=8)
    if table is not None:
        im = axes[1].imshow(table, origin="lower", extent=(0, len(mus), 0, len(mus)), cmap="viridis")
        axes[1].set_xticks(np.arange(len(mus)) + 0.5, [f"{m:g}" for m in mus])
        axes[1].set_yticks(np.arange(len(mus)) + 0.5, [f"{m:g}" for m in mus])
        axes[1].set(xlabel="right foot mu", ylabel="left foot mu", title="steepest slope (deg)")
        fig.colorbar(im, ax=axes[1])
    save(fig, path)


@arguments(paths=("path",))
@_draws_to("path")
def controllability(rows, path):
    """Per contact set: the internal forces (n_c - 6), the steerable ones (R_f's part in ker G_b)
    and every direction the joints move the forces in (rank R_f, geometric terms included)."""
    _rows(rows, "rows (studies.locomanipulation.controllability)", ("case", "internal", "rank_internal",
                                                                     "rank_geometric"))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    x = np.arange(len(rows))
    ax.bar(x - 0.27, [r.internal for r in rows], 0.27, label="n_c - 6 = dim ker G_b (internal forces)")
    ax.bar(x, [r.rank_internal for r in rows], 0.27, label="steerable internal forces (R_f on ker G_b)")
    ax.bar(x + 0.27, [r.rank_geometric for r in rows], 0.27, label="rank R_f (all force changes, geometric terms)")
    ax.set_xticks(x, [r.case for r in rows], rotation=20, ha="right", fontsize=8)
    ax.set(ylabel="dimension", title="contact-force controllability from the joint references q_r")
    ax.legend(fontsize=8)
    save(fig, path)


# -- sweeps ------------------------------------------------------------------------------------
@arguments(paths=("path",), has={"table": ("columns",)})
@_draws_to("path")
def sweep(table, design, metric: str, path):
    """The main metric of a sweep: a heat map over two grid axes, a curve over one, else a histogram."""
    checks.choice(metric, "metric", [c for c in table.columns if c != "status"])
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ok = table[table["status"] == "ok"]
    axes = list(design.grid)
    if len(axes) == 2 and not design.random:
        x, y = (sorted(set(design.grid[a])) for a in axes)
        grid = np.full((len(y), len(x)), np.nan)
        col = {v: i for i, v in enumerate(x)}  # one look-up per row: list.index would be quadratic
        row = {v: i for i, v in enumerate(y)}
        grid[[row[v] for v in ok[axes[1]]], [col[v] for v in ok[axes[0]]]] = ok[metric].to_numpy(float)
        # a named axis (a contact set) is drawn at positions 0, 1, ... with its names as ticks
        at = [v if all(isinstance(t, float) for t in v) else list(range(len(v))) for v in (x, y)]
        im = ax.pcolormesh(at[0], at[1], grid, shading="nearest", cmap="viridis")
        for values, positions, ticks in ((x, at[0], ax.set_xticks), (y, at[1], ax.set_yticks)):
            if positions is not values:
                ticks(positions, values)
        fig.colorbar(im, ax=ax, label=metric)
        ax.set(xlabel=axes[0], ylabel=axes[1])
    elif len(axes) == 1 and not design.random:
        ax.plot(ok[axes[0]], ok[metric], "-o")
        ax.set(xlabel=axes[0], ylabel=metric)
    else:
        ax.hist(ok[metric].dropna(), bins=30, color="tab:blue")
        ax.set(xlabel=metric, ylabel="instances")
    failed = int((table["status"] != "ok").sum())
    ax.set_title(f"{design.problem}: {metric} over {len(table)} instances" + (f" ({failed} failed)" if failed else ""))
    save(fig, path)


# -- the equilibrium manifold ----------------------------------------------------------------------
def _event_lines(ax, events):
    for e in events:
        ax.axvline(e.t, color={"singular": "k", "pull": "tab:red", "slip": "tab:orange"}[e.kind], ls="--", lw=1)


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
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    names = ["x", "y", "angle"] if eqs.planar else ["x", "y", "z", "rx", "ry", "rz"]
    for k, n in enumerate(names):
        axes[0].plot(t, u[:, k], "-o", ms=3, label=f"u {n}")
    for i in range(fn.shape[1]):
        axes[1].plot(t, fn[:, i], "-o", ms=3, label=f"normal force, contact {i}")
        if friction is not None:
            m = np.array([eqs.friction_margins(e.forces, friction)[i] for e in path.equilibria])
            axes[1].plot(t, m, ":", label=f"friction margin, contact {i}")
    axes[1].axhline(0, color="0.5", lw=0.8)
    axes[2].semilogy(t, [e.condition for e in path.equilibria], "-o", ms=3)
    for ax, title in zip(axes, ("object displacement (from the reference)", "contact forces (force unit)",
                                "condition number of the FGM"), strict=True):
        _event_lines(ax, path.events)
        ax.set(xlabel="path parameter t", title=title)
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    fig.suptitle(f"{eqs.grasp.name}: continuation ({path.status})")
    save(fig, out)


@arguments(paths=("out",), has={"run": ("errors", "displacements", "equilibria", "status")})
@_draws_to("out")
def manifold_regulation(eqs, run, out):
    """A compliance regulation run: relative error and the largest du per step, the stiffness inputs."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    steps = np.arange(len(run.errors))
    axes[0].semilogy(steps, np.maximum(run.errors, 1e-300), "-o", ms=3)
    axes[0].set(xlabel="step", ylabel="relative error", title="compliance error")
    axes[1].semilogy(steps, np.maximum(run.displacements, 1e-300), "-o", ms=3)
    axes[1].set(xlabel="step", ylabel="|u - u_start| (largest entry)", title="object displacement")
    for name in [n for n, _ in eqs.inputs if n != "w_e"]:
        values = np.array([e.inputs[name] for e in run.equilibria])
        for k in range(values.shape[1]):
            axes[2].plot(steps, values[:, k], lw=1, label=f"{name}[{k}]" if values.shape[1] <= 4 else None)
    axes[2].set(xlabel="step", title="controls (variations from the reference)")
    if any(h.get_label() and not h.get_label().startswith("_") for h in axes[2].get_lines()):
        axes[2].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{eqs.grasp.name}: compliance regulation ({run.status})")
    save(fig, out)


@arguments(paths=("out",), has={"planned": ("equilibria", "margins", "status")})
@_draws_to("out")
def manifold_plan(eqs, planned, out):
    """A planned motion: the hand and object at a few states (planar grasps), the object pose and
    the smallest margin along the path."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2 if not eqs.planar else 3, figsize=(13 if eqs.planar else 9, 4))
    u = np.array([eqs.displacement(e) for e in planned.equilibria])
    s = np.linspace(0, 1, len(u))
    names = ["x", "y", "angle"] if eqs.planar else ["x", "y", "z", "rx", "ry", "rz"]
    for k, n in enumerate(names):
        axes[-2].plot(s, u[:, k], label=f"u {n}")
    axes[-2].set(xlabel="path fraction", title="object pose (body twist from the reference)")
    axes[-2].legend(fontsize=7)
    axes[-1].plot(s, planned.margins)
    axes[-1].axhline(0, color="0.5", lw=0.8)
    axes[-1].set(xlabel="path fraction", title="smallest margin (friction, limits)")
    if eqs.planar:
        _planar_snapshots(axes[0], eqs, planned.equilibria, plt)
    fig.suptitle(f"{eqs.grasp.name}: a motion through equilibria (OMPL, {planned.status})")
    save(fig, out)


def _planar_snapshots(ax, eqs, equilibria, plt):
    """The fingers and the object at the start, the middle and the end of a path."""
    grasp = eqs.grasp
    shape = getattr(grasp, "object_shape", None)
    picks = [equilibria[0], equilibria[len(equilibria) // 2], equilibria[-1]]
    for eq, alpha in zip(picks, (0.3, 0.6, 1.0), strict=True):
        hand = grasp.hand.at(eq.q)
        for chain in hand.chains:
            pts = _chain_points(grasp, chain)
            tip = next((K.pose(np.eye(3), np.r_[ct.position[:2], 0.0]) for ct in grasp.contacts
                        if ct.chain == chain.name and ct.link == len(chain.joints) - 1), None)
            if tip is not None:
                ct = next(c for c in grasp.contacts if c.chain == chain.name and c.link == len(chain.joints) - 1)
                g = hand.link_pose(ct, eq.q) @ K.inverse(grasp.hand.link_pose(ct, grasp.q_ref)) @ tip
                pts = pts + [g[:2, 3]]
            xy = np.array(pts)
            ax.plot(xy[:, 0], xy[:, 1], "-o", color="tab:blue", alpha=alpha, lw=3, ms=4)
        c = eq.pose[:2, 3]
        if shape and shape[0] == "circle":
            ax.add_patch(plt.Circle(c, shape[1], fill=False, color="0.3", alpha=alpha, lw=1.5))
        tip = c + 0.5 * eq.pose[:2, 0]
        ax.plot([c[0], tip[0]], [c[1], tip[1]], color="tab:red", alpha=alpha)
    ax.set_aspect("equal")
    ax.set(title="start, middle, end (red: the object's x axis)")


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
            ax.plot(*world[[i, j]].T, color="0.6", lw=1)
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
    fig = plt.figure(figsize=(7, 6))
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
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title=title or grasp.name)
    _equal_3d(ax, np.vstack(drawn))
    ax.legend(loc="upper left", fontsize=7)
    save(fig, path, dpi=120)
