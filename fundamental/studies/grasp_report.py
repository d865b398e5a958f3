"""The example pipeline: a grasp's parameters, its canonical form symbolic and numeric, the
named blocks, the symbolic-against-numeric check, what the actuation can do, and (where asked)
a Markdown report with a figure of the hand, the object, the contact frames and a basis of the
controllable internal forces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks, figures, files
from ..analysis.verification import errors
from ..canonical import canonical_form, numeric_canonical_form
from ..core.tolerance import numeric_rank as rank  # scale-aware: singular values above 1e-9 of the largest
from ..errors import ModelError, ParameterError
from ..printing import definition_lines, map_lines
from ..printing.documents import symbols
from ..printing.notation import read_notation
from ..robots.hands import Grasp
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
    if not isinstance(grasp, Grasp):
        raise ParameterError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    if not isinstance(label, str):
        raise ParameterError(f"label: expected text, got {type(label).__name__} {label!r}")
    params = grasp.parameters()
    system = grasp.system()
    cf = canonical_form(system)
    num = cf.evaluate(params)
    ref = numeric_canonical_form(system, params)
    return Analysis(label or grasp.name, grasp, params, cf, num, max(errors(num, ref).values()))


def _matrix(a: np.ndarray) -> str:
    """An array as a report prints it: 4 decimals, and no ``-0.`` (a negative zero, or a value
    rounding to zero, prints as 0)."""
    a = np.asarray(a, dtype=float)
    a = np.where(np.abs(a) < 0.5e-4 * max(1.0, float(np.abs(a).max(initial=0.0))), 0.0, a) + 0.0
    return np.array2string(a, precision=4, suppress_small=True, max_line_width=120)


def _notations(analyses: list, notation) -> list:
    """The notation for each analysis (its symbols' renames), every name checked against the
    symbols of all of them: a variant without synergies prints no S, its sibling does."""
    nota = read_notation(notation)
    if nota is None:
        return [None] * len(analyses)
    printed = [symbols(a.cf) for a in analyses]
    nota.resolve({k: v for p in printed for k, v in p.items()})
    return [nota.only(p) for p in printed]


def summary(analyses: list, notation=None) -> str:
    """The Markdown report of the analyses of one example (its variants side by side);
    ``notation`` (a TOML or JSON file, its mapping: ``printing.notation``) renames the symbols of
    its formulas by its [text] table."""
    if not isinstance(analyses, (list, tuple)) or not analyses or not all(isinstance(a, Analysis) for a in analyses):
        raise ParameterError("analyses: expected a non-empty list of Analysis (grasp_report.analyse)")
    notations = _notations(analyses, notation)
    first = analyses[0]
    lines = [f"# {first.grasp.name}", ""]
    for a, nota in zip(analyses, notations, strict=True):
        shown = nota.text if nota else {}
        lines += [f"## {a.label}: {a.cf.system.title}", "",
                  f"n_c = {a.grasp.n_c}, n_q = {a.grasp.n_q}, inputs ({', '.join(a.cf.inputs)}); "
                  f"units: {examples.UNITS.get(first.grasp.name, examples.UNITS['default'])}", "",
                  "Every parameter of the model, as it went into the results below:", "", "```"]
        for k in a.cf.system.parameters:
            lines += [f"{shown.get(k, k)} =", _matrix(a.params[k])]
        if "Q" in a.params:  # the preload terms come from the reference contact forces
            lines += ["f_0 (reference contact forces, in the contact frames; Q and U follow from them) =",
                      _matrix(a.grasp.preload_forces())]
        lines += ["```", "", "Named blocks (symbolic, then on these numbers):", "", "```"]
        named = [a.cf.system.named_blocks[n] for n in a.cf.names]
        lines += definition_lines(a.cf, "text", for_maps=named, notation=nota)
        lines += [m for m in map_lines(a.cf, "text", notation=nota) if "#" in m]
        for name in a.numeric.names:
            lines += [f"{name} =", _matrix(a.numeric.named(name))]
        lines += ["```", "", f"symbolic against the dense numeric solve: worst relative error {a.worst_error:.1e}", ""]
    lines += ["## What the actuation keeps and loses", "", "| | " + " | ".join(a.label for a in analyses) + " |",
              "|---|" + "---|" * len(analyses)]
    caps = [a.capabilities() for a in analyses]
    for key in caps[0]:
        cells = [_matrix(c[key]) if isinstance(c[key], np.ndarray) else str(c[key])
                 for c in caps]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run_example(name: str, out_dir=None, notation=None) -> str:
    """The whole pipeline for a named example; writes report.md and a figure into ``out_dir``
    (only if given) and returns the summary text; ``notation`` renames the symbols of its
    formulas (``summary``)."""
    if not isinstance(name, str) or name not in examples.EXAMPLES:
        raise ModelError(f"unknown example {name!r}; examples are {sorted(examples.EXAMPLES)}")
    notation = read_notation(notation)  # the file is read and checked before the work
    out = None if out_dir is None else files.folder(out_dir, "out_dir")  # checked before the work
    variants = examples.VARIANTS.get(name, {"": {}})
    analyses = [analyse(examples.load(name, **kwargs), label or name) for label, kwargs in variants.items()]
    text = summary(analyses, notation)
    if out is not None:
        images = []
        for a in analyses:
            fname = f"{name}-{a.label.replace(' ', '-')}.png"
            (figures.grasp_figure if a.grasp.planar else figures.grasp_figure_3d)(a, out / fname)
            images.append(f"![{a.label}]({fname})")
        files.write(out / "report.md", text + "\n" + "\n\n".join(images) + "\n")
    return text


def symbolic_example(name: str, progress=None):
    """The entry-level symbolic model of an example in closed form: an ``ExplicitForm`` whose
    ``text``, ``latex``, ``latex_document`` and ``markdown`` print its parameters and named
    blocks in the example's own symbols. ``progress`` (None, or a callable taking a line:
    ``checks.progress``) hears each step, the derivation's too.
    """
    say = checks.progress(progress)
    if not isinstance(name, str) or name not in examples.SYMBOLIC:
        raise ModelError(f"example {name!r} has no symbolic model; those with one: {sorted(examples.SYMBOLIC)}")
    system, params, _ = examples.SYMBOLIC[name]()
    say(f"{name}: GEROME-B on {system.title}")
    cf = canonical_form(system, progress=say)
    say(f"{name}: the named blocks on the explicit G, J, K_c, K_q (exact rational functions)")
    form = cf.explicit(params)
    say(f"{name}: {len(form.computed)} named blocks in closed form")
    return form


SYMBOLIC_FILES = ("closed-forms.tex", "closed-forms-fragment.tex", "closed-forms.md")


def write_symbolic(form, out_dir, command: str, notation=None) -> list:
    r"""Write the closed forms into ``out_dir``: a complete LaTeX document, the ``align*``
    fragment to ``\input`` in a paper, and Markdown; ``notation`` renames their symbols
    (``printing.notation``). Returns the paths."""
    texts = (form.latex_document(command, notation), form.latex(notation), form.markdown(notation))  # all, then write
    out = files.folder(out_dir, "out_dir")
    return [files.write(out / f, t) for f, t in zip(SYMBOLIC_FILES, texts, strict=True)]
