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
from ..errors import ConvergenceError, FundamentalError, NonFiniteResult, ParameterError
from ..robots import kinematics as K
from ..robots.hands import rot_z
from .constraint import check_constraint, default_constraint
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
    """Ambient coordinates of an equilibrium: pose chart, unknown joints and synergies, controls.
    A chart point sits in a constraint's point (``constraint``'s docstring) at ``index``; the
    other entries stay the start's (the joints of a rigid hand, the inputs the planner does not
    move)."""

    def __init__(self, eqs: EquilibriumEquations, controls: list, inputs: dict, constraint=None):
        self.eqs, self.cols, self.inputs = eqs, _columns(eqs, controls), inputs
        self.R_ref = eqs.pose_ref[:3, :3]
        self.n_z = eqs.n_unknowns - eqs.n_w
        self.dim = eqs.n_w + self.n_z + len(self.cols)
        self.constraint = constraint
        n_w, n_q, n_s = eqs.n_w, eqs.n_q, eqs.n_s
        at = n_w + n_q + n_s
        self.index = np.array([*range(n_w), *(range(n_w, n_w + n_q) if eqs.elastic_joints else ()),
                               *(range(n_w + n_q, at) if eqs.elastic_synergy else ()), *(at + c for c in self.cols)])
        self.base = np.concatenate([np.zeros(n_w), eqs.q_ref, np.zeros(n_s), eqs.input_vector(inputs)])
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

    def point(self, x) -> np.ndarray:
        """The constraint's point of chart coordinates x."""
        p = self.base.copy()
        p[self.index] = x
        return p

    def state(self, point) -> Equilibrium:
        """The state at a constraint's point (the pose by pinocchio's exp3)."""
        eqs, point = self.eqs, np.asarray(point, dtype=float)
        if eqs.planar:
            pose = K.pose(rot_z(point[2]), [point[0], point[1], 0.0])
        else:
            pose = K.pose(self.R_ref @ _rodrigues(point[3:6]), point[:3])
        n_w, n_q, n_s = eqs.n_w, eqs.n_q, eqs.n_s
        q = point[n_w:n_w + n_q].copy() if eqs.elastic_joints else eqs.q_ref.copy()
        sigma = point[n_w + n_q:n_w + n_q + n_s].copy() if eqs.elastic_synergy else np.zeros(n_s)
        return Equilibrium(pose, q, sigma, eqs.input_dict(point[n_w + n_q + n_s:]))

    def decode(self, x) -> Equilibrium:
        return self.state(self.point(x))

    def pose_jacobian(self, x) -> np.ndarray:
        """d(body twist)/d(chart coordinates) of the object."""
        if self.eqs.planar:
            c, s = np.cos(x[2]), np.sin(x[2])
            return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        R = self.R_ref @ _rodrigues(x[3:6])
        out = np.zeros((6, 6))
        out[:3, :3], out[3:, 3:] = R.T, _right_jacobian(x[3:6])
        return out

    def equations(self, point) -> tuple:
        """(r, dr/d(point), f) by the CasADi equations themselves (``EquilibriumEquations``) and
        pinocchio's chart: what an injected constraint is checked against."""
        eqs = self.eqs
        v = eqs._evaluate(self.state(point))
        n_w, n_q, n_s, n = eqs.n_w, eqs.n_q, eqs.n_s, eqs.n_unknowns
        cols, at = [v["A"][:, :n_w] @ self.pose_jacobian(point[:n_w])], n_w
        for elastic, k in ((eqs.elastic_joints, n_q), (eqs.elastic_synergy, n_s)):
            cols.append(v["A"][:, at:at + k] if elastic else np.zeros((n, k)))
            at += k if elastic else 0
        return v["r"], np.hstack([*cols, v["B"]]), v["f"]

    def _values(self, x) -> tuple:
        """The constraint at x, kept for the next call: OMPL asks for the function, the Jacobian
        and (the validity check) the forces at the same point one after the other."""
        x = np.array(x, dtype=float)
        if self._last is None or not np.array_equal(self._last[0], x):
            self._last = (x, self.constraint(self.point(x)))
        return self._last[1]

    def function(self, x):
        return self._values(x)[0]

    def jacobian(self, x):
        return self._values(x)[1][:, self.index]

    def forces(self, x):
        return self._values(x)[2]


