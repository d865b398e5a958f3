"""Errors a user can act on.

Every error names the block, symbol or field at fault and the shapes involved, and is raised
before any expensive work starts. They all derive from ``FundamentalError`` (a ``ValueError``)
so callers can catch the family at once.
"""


class FundamentalError(ValueError):
    """Base class of the toolkit's input errors."""


class ModelError(FundamentalError):
    """A model description that cannot be built (unknown level, bad order, bad size)."""


class ParameterError(FundamentalError):
    """A numeric parameter that is missing, unknown, mis-shaped, non-finite or not SPD."""


class InadmissibleInputs(FundamentalError):
    """A choice of input variables for which Phi_D is not square and invertible."""


class NonFiniteResult(FundamentalError):
    """A computation on finite input produced NaN or inf (overflow): the result is not given."""


class AccuracyWarning(UserWarning):
    """A result that may be inaccurate: its estimated error exceeds the tolerance. The result
    carries the estimate (``NumericForm.accuracy``); the warning says so where it is made."""


class SingularPivot(FundamentalError):
    """A pivot block that is singular on the given numbers."""

    def __init__(self, message, block=None, rank=None, size=None):
        super().__init__(message)
        self.block = block
        self.rank = rank
        self.size = size


class ConvergenceError(FundamentalError):
    """An iteration (Newton's method towards an equilibrium) that did not converge; the message
    gives the residual per iteration, ``history`` holds it."""

    def __init__(self, message, history=None):
        super().__init__(message)
        self.history = list(history or [])
