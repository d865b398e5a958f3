"""Canonical forms: x_D = M x_I with M[a, b] = d a / d b (docs/theory/canonical-forms.md).

``canonical_form`` derives M symbolically with GEROME-B and returns a ``CanonicalForm``: the
derivation (``core.derivation``: maps as block expressions, ``evaluate`` on numbers, ``explicit``
on scalar symbols) with its printed forms (text, LaTeX, Markdown, the pivot trace).
``numeric_canonical_form`` is the independent reference, a dense solve of the whole numeric
coefficient matrix.
"""

from __future__ import annotations

import sympy as sp

from . import forms, printing
from .checks import arguments
from .core import gerome
from .core.dense import numeric_canonical_form
from .core.derivation import Derivation
from .core.maps import NumericForm
from .printing import closed_forms


class ExplicitForm(NumericForm):
    """The maps of a canonical form on explicit parameters (matrices of scalar expressions in
    the model's own symbols), printable for a paper (``printing.closed_forms``: shared factors
    named ``Delta_1``, ``Delta_2``, ...).

    ``map``/``named`` give SymPy matrices; ``parameters`` the matrices that went in; ``symbols``
    name -> SymPy symbol of the scalars they are written in.
    """

    def __init__(self, form: NumericForm, parameters: dict):
        super().__init__(form.system, form.inputs, form.outputs, form._maps, form.sizes)
        self.parameters = {k: sp.Matrix(v) for k, v in parameters.items()}
        free = set().union(*(m.free_symbols for m in self.parameters.values()))
        self.symbols = {str(x): x for x in sorted(free, key=str)}
        pairs = {pq: n for n, pq in self.system.named_blocks.items()}
        self.computed = [pairs[pq] for pq in self._maps if pq in pairs]

    def text(self, notation=None) -> str:
        """Parameters, named factors and named blocks as plain text; ``notation`` (a TOML or
        JSON file, its mapping: ``printing.notation``) renames the symbols, as in every printer here."""
        return closed_forms.document(self, "text", notation)

    def latex(self, notation=None) -> str:
        r"""Parameters, named factors and named blocks as one LaTeX ``align*`` (a fragment to
        ``\input``; ``latex_document`` gives a complete document)."""
        return closed_forms.document(self, "latex", notation)

    def latex_document(self, command: str = "fundamental example NAME --symbolic", notation=None) -> str:
        """A complete LaTeX document (``pdflatex`` compiles it as it is)."""
        return closed_forms.latex_document(self, command, notation)

    def markdown(self, notation=None) -> str:
        """A Markdown document with ``$$`` displays."""
        return closed_forms.document(self, "markdown", notation)

    def __str__(self):
        return self.text()


class CanonicalForm(Derivation):
    """The symbolic canonical form of a BlockSystem: maps as Polys over the parameters and the
    named intermediates (``definitions``), readable as formulas and evaluable on numbers.

    Example:
        >>> import fundamental as F
        >>> cf = F.canonical_form(F.models.grasp("elastic", preload=False))
        >>> print(cf.named("grasp_compliance", expand=False))
        C_u
    """

    def trace(self) -> str:
        """The pivot plan, one line per step: column, row, pivot kind and block."""
        head = f"GEROME-B on {self.system.title}, inputs ({', '.join(self.inputs)}), policy {self.policy}"
        return "\n".join([head] + [s.line(forms.text) for s in self.steps])

    def text(self, notation=None) -> str:
        """Definitions, then every map ``M[a, b] = ...``, as plain text; ``notation`` (a TOML
        or JSON file, its mapping: ``printing.notation``) renames the symbols, as in every printer here."""
        return printing.document(self, "text", notation)

    def latex(self, notation=None) -> str:
        r"""Definitions and maps as one LaTeX ``align*`` environment: a fragment to ``\input``
        in a document that loads ``amsmath`` (``latex_document`` gives a complete one)."""
        return printing.document(self, "latex", notation)

    def markdown(self, notation=None) -> str:
        """Definitions and maps as a Markdown document with ``$$`` displays."""
        return printing.document(self, "markdown", notation)

    def latex_document(self, command: str = "fundamental derive ...", notation=None) -> str:
        r"""A complete LaTeX document (``latex`` is the ``align*`` fragment to ``\input``)."""
        return printing.latex_document(self, command, notation)

    def explicit(self, matrices: dict, simplify: bool = True, pairs=None) -> ExplicitForm:
        """The maps on explicit parameters (``core.derivation.Derivation.explicit``), printable.

        Example:
            >>> import sympy as sp, fundamental as F
            >>> k = sp.Symbol("k", positive=True)
            >>> cf = F.canonical_form(F.models.grasp("rigid", preload=False, n_w=3))
            >>> form = cf.explicit({"G": sp.eye(3), "J": sp.eye(3), "K_c": k * sp.eye(3)})
            >>> form.named("grasp_compliance")
            Matrix([
            [1/k,   0,   0],
            [  0, 1/k,   0],
            [  0,   0, 1/k]])
        """
        return ExplicitForm(super().explicit(matrices, simplify, pairs), matrices)

    def _repr_latex_(self):
        return printing.notebook_latex(self)

    def __str__(self):
        return self.text()


@arguments()
def canonical_form(system, inputs=None, generic_sizes=None, policies=None, progress=None) -> CanonicalForm:
    """GEROME-B on ``system`` with the given inputs.

    Of the pivot orders tried, the one whose definitions and named blocks print shortest wins
    (then all maps); which pivots are taken decides how the result reads, never its value.

    Args:
        system: a BlockSystem (``fundamental.models``).
        inputs: the independent variables (default: the model's ``default_inputs``).
        generic_sizes: size name -> integer where generic invertibility of composite pivots is
            checked on random numbers (default: the model's generic sizes).
        policies: the pivot policies to try (default: all; see ``core.gerome.METHODS``).
        progress: None (silent), or a callable of one line of text told each pivot order's
            elimination and measure as it begins (``checks.progress``: ``print``, say).

    Returns:
        The CanonicalForm.

    Raises:
        ParameterError: ``system`` is not a BlockSystem; ``policies`` is not a non-empty list
            of distinct policies; ``generic_sizes`` names an unknown size or a value that is not
            an integer from 1 to ``core.gerome.MAX_GENERIC_SIZE``; ``progress`` is neither None
            nor a callable.
        ModelError: an unknown policy or variable name.
        InadmissibleInputs: the inputs are not a list of names, or are repeated, of the wrong
            total size, or leave Phi_D singular (the message names the block columns where no
            pivot exists).

    Example:
        >>> import fundamental as F
        >>> cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
        >>> cf.inputs
        ('w_e', 'sigma_r')
    """
    result, algebra = gerome.plan(system, inputs, generic_sizes, policies, measure=forms.printed_length,
                                  progress=progress)
    return CanonicalForm(system, result, algebra)


__all__ = ["CanonicalForm", "ExplicitForm", "canonical_form", "numeric_canonical_form"]