class _Validity:
    """Friction cones, joint limits and the stiffness range at a state."""

    def __init__(self, eqs, chart, friction, joint_limits):
        self.eqs, self.chart, self.friction = eqs, chart, friction
        self.limits = joint_limits
        self.normals = eqs.normals()  # made once: each call builds the contact frames again

    def margin(self, eq: Equilibrium, forces=None) -> float:
        """The smallest margin (negative: invalid; NaN: not computed), in the forces' units for
        the cones."""
        f = self.eqs._evaluate(eq)["f"] if forces is None else forces
        return self._margin(eq.q, eq.inputs.get("p"), f)

    def at(self, x) -> bool:
        """Whether the state at chart coordinates x is valid, with the constraint's forces."""
        eqs, p = self.eqs, self.chart.point(x)
        q = p[eqs.n_w:eqs.n_w + eqs.n_q]
        inputs = p[eqs.n_w + eqs.n_q + eqs.n_s:]
        return bool(self._margin(q, inputs[-eqs.n_p:] if eqs.vsa is not None else None, self.chart.forces(x)) >= 0)

    def _margin(self, q, p, f) -> float:
        parts = []
        for rows, n in self.normals:
            fc = f[rows]
            fn = fc @ n
            parts.append(fn)
            if self.friction is not None:
                parts.append(self.friction * fn - np.linalg.norm(fc - fn * n) if len(rows) > 1 else fn)
        if self.limits is not None:
            lo, hi = self.limits
            parts += [np.min(q - lo), np.min(hi - q)]
        vsa = self.eqs.vsa
        if vsa is not None:
            p = vsa.p_ref + p
            parts += [np.min(p - vsa.lower), np.min(vsa.upper - p)]
        return float(np.min(parts))  # np.min: a NaN anywhere is the answer, never skipped


@arguments()
def plan(eqs: EquilibriumEquations, goal_pose, start: Equilibrium | None = None, friction: float | None = None,
         joint_limits=None, controls=None, time_limit: float = 10.0, seed: int = 1, tol: float | None = None,
         delta: float = 0.05, manifold_space: str = "atlas", constraint=None) -> PlannedPath:
    """Plan a motion of the held object from ``start``'s pose to ``goal_pose`` (4 x 4, palm frame)
    through equilibria that keep the contact forces in their friction cones (``friction``),
    the joints within ``joint_limits`` ((lower, upper), each n_q) and the stiffness inputs in
    range. RRT-Connect on OMPL's atlas (``manifold_space="atlas"``) or projected
    (``"projected"``) state space, steps of ``delta``; the same ``seed`` gives the same path in
    a fresh process (OMPL seeds once per process). ``controls``: the inputs the planner moves
    (default the command; add ``p`` to move the stiffness inputs too); the others, the external
    wrench among them, stay at the start's.

    ``constraint``: what OMPL evaluates the equations by, a ``manifold.constraint.Constraint``
    (point -> residual, Jacobian, forces; generated C, say: ``codegen.compile_function`` of
    ``manifold.constraint.chart_function(eqs)``); by default CasADi's virtual machine. It is
    checked against the CasADi equations at the start and at the goal before planning, and every
    state of the path is verified by them after: a state that fails is reported (``status``
    "unverified"), never passed.

    Raises:
        ParameterError: a bad goal, limits or tolerance; a start that is not an equilibrium or is
            invalid; a goal pose no equilibrium reaches, or whose equilibrium is invalid; a
            constraint that is not one, raises, or disagrees with the equations (named).
        NonFiniteResult: the constraint returned a non-finite value while planning.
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
    if constraint is not None:
        check_constraint(eqs, constraint, {}, None, 0.0)  # its kind only, before any work
    limits = _joint_limits(eqs, joint_limits)
    tol = tolerance(eqs, tol) * 100  # OMPL projects to this; ours converges well below it
    start = start or eqs.reference()
    check_equilibrium(eqs, start)
    controls = controls or [eqs.command]  # the stiffness inputs stay: they shape forces, not the motion
    chart = _Chart(eqs, controls, start.inputs)
    constraint = constraint if constraint is not None else default_constraint(eqs)
    a = chart.encode(start)
    check_constraint(eqs, constraint, {"the start": chart.point(a)}, chart.equations, tol)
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
    b = chart.encode(goal)
    chart.constraint = check_constraint(eqs, constraint, {"the goal": chart.point(b)}, chart.equations, tol)
    ou.setLogLevel(ou.LOG_WARN)
    _seed(ou, int(seed))
    guard = _Guard(constraint.name)
    states, status, seconds = _solve(ob, og, eqs, chart, valid, guard, (a, b, limits), tol, delta, manifold_space,
                                     time_limit)
    guard.raise_failure()
    return _result(eqs, chart, valid, states, status, seconds, tol)


class _Guard:
    """Catches what OMPL's callbacks raise (a constraint that fails, Ctrl-C) or return that is not
    finite: the first is kept, the planner told to stop (``stop``), and it is raised once OMPL
    has returned and released its objects; an exception must not unwind through OMPL's C++."""

    def __init__(self, name: str):
        self.name, self.failure = name, None

    def call(self, fn, *args):
        """fn(*args), or None after a failure (kept)."""
        if self.failure is not None:
            return None
        try:
            out = fn(*args)
        except BaseException as e:  # KeyboardInterrupt too: raised again after OMPL returns
            self.failure = e.with_traceback(None)  # its frames would keep OMPL's objects alive past the plan
            return None
        if isinstance(out, np.ndarray) and not np.all(np.isfinite(out)):
            self.failure = NonFiniteResult(f"constraint {self.name}: a non-finite value at a point the planner made "
                                           f"(its entries {np.flatnonzero(~np.isfinite(out))[:8].tolist()})")
            return None
        return out

    def stop(self) -> bool:
        """Whether the planner must stop (a failure kept). Ctrl-C here is kept too."""
        try:
            return self.failure is not None
        except BaseException as e:
            self.failure = e
            return True

    def raise_failure(self):
        """Raise the failure kept, if any: Ctrl-C as itself, the constraint's as named errors."""
        e = self.failure
        if e is None:
            return
        if isinstance(e, (KeyboardInterrupt, SystemExit, FundamentalError)):
            raise e
        raise ParameterError(f"constraint {self.name}: raised {type(e).__name__} while planning: {e}") from e


