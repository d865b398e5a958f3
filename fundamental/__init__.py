"""fundamental: kineto-static analysis of robots in multi-contact interaction.

Build a model (``F.models.grasp``, ``F.models.humanoid``, ``F.models.wholebody``), derive its
canonical form with GEROME-B (``F.canonical_form``), read the maps symbolically or on numbers,
and compare against the dense numeric solve (``F.numeric_canonical_form``). Numbers come from
random instances (``F.random_params``), from hands (``F.Grasp``, ``F.UrdfHand``, the thesis
examples in ``F.examples``) and from URDF humanoids (``F.Humanoid``). Analyses:
``F.tasks``, ``F.taxonomy``, ``F.manipulability``, ``F.synergies``, ``F.forces``,
``F.verification``; figures in ``F.figures``. Names and signs follow docs/theory.

Example:
    >>> import fundamental as F
    >>> cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
    >>> sorted(cf.names)[:2]
    ['controllable_internal_forces', 'controllable_object_displacements']
"""

from . import figures, models
from .analysis import coincidence, forces, manipulability, synergies, tasks, taxonomy, verification
from .canonical import CanonicalForm, canonical_form, numeric_canonical_form
from .core.blocks import BlockSystem, Equation, Parameter, Variable
from .core.maps import NumericForm
from .core.params import random_params
from .errors import (
                     AccuracyWarning,
                     FundamentalError,
                     InadmissibleInputs,
                     ModelError,
                     NonFiniteResult,
                     ParameterError,
                     SingularPivot,
)
from .robots.hands import Chain, Grasp, GraspContact, Joint, prismatic, revolute
from .robots.humanoid import Humanoid, HumanoidContact, Stance
from .robots.urdf import UrdfHand
from .studies import examples
from .version import __version__

__all__ = [
    "models", "canonical_form", "CanonicalForm", "NumericForm", "numeric_canonical_form", "random_params",
    "BlockSystem", "Variable", "Equation", "Parameter",
    "Grasp", "GraspContact", "Chain", "Joint", "revolute", "prismatic", "UrdfHand",
    "Humanoid", "HumanoidContact", "Stance", "examples",
    "tasks", "taxonomy", "manipulability", "synergies", "coincidence", "forces", "verification", "figures",
    "FundamentalError", "InadmissibleInputs", "ModelError", "ParameterError", "SingularPivot", "NonFiniteResult",
    "AccuracyWarning", "__version__",
]
