"""The example pipeline: a grasp's parameters, its canonical form symbolic and numeric, the
named blocks, the symbolic-against-numeric check, what the actuation can do, and (where asked)
a Markdown report with a figure of the hand, the object, the contact frames and a basis of the
controllable internal forces."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import figures
from ..analysis.verification import errors
from ..canonical import canonical_form, numeric_canonical_form
from ..core.tolerance import numeric_rank as rank  # scale-aware: singular values above 1e-9 of the largest
from ..errors import ModelError
from ..printing import definition_lines, map_lines
from . import examples


@dataclass
class Analysis:
    """One grasp analysed: parameters, canonical form (symbolic and numeric), worst error."""
    label: str
    grasp: object
    params: dict
    cf: object
    numeric: object
    worst_error: float

    def capabilities(self) -> dict:
        """What the actuation can do: internal forces, controllable ones, displacements, compliance."""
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
    """Parameters, canonical form, its numbers and their worst error against the dense solve."""
    params = grasp.parameters()
    system = grasp.system()
    cf = canonical_form(system)
    num = cf.evaluate(params)
    ref = numeric_canonical_form(system, params)
    return Analysis(label or grasp.name, grasp, params, cf, num, max(errors(num, ref).values()))


def _matrix(a: np.ndarray) -> str:
    return np.array2string(a, precision=4, suppress_small=True, max_line_width=120)


def summary(analyses: list) -> str:
    """The Markdown report of the analyses of one example (its variants side by side)."""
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


def run_example(name: str, out_dir=None) -> str:
    """The whole pipeline for a named example; writes report.md and a figure into ``out_dir``
    (only if given) and returns the summary text."""
    variants = examples.VARIANTS.get(name, {"": {}})
    analyses = [analyse(examples.load(name, **kwargs), label or name) for label, kwargs in variants.items()]
    text = summary(analyses)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        images = []
        for a in analyses:
            fname = f"{name}-{a.label.replace(' ', '-')}.png"
            (figures.grasp_figure if a.grasp.planar else figures.grasp_figure_3d)(a, out / fname)
            images.append(f"![{a.label}]({fname})")
        (out / "report.md").write_text(text + "\n" + "\n\n".join(images) + "\n")
    return text


def symbolic_example(name: str) -> str:
    """The named blocks of an example's entry-level symbolic model, in closed form."""
    import sympy as sp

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