def _solve(ob, og, eqs, chart, valid, guard, ends, tol, delta, manifold_space, time_limit) -> tuple:
    """OMPL's RRT-Connect from a to b on the constrained space: (states, status, seconds)."""
    a, b, limits = ends

    class Equilibria(ob.Constraint):
        def __init__(self):
            super().__init__(chart.dim, eqs.n_unknowns, tol)

        def function(self, x, out):
            r = guard.call(chart.function, x)
            out[:] = np.nan if r is None else r  # NaN: OMPL's projection fails, and the planner stops

        def jacobian(self, x, out):
            J = guard.call(chart.jacobian, x)
            out[:, :] = np.nan if J is None else J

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
    setup.setStateValidityChecker(lambda s: bool(guard.call(valid.at, [s[i] for i in range(chart.dim)])))
    s0, s1 = css.allocState(), css.allocState()
    s0.copy(a.tolist())
    s1.copy(b.tolist())
    if manifold_space == "atlas":
        _anchor(css, (s0, s1), guard, eqs.grasp.name)
    setup.setStartAndGoalStates(s0, s1)
    planner = og.RRTConnect(csi)
    planner.setRange(float(1.5 * np.linalg.norm(b - a)))  # long extensions: the direct geodesic is tried early
    setup.setPlanner(planner)
    until = ob.plannerOrTerminationCondition(ob.timedPlannerTerminationCondition(float(time_limit)),
                                             ob.PlannerTerminationCondition(guard.stop))
    began = time.perf_counter()
    status = "Not solved" if guard.failure is not None else str(setup.solve(until))
    seconds = time.perf_counter() - began
    states = []
    if status == "Exact solution" and guard.failure is None:
        setup.simplifySolution(1.0)
        path = setup.getSolutionPath()
        path.interpolate()
        states = [[path.getState(i)[j] for j in range(chart.dim)] for i in range(path.getStateCount())]
    del setup, planner, csi, css, constraint, space, s0, s1, until
    gc.collect()
    return states, status, seconds


def _anchor(css, states, guard, name: str):
    """The atlas's charts at the start and the goal; OMPL's refusal (a failure of the constraint
    there, or a manifold degenerate there) kept by the guard, raised after OMPL's objects go."""
    try:
        for s in states:
            css.anchorChart(s)
    except RuntimeError as e:
        if guard.failure is None:
            guard.failure = ParameterError(f"{name}: OMPL cannot make a chart of the manifold at the start or the "
                                           f"goal ({str(e).split(': ', 1)[-1]})")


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
