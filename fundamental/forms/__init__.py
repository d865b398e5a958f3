"""The factored-expression IR of block formulas, read by the printers and by the C lowering."""

from .factor import TEXT, Prod, Style, Sum, factor, printed_length, render, text, tree

__all__ = ["Prod", "Sum", "Style", "TEXT", "factor", "tree", "render", "text", "printed_length"]
