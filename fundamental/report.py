"""The example pipeline: a grasp's parameters, its canonical form symbolic and numeric, the
named blocks, the symbolic-against-numeric check, what the actuation can do, and (where asked)
a Markdown report with a figure of the hand, the object, the contact frames and a basis of the
controllable internal forces."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import kinematics as K
from .canonical import canonical_form, numeric_canonical_form
from .algebra import numeric_rank as rank  # scale-aware: singular values above 1e-9 of the largest
from .compare import errors
from .errors import ModelError
from .hand import _frame
from .plotting import pyplot

@dataclass
class Analysis:
    label: str
    grasp: object
    params: dict
    cf: object
    numeric: object
    worst_error: float

    def capabilities(self) -> dict:
        G = self.params["G"]
        R_f = self.numeric.named("controllable_internal_forces")
        R_u = self.numeric.named("controllable_object_displacements")
        C_g = self.numeric.named("grasp_compliance")
        return {
            "internal forces (dim ker G)": G.shape[1] - rank(G),
            "controllable internal forces (rank R_f)": rank(R_f),
            "controllable object displacements (rank R_u)": rank(R_u),
            "inputs": R_f.shape[1],
            "grasp compliance eigenvalues": np.sort(np.linalg.eigvals(C_g).real),
        }


def analyse(grasp, label: str = "") -> Analysis:
    params = grasp.parameters()
    system = grasp.system()
    cf = canonical_form(system)
    num = cf.evaluate(params)
    ref = numeric_canonical_form(system, params)
    return Analysis(label or grasp.name, grasp, params, cf, num, max(errors(num, ref).values()))


def _matrix(a: np.ndarray) -> str:
    return np.array2string(a, precision=4, suppress_small=True, max_line_width=120)


def summary(analyses: list) -> str:
    first = analyses[0]
    lines = [f"# {first.grasp.name}", ""]
    for a in analyses:
        lines += [f"## {a.label}: {a.cf.system.title}", "",
                  f"n_c = {a.grasp.n_c}, n_q = {a.grasp.n_q}, inputs ({', '.join(a.cf.inputs)})", ""]
        lines += ["```", "G =", _matrix(a.params["G"]), "J =", _matrix(a.params["J"])]
        for k in ("Q", "U", "S"):
            if k in a.params:
                lines += [f"{k} =", _matrix(a.params[k])]
        lines += ["```", "", "Named blocks (symbolic, then on these numbers):", "", "```"]
        from .printing import definition_lines, map_lines
        lines += definition_lines(a.cf, "text")
        lines += [m for m in map_lines(a.cf, "text") if "#" in m]
        for name in a.numeric.names:
            lines += [f"{name} =", _matrix(a.numeric.named(name))]
        lines += ["```", "", f"symbolic against the dense numeric solve: worst relative error {a.worst_error:.1e}", ""]
    lines += ["## What the actuation keeps and loses", "", "| | " + " | ".join(a.label for a in analyses) + " |",
              "|---|" + "---|" * len(analyses)]
    caps = [a.capabilities() for a in analyses]
    for key in caps[0]:
        cells = [np.array2string(c[key], precision=4) if isinstance(c[key], np.ndarray) else str(c[key])
                 for c in caps]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# -- figure -----------------------------------------------------------------------------
def _chain_points(grasp, chain) -> list:
    """Joint points of a planar chain at its reference configuration."""
    g = np.eye(4)
    points = []
    for joint, q in zip(chain.joints, chain.q_ref):
        p = np.append(np.asarray(joint.point, dtype=float)[:2], [0.0, 1.0])
        points.append((g @ p)[:2])
        g = g @ K.exp_twist(joint.screw(True), q)
    return points


FORCE_COLORS = ("tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def _squeeze_sign(grasp, basis, centre) -> np.ndarray:
    """Each basis direction's sign, chosen so that it squeezes (points towards the centre)."""
    totals = np.zeros(basis.shape[1])
    at = 0
    for ct, B in zip(grasp.contacts, grasp.B):
        c = B.shape[1]
        R = _frame(ct.frame, True, "contact frame")[:2, :2]
        inward = centre - np.asarray(ct.position, dtype=float)[:2]
        totals += [(R @ (B[[0, 1, 5], :] @ basis[at:at + c, k])[:2]) @ inward for k in range(basis.shape[1])]
        at += c
    return np.where(totals < 0, -1.0, 1.0)


