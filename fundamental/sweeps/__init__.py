"""Sweeps: a design over a problem's parameters, run in chunks on Dask, written as a table.

Example:
    >>> from fundamental.sweeps import Design, linspace
    >>> Design("talos-push", grid={"mu": linspace("mu", 0.2, 0.8, 4)}).size
    4
"""

from .design import Design, linspace
from .problems import PROBLEMS, problem
from .runner import sweep

__all__ = ["Design", "linspace", "PROBLEMS", "problem", "sweep"]
