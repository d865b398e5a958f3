"""Canonical forms: x_D = M x_I with M[a, b] = d a / d b (docs/theory/canonical-forms.md).

``canonical_form`` derives M symbolically with GEROME-B and returns a ``CanonicalForm``: the
derivation (``core.derivation``: maps as block expressions, ``evaluate`` on numbers, ``explicit``
on scalar symbols) with its printed forms (text, LaTeX, Markdown, the pivot trace).
``numeric_canonical_form`` is the independent reference, a dense solve of the whole numeric
coefficient matrix.
"""

from __future__ import annotations

from . import forms, printing
from .core import gerome
from .core.dense import numeric_canonical_form
from .core.derivation import Derivation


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

    def text(self) -> str:
        """Definitions, then every map ``M[a, b] = ...``, as plain text."""
        return printing.document(self, "text")

    def latex(self) -> str:
        """Definitions and maps as one LaTeX ``align*`` environment."""
        return printing.document(self, "latex")

    def markdown(self) -> str:
        """Definitions and maps as a Markdown document with ``$$`` displays."""
        return printing.document(self, "markdown")

    def _repr_latex_(self):
        return printing.notebook_latex(self)

    def __str__(self):
        return self.text()


def canonical_form(system, inputs=None, generic_sizes=None, policies=None) -> CanonicalForm:
    """GEROME-B on ``system`` with the given inputs.

    Of the pivot orders tried, the one whose definitions and named blocks print shortest wins
    (then all maps); which pivots are taken decides how the result reads, never its value.

    Args:
        system: a BlockSystem (``fundamental.models``).
        inputs: the independent variables (default: the model's ``default_inputs``).
        generic_sizes: size name -> integer where generic invertibility of composite pivots is
            checked on random numbers (default: the model's generic sizes).
        policies: the pivot policies to try (default: all; see ``core.gerome.METHODS``).

    Returns:
        The CanonicalForm.

    Raises:
        InadmissibleInputs: the inputs are unknown, repeated, of the wrong total size, or leave
            Phi_D singular (the message names the block columns where no pivot exists).

    Example:
        >>> import fundamental as F
        >>> cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
        >>> cf.inputs
        ('w_e', 'sigma_r')
    """
    if generic_sizes is not None:
        by_name = {str(s): s for s in system.size_symbols()}
        generic_sizes = {by_name.get(str(k), k): v for k, v in generic_sizes.items()}
    result, algebra = gerome.plan(system, inputs, generic_sizes, policies, measure=forms.printed_length)
    return CanonicalForm(system, result, algebra)


__all__ = ["CanonicalForm", "canonical_form", "numeric_canonical_form"]
