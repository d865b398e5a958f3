"""fundamental: kineto-static analysis of robots in multi-contact interaction.

Build a model (``fundamental.models.grasp``), derive its canonical form with GEROME-B
(``canonical_form``), read the maps symbolically or on numbers, and compare against the dense
numeric solve (``numeric_canonical_form``). Names and signs follow MATH.md.
"""

from . import models
from .blocks import BlockSystem, Equation, Parameter, Variable
from .canonical import CanonicalForm, NumericForm, canonical_form, numeric_canonical_form
from .errors import (FundamentalError, InadmissibleInputs, ModelError, ParameterError,
                     SingularPivot)
from .params import random_params

__all__ = ["models", "BlockSystem", "Variable", "Equation", "Parameter", "CanonicalForm",
           "NumericForm", "canonical_form", "numeric_canonical_form", "random_params",
           "FundamentalError", "InadmissibleInputs", "ModelError", "ParameterError", "SingularPivot"]
__version__ = "0.1.0"
