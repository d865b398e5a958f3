"""Beyond the neighbourhood: the equilibrium manifold of a grasp (docs/theory/manifold.md).

``EquilibriumEquations(grasp)`` writes the nonlinear equilibrium equations; ``solve`` finds an
equilibrium by Newton's method with the FGM as its Jacobian; ``trace`` follows equilibria as
the inputs move (predictor: the canonical form; corrector: Newton), with events;
``regulate`` steers the commands and the stiffness inputs to a desired grasp compliance while
the object stays still; ``plan`` moves the object through equilibria with OMPL.
"""

from .continuation import Event, Path, trace
from .equations import Equilibrium, EquilibriumEquations
from .newton import hold, solve

__all__ = ["Equilibrium", "EquilibriumEquations", "solve", "hold", "trace", "Path", "Event"]
from .constraint import chart_function  # noqa: E402
from .planning import PlannedPath, plan  # noqa: E402
from .regulation import Regulation, regulate  # noqa: E402

__all__ += ["Regulation", "regulate", "plan", "PlannedPath", "chart_function"]
