"""Planning on the equilibrium manifold with OMPL's constrained planning (docs/theory/manifold.md).

The planner works in ambient coordinates: the object pose in a chart (x, y, angle in the plane;
position and the rotation vector from the reference orientation in space), the joints and
synergies that are unknowns, and the controls (the command and the stiffness inputs). The
constraint is the equilibrium equations, its Jacobian the FGM times the chart's Jacobian beside
the controls' columns. OMPL's ``AtlasStateSpace`` (by default; ``ProjectedStateSpace`` on request)
covers the manifold with tangent charts and projects every sample and every interpolated state
onto it with its own Newton iteration, to the tolerance we set: on the precision grasp the atlas
planned in 0.1 to 0.4 s for twelve seeds out of twelve, the projected space timed out for two
of eight. A state is
valid when every contact force lies in its friction cone (normal force positive), the joints
within their limits and the stiffness inputs within their range. The goal is the equilibrium
that holds the object at the goal pose with the least change of the controls (``hold``).
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.params import check_values
from ..errors import ConvergenceError, ParameterError
from ..robots import kinematics as K
from ..robots.hands import rot_z
from .equations import Equilibrium, EquilibriumEquations
from .newton import _columns, check_equilibrium, check_pose, hold, tolerance

MAX_TIME = 86400.0  # seconds: a day; a longer plan is a hang


@dataclass
class PlannedPath:
    """A path of equilibria from OMPL: the equilibria, each state's equilibrium residual and
    smallest friction margin, the planner's status and the time it took."""
    equilibria: list
    residuals: np.ndarray
    margins: np.ndarray
    status: str
    seconds: float
    tolerance: float

    @property
    def solved(self) -> bool:
        """Whether OMPL found an exact solution."""
        return self.status == "Exact solution"


def _rodrigues(phi):
    import pinocchio as pin

    return pin.exp3(np.asarray(phi, dtype=float))


def _right_jacobian(phi) -> np.ndarray:
    import pinocchio as pin

    return pin.Jexp3(np.asarray(phi, dtype=float))


class _Chart:
    """Ambient coordinates of an equilibrium: pose chart, unknown joints and synergies, controls."""

    def __init__(self, eqs: EquilibriumEquations, controls: list, inputs: dict):
        self.eqs, self.cols, self.inputs = eqs, _columns(eqs, controls), inputs
        self.R_ref = eqs.pose_ref[:3, :3]
        self.n_z = eqs.n_unknowns - eqs.n_w
        self.dim = eqs.n_w + self.n_z + len(self.cols)
        self._last = None

    def encode(self, eq: Equilibrium) -> np.ndarray:
        eqs, g = self.eqs, eq.pose
        if eqs.planar:
            pose = [g[0, 3], g[1, 3], np.arctan2(g[1, 0], g[0, 0])]
        else:
            import pinocchio as pin

            pose = np.concatenate([g[:3, 3], pin.log3(self.R_ref.T @ g[:3, :3])])
        rest = [eq.q] if eqs.elastic_joints else []
        rest += [eq.sigma] if eqs.elastic_synergy else []
        x = eqs.input_vector(eq.inputs)
        return np.concatenate([pose, *rest, x[self.cols]])

    def decode(self, x) -> Equilibrium:
        eqs, x = self.eqs, np.asarray(x, dtype=float)
        if eqs.planar:
            pose = K.pose(rot_z(x[2]), [x[0], x[1], 0.0])
        else:
            pose = K.pose(self.R_ref @ _rodrigues(x[3:6]), x[:3])
        at = eqs.n_w
        q, sigma = eqs.q_ref.copy(), np.zeros(eqs.n_s)
        if eqs.elastic_joints:
            q, at = x[at:at + eqs.n_q], at + eqs.n_q
        if eqs.elastic_synergy:
            sigma, at = x[at:at + eqs.n_s], at + eqs.n_s
        v = eqs.input_vector(self.inputs)
        v[self.cols] = x[at:]
        return Equilibrium(pose, q, sigma, eqs.input_dict(v))

    def pose_jacobian(self, x) -> np.ndarray:
        """d(body twist)/d(chart coordinates) of the object."""
        if self.eqs.planar:
            c, s = np.cos(x[2]), np.sin(x[2])
            return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        R = self.R_ref @ _rodrigues(x[3:6])
        out = np.zeros((6, 6))
        out[:3, :3], out[3:, 3:] = R.T, _right_jacobian(x[3:6])
        return out

    def _values(self, x) -> dict:
        """The equations at x, kept for the next call: OMPL asks for the function and the
        Jacobian at the same point one after the other."""
        x = np.array(x, dtype=float)
        if self._last is None or not np.array_equal(self._last[0], x):
            self._last = (x, self.eqs._evaluate(self.decode(x)))  # a state OMPL made from the chart
        return self._last[1]

    def function(self, x):
        return self._values(x)["r"]

    def jacobian(self, x):
        v = self._values(x)
        n_w = self.eqs.n_w
        A = v["A"].copy()
        A[:, :n_w] = A[:, :n_w] @ self.pose_jacobian(x)
        return np.hstack([A, v["B"][:, self.cols]])


