"""Contact-force optimization (docs/theory/forces.md): constraints as margins, force sets, solvers, the
barrier, and ``optimize`` over them."""

from .barrier import BARRIER_EPS, barrier, phi
from .constraints import CONES, Constraints, constraints, tangents, unit
from .optimize import OBJECTIVES, default_solver, optimize, reference_forces, side_by_side
from .result import ForceResult
from .sets import ForceSet, compliant_set, rigid_set, with_columns
from .tracking import ForceTracker, Tracked

__all__ = ["BARRIER_EPS", "barrier", "phi", "CONES", "OBJECTIVES", "Constraints", "constraints", "ForceSet", "rigid_set", "compliant_set",
           "with_columns", "ForceResult", "optimize", "default_solver", "reference_forces", "side_by_side",
           "tangents", "unit", "ForceTracker", "Tracked"]
