"""fundamental: kineto-static analysis of robots in multi-contact interaction.

Build a model (``F.models.grasp``, ``F.models.humanoid``, ``F.models.wholebody``), derive its
canonical form with GEROME-B (``F.canonical_form``), read the maps symbolically or on numbers,
and compare against the dense numeric solve (``F.numeric_canonical_form``). Numbers come from
random instances (``F.random_params``), from hands (``F.Grasp``, ``F.UrdfHand``, the thesis
examples in ``F.examples``) and from URDF humanoids (``F.Humanoid``). Analyses:
``F.tasks``, ``F.taxonomy``, ``F.manipulability``, ``F.quality``, ``F.synergies``, ``F.forces``,
``F.verification``; figures in ``F.figures``. Beyond one equilibrium, ``F.manifold``: nonlinear
equilibria, continuation, compliance regulation with variable stiffness (``F.VariableStiffness``)
and planning with OMPL. Names and signs follow docs/theory.

Example:
    >>> import fundamental as F
    >>> cf = F.canonical_form(F.models.grasp("soft_synergy_elastic", preload=False))
    >>> sorted(cf.names)[:2]
    ['controllable_internal_forces', 'controllable_object_displacements']
"""

from . import figures, manifold, models
from .analysis import coincidence, forces, manipulability, quality, synergies, tasks, taxonomy, verification
from .canonical import CanonicalForm, canonical_form, numeric_canonical_form
from .core.blocks import BlockSystem, Equation, Parameter, Variable
from .core.maps import NumericForm
from .core.params import random_params
from .errors import (
                     AccuracyWarning,
                     ConvergenceError,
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
from .robots.vsa import VariableStiffness
from .studies import examples
from .version import __version__


def sweep(design, **options):
    """Run a sweep on Dask and return its table: ``fundamental.sweeps.sweep`` (see there).

    Imported on first use: Dask and pandas load only when a sweep runs.

    Example:
        >>> import fundamental as F
        >>> from fundamental.sweeps import Design
        >>> table = F.sweep(Design("precision-tasks", grid={"n_s": (1, 2)}), scheduler="serial",
        ...                 progress=False)
        >>> table[["n_s", "dim_internal", "status"]].values.tolist()
        [[1.0, 1.0, 'ok'], [2.0, 2.0, 'ok']]
    """
    from .sweeps import sweep as run

    return run(design, **options)

def posture_blocks(model):
    """The blocks of a ``Grasp`` or a ``Stance`` as CasADi expressions of its posture, for
    ``codegen.generate(cf, kinematics=...)``: ``fundamental.robots.posture`` (see there).

    Example:
        >>> import fundamental as F
        >>> pb = F.posture_blocks(F.examples.load("precision-grasp"))
        >>> [i.name for i in pb.inputs], sorted(pb.blocks)
        (['q', 'object', 'f_0'], ['G', 'J', 'Q', 'U'])
    """
    from .robots.posture import posture_blocks as make

    return make(model)


__all__ = [
    "posture_blocks", "models", "canonical_form", "CanonicalForm", "NumericForm", "numeric_canonical_form", "random_params",
    "BlockSystem", "Variable", "Equation", "Parameter",
    "Grasp", "GraspContact", "Chain", "Joint", "revolute", "prismatic", "UrdfHand",
    "Humanoid", "HumanoidContact", "Stance", "examples", "manifold", "VariableStiffness",
    "tasks", "taxonomy", "manipulability", "quality", "synergies", "coincidence", "forces", "verification", "figures",
    "FundamentalError", "ConvergenceError", "InadmissibleInputs", "ModelError", "ParameterError", "SingularPivot", "NonFiniteResult",
    "AccuracyWarning", "sweep", "__version__",
]