class _Validity:
    """Friction cones, joint limits and the stiffness range at a state."""

    def __init__(self, eqs, chart, friction, joint_limits):
        self.eqs, self.chart, self.friction = eqs, chart, friction
        self.limits = joint_limits

    def margin(self, eq: Equilibrium, forces=None) -> float:
        """The smallest margin (negative: invalid), in the forces' units for the cones."""
        f = self.eqs._evaluate(eq)["f"] if forces is None else forces
        parts = [self.eqs.normal_forces(f).min()]
        if self.friction is not None:
            parts.append(self.eqs.friction_margins(f, self.friction).min())
        if self.limits is not None:
            lo, hi = self.limits
            parts.append(min(np.min(eq.q - lo), np.min(hi - eq.q)))
        vsa = self.eqs.vsa
        if vsa is not None:
            p = vsa.p_ref + eq.inputs["p"]
            parts.append(min(np.min(p - vsa.lower), np.min(vsa.upper - p)))
        return float(min(parts))


@arguments()
def plan(eqs: EquilibriumEquations, goal_pose, start: Equilibrium | None = None, friction: float | None = None,
         joint_limits=None, controls=None, time_limit: float = 10.0, seed: int = 1, tol: float | None = None,
         delta: float = 0.05, manifold_space: str = "atlas") -> PlannedPath:
    """Plan a motion of the held object from ``start``'s pose to ``goal_pose`` (4 x 4, palm frame)
    through equilibria that keep the contact forces in their friction cones (``friction``),
    the joints within ``joint_limits`` ((lower, upper), each n_q) and the stiffness inputs in
    range. RRT-Connect on OMPL's atlas (``manifold_space="atlas"``) or projected
    (``"projected"``) state space, steps of ``delta``; the same ``seed`` gives the same path in
    a fresh process (OMPL seeds once per process). ``controls``: the inputs the planner moves
    (default the command; add ``p`` to move the stiffness inputs too); the others, the external
    wrench among them, stay at the start's.

    Raises:
        ParameterError: a bad goal, limits or tolerance; a start that is not an equilibrium or is
            invalid; a goal pose no equilibrium reaches, or whose equilibrium is invalid.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    goal_pose = check_pose(eqs, goal_pose, "goal_pose")
    time_limit = checks.positive(time_limit, "time_limit", high=MAX_TIME)
    delta = checks.real_scalar(delta, "delta", low=1e-6, high=1.0)  # OMPL refuses steps far below its tolerance
    if friction is not None:
        friction = checks.positive(friction, "friction")
    if tol is not None:
        tol = checks.positive(tol, "tol")
    if manifold_space not in ("atlas", "projected"):
        raise ParameterError(f"manifold_space: 'atlas' or 'projected', got {manifold_space!r}")
    seed = checks.count(seed, "seed", least=1, most=2**32 - 1)  # OMPL's seeds
    limits = _joint_limits(eqs, joint_limits)
    tol = tolerance(eqs, tol) * 100  # OMPL projects to this; ours converges well below it
    start = start or eqs.reference()
    check_equilibrium(eqs, start)
    controls = controls or [eqs.command]  # the stiffness inputs stay: they shape forces, not the motion
    chart = _Chart(eqs, controls, start.inputs)
    valid = _Validity(eqs, chart, friction, limits)
    if valid.margin(start) < 0:
        raise ParameterError(f"{eqs.grasp.name}: the start violates the friction cones, the joint limits or the "
                             f"stiffness range (smallest margin {valid.margin(start):.3g})")
    try:
        goal = hold(eqs, goal_pose, start, controls, keep_forces=True)
    except ConvergenceError as e:
        raise ParameterError(f"{eqs.grasp.name}: no equilibrium holds the object at the goal pose: {e}") from None
    if valid.margin(goal) < 0:
        raise ParameterError(f"{eqs.grasp.name}: at the goal pose the equilibrium violates the friction cones, the "
                             f"joint limits or the stiffness range (smallest margin {valid.margin(goal):.3g})")
    ou.setLogLevel(ou.LOG_WARN)
    _seed(ou, int(seed))
    a, b = chart.encode(start), chart.encode(goal)

    class Equilibria(ob.Constraint):
        def __init__(self):
            super().__init__(chart.dim, eqs.n_unknowns, tol)

        def function(self, x, out):
            out[:] = chart.function(x)

        def jacobian(self, x, out):
            out[:, :] = chart.jacobian(x)

    space = ob.RealVectorStateSpace(chart.dim)
    bounds = ob.RealVectorBounds(chart.dim)
    lo, hi = _bounds(eqs, chart, a, b, limits)
    for i in range(chart.dim):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    constraint = Equilibria()
    css = (ob.AtlasStateSpace if manifold_space == "atlas" else ob.ProjectedStateSpace)(space, constraint)
    css.setDelta(delta)
    csi = ob.ConstrainedSpaceInformation(css)
    setup = og.SimpleSetup(csi)
    setup.setStateValidityChecker(lambda s: valid.margin(chart.decode([s[i] for i in range(chart.dim)])) >= 0)
    s0, s1 = css.allocState(), css.allocState()
    s0.copy(a.tolist())
    s1.copy(b.tolist())
    if manifold_space == "atlas":
        css.anchorChart(s0)
        css.anchorChart(s1)
    setup.setStartAndGoalStates(s0, s1)
    planner = og.RRTConnect(csi)
    planner.setRange(float(1.5 * np.linalg.norm(b - a)))  # long extensions: the direct geodesic is tried early
    setup.setPlanner(planner)
    began = time.perf_counter()
    status = str(setup.solve(float(time_limit)))
    seconds = time.perf_counter() - began
    states = []
    if status == "Exact solution":
        setup.simplifySolution(1.0)
        path = setup.getSolutionPath()
        path.interpolate()
        states = [[path.getState(i)[j] for j in range(chart.dim)] for i in range(path.getStateCount())]
    del setup, planner, csi, css, constraint, space, s0, s1
    gc.collect()
    return _result(eqs, chart, valid, states, status, seconds, tol)


_SEEDED = []  # OMPL takes one seed per process, before its first random number


def _seed(ou, seed: int):
    """Seed OMPL's random numbers, which it allows once per process: a later plan continues the
    stream, so its path also depends on the plans before it in the process (a warning says so)."""
    import warnings

    if not _SEEDED:
        ou.RNG.setSeed(seed)
        _SEEDED.append(seed)
    else:
        warnings.warn(f"OMPL seeds its random numbers once per process (here with {_SEEDED[0]}): this plan continues "
                      f"that stream, so seed {seed} does not fix its path; plan in a fresh process (the command "
                      f"line does) to reproduce it", UserWarning, stacklevel=3)


def _result(eqs, chart, valid, states, status, seconds, tol) -> PlannedPath:
    """The path, each state's equations evaluated again; OMPL's "Exact solution" is reported only
    when every state is an equilibrium (residual within ``tol``) inside the cones and limits."""
    eqs_at = [eqs.evaluated(chart.decode(x)) for x in states]
    residuals = np.array([e.residual for e in eqs_at])
    margins = np.array([valid.margin(e, e.forces) for e in eqs_at])
    if status == "Exact solution":
        off = int(np.sum(~(residuals <= tol)))
        outside = int(np.sum(~(margins >= 0)))
        if off or outside or not states:
            status = (f"unverified: OMPL reported an exact solution, but of its {len(states)} states {off} have a "
                      f"residual above {tol:.1e} and {outside} leave the friction cones, joint limits or stiffness "
                      f"range")
    return PlannedPath(eqs_at, residuals, margins, status, seconds, tol)


def _joint_limits(eqs, joint_limits):
    if joint_limits is None:
        hand = eqs.grasp.hand
        model = getattr(hand, "model", None)
        if model is None:
            return None
        return np.asarray(model.lowerPositionLimit, dtype=float), np.asarray(model.upperPositionLimit, dtype=float)
    pair = isinstance(joint_limits, (list, tuple)) or (isinstance(joint_limits, np.ndarray) and joint_limits.ndim == 2)
    if not pair or len(joint_limits) != 2:
        raise ParameterError(f"joint_limits: expected (lower, upper) with {eqs.n_q} values each, got "
                             f"{type(joint_limits).__name__} {joint_limits!r:.60}")
    lo, hi = (checks.real_array(v, f"joint_limits {side}", shape=(eqs.n_q,))
              for v, side in zip(joint_limits, ("lower", "upper"), strict=True))
    for a, side in ((lo, "lower"), (hi, "upper")):
        check_values(f"joint_limits {side}", a, False)  # OMPL's box bounds: past the cap, no sample is finite
    if np.any(lo >= hi):
        raise ParameterError(f"joint_limits: lower < upper for every joint, got {lo.tolist()}, {hi.tolist()}")
    return lo, hi


def _bounds(eqs, chart, a, b, limits):
    """Box bounds of the ambient space: around start and goal for the pose and the controls,
    the joint limits for the joints, the stiffness range for p."""
    span = np.maximum(np.abs(b - a), 0.1)
    lo, hi = np.minimum(a, b) - 2 * span, np.maximum(a, b) + 2 * span
    at = eqs.n_w
    if eqs.elastic_joints and limits is not None:
        lo[at:at + eqs.n_q], hi[at:at + eqs.n_q] = limits
    p_cols = _columns(eqs, ["p"]) if eqs.vsa is not None else []
    moved = [k for k, c in enumerate(p_cols) if c in chart.cols]
    if moved:
        where = [eqs.n_unknowns + chart.cols.index(p_cols[k]) for k in moved]
        lo[where] = np.maximum(lo[where], (eqs.vsa.lower - eqs.vsa.p_ref)[moved])
        hi[where] = np.minimum(hi[where], (eqs.vsa.upper - eqs.vsa.p_ref)[moved])
    return lo, hi


__all__ = ["plan", "PlannedPath"]