def figure(analysis: Analysis, path: Path):
    """Planar grasps: links, object, contact frames, a basis of controllable internal forces."""
    plt = pyplot()

    grasp = analysis.grasp
    fig, ax = plt.subplots(figsize=(6, 5))
    R_f = analysis.numeric.named("controllable_internal_forces")
    U, s, _ = np.linalg.svd(R_f)
    basis = U[:, : rank(R_f)]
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
        ax.plot(xy[:, 0], xy[:, 1], "-o", color="tab:blue", lw=4, ms=6)
    at = 0
    for ct, B in zip(grasp.contacts, grasp.B):
        p = np.asarray(ct.position, dtype=float)[:2]
        R = _frame(ct.frame, True, "contact frame")[:2, :2]
        for axis, color in ((0, "tab:red"), (1, "tab:green")):
            ax.arrow(*p, *(0.25 * R[:, axis]), color=color, width=0.005, head_width=0.04)
        c = B.shape[1]
        for k in range(basis.shape[1]):
            w = B[[0, 1, 5], :] @ basis[at:at + c, k]
            ax.arrow(*p, *(0.8 * R @ w[:2]), color=FORCE_COLORS[k % len(FORCE_COLORS)],
                     width=0.012, head_width=0.07,
                     label=f"internal force {k + 1}" if ct is grasp.contacts[0] else None)
        at += c
    ax.set_aspect("equal")
    ax.set_title(f"{grasp.name}: {analysis.label}")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def figure3d(analysis: Analysis, path: Path):
    """Spatial grasps: the fingers' joints up to each contact, the object, the contact
    normals and a basis of controllable internal forces (the first three directions)."""
    plt = pyplot()

    grasp = analysis.grasp
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    R_f = analysis.numeric.named("controllable_internal_forces")
    U, _, _ = np.linalg.svd(R_f)
    basis = U[:, : min(rank(R_f), 3)]
    centre = np.asarray(grasp.object_position, dtype=float)
    shape = getattr(grasp, "object_shape", None)
    scale = shape[1] if shape else 0.05
    if shape and shape[0] == "sphere":
        a, b = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
        ax.plot_wireframe(centre[0] + scale * np.cos(a) * np.sin(b), centre[1] + scale * np.sin(a) * np.sin(b),
                          centre[2] + scale * np.cos(b), color="0.7", lw=0.5)
    at = 0
    for i, (ct, B) in enumerate(zip(grasp.contacts, grasp.B)):
        if hasattr(grasp.hand, "chain_points"):
            pts = grasp.hand.chain_points(ct)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color="tab:blue", lw=3, ms=3)
        p = np.asarray(grasp.hand.position(ct), dtype=float)
        R = _frame(ct.frame, False, "contact frame")
        ax.quiver(*p, *(0.5 * scale * R[:, 2]), color="tab:green")
        c = B.shape[1]
        for k in range(basis.shape[1]):
            f = R @ (B @ basis[at:at + c, k])[:3]
            ax.quiver(*p, *(scale * f / max(np.abs(basis[:, k]).max(), 1e-12)), color=FORCE_COLORS[k],
                      label=f"internal force {k + 1}" if i == 0 else None)
        at += c
    ax.set_title(f"{grasp.name}: {analysis.label}")
    ax.legend(loc="upper left", fontsize=8)
    try:
        ax.set_box_aspect((1, 1, 1))
    except AttributeError:
        pass
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_example(name: str, out_dir=None) -> str:
    """The whole pipeline for a named example; writes report.md and a figure into ``out_dir``
    (only if given) and returns the summary text."""
    from . import examples

    variants = examples.VARIANTS.get(name, {"": {}})
    analyses = [analyse(examples.load(name, **kwargs), label or name) for label, kwargs in variants.items()]
    text = summary(analyses)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        figures = []
        for a in analyses:
            fname = f"{name}-{a.label.replace(' ', '-')}.png"
            (figure if a.grasp.planar else figure3d)(a, out / fname)
            figures.append(f"![{a.label}]({fname})")
        (out / "report.md").write_text(text + "\n" + "\n\n".join(figures) + "\n")
    return text


def symbolic_example(name: str) -> str:
    """The named blocks of an example's entry-level symbolic model, in closed form."""
    import sympy as sp

    from . import examples

    if name not in examples.SYMBOLIC:
        raise ModelError(f"example {name!r} has no symbolic model; those with one: {sorted(examples.SYMBOLIC)}")
    system, params, symbols = examples.SYMBOLIC[name]()
    cf = canonical_form(system)
    form = cf.explicit(params)
    lines = [f"{name}, symbols {', '.join(symbols)}; {system.title}", ""]
    for key in ("G", "J"):
        lines += [f"{key} =", sp.pretty(params[key]), ""]
    for n in form.names:
        lines += [f"{n} =", sp.pretty(form.named(n)), ""]
    return "\n".join(lines)
