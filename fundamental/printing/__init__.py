"""Formulas a paper can use: canonical forms as text, LaTeX and Markdown documents."""

from .documents import definition_lines, document, latex_document, map_lines, notebook_latex
from .styles import LATEX, latex

__all__ = ["document", "definition_lines", "map_lines", "latex_document", "notebook_latex", "latex", "LATEX"]
