"""The planner's constraint: the equilibrium equations in the planner's coordinates, as one
function a caller may hand in evaluated elsewhere (generated C, say: the command line builds
it with ``codegen``, which this layer does not import), checked before it is used
(docs/theory/manifold.md, "Planning on the manifold").

A *point* stacks the object pose in the chart (x, y, angle in the plane; the position and the
rotation vector phi from the reference orientation in space, R = R_0 exp(phi)), the joints q
(n_q), the synergies sigma (n_s) and the inputs (``EquilibriumEquations.inputs``, stacked): every
argument of the equations, whether the grasp's stack makes it an unknown or not. A constraint
maps a point to the residual r (``n_unknowns``), its Jacobian dr/d(point) (``n_unknowns`` x the
point's size) and the contact forces f (``n_f``); the planner takes the columns of its own
coordinates and the friction cones' forces from it.
"""

from __future__ import annotations

import re
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..checks import arguments
from ..errors import ParameterError
from .equations import EquilibriumEquations

SMALL_ANGLE = 1e-6  # rad^2: below it exp(phi) and its Jacobian are their series (an error of theta^6 / 5040)
AGREEMENT_RTOL = 1e-7  # a constraint's Jacobian and forces against the CasADi equations, relative to their size


@runtime_checkable
class Constraint(Protocol):
    """A point -> (r, jacobian, f) evaluator of the equilibrium equations (the module's docstring):
    ``name`` says which (the refusals name it), the call returns numpy arrays of the shapes there."""

    name: str

    def __call__(self, point: np.ndarray) -> tuple:
        """(r, dr/d(point), f) at ``point``."""


def point_size(eqs: EquilibriumEquations) -> int:
    """The size of a point: the pose chart, q, sigma and the stacked inputs."""
    return eqs.n_w + eqs.n_q + eqs.n_s + sum(k for _, k in eqs.inputs)


def function_name(eqs: EquilibriumEquations) -> str:
    """The name of the constraint's CasADi function (and of the C made from it): the grasp's,
    as an identifier, with its stack, so that another grasp's evaluator is named otherwise."""
    stem = re.sub(r"\W", "_", f"{eqs.grasp.name}_{eqs.stack}{'_vsa' if eqs.vsa else ''}")
    return f"equilibrium_chart_{stem}"


def _series(t2, exact, terms):
    """``exact(theta)`` away from zero, else its series in theta^2 (``terms``): theta is never
    taken of zero, whose derivative is not finite."""
    theta = ca.sqrt(ca.if_else(t2 < SMALL_ANGLE, 1.0, t2))
    return ca.if_else(t2 < SMALL_ANGLE, terms[0] + t2 * (terms[1] + t2 * terms[2]), exact(theta))


def exp_so3(phi):
    """R = exp(hat(phi)) and the right Jacobian J_r(phi) (exp(phi + d) = exp(phi) exp(J_r d)), in CasADi."""
    t2 = ca.dot(phi, phi)
    a = _series(t2, lambda t: ca.sin(t) / t, (1.0, -1.0 / 6, 1.0 / 120))
    b = _series(t2, lambda t: (1 - ca.cos(t)) / t**2, (0.5, -1.0 / 24, 1.0 / 720))
    c = _series(t2, lambda t: (t - ca.sin(t)) / t**3, (1.0 / 6, -1.0 / 120, 1.0 / 5040))
    W = ca.skew(phi)
    I3 = ca.DM.eye(3)
    return I3 + a * W + b * (W @ W), I3 - b * W + c * (W @ W)


def _pose(eqs: EquilibriumEquations, chart):
    """The object pose of the chart coordinates and d(body twist)/d(chart), in CasADi."""
    if eqs.planar:
        c, s = ca.cos(chart[2]), ca.sin(chart[2])
        R = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        H = ca.vertcat(ca.horzcat(R, ca.vertcat(chart[0], chart[1], 0)), ca.DM([[0, 0, 0, 1]]))
        return H, ca.vertcat(ca.horzcat(c, s, 0), ca.horzcat(-s, c, 0), ca.DM([[0, 0, 1]]))
    E, Jr = exp_so3(chart[3:6])
    R = ca.DM(eqs.pose_ref[:3, :3]) @ E
    H = ca.vertcat(ca.horzcat(R, chart[:3]), ca.DM([[0, 0, 0, 1]]))
    return H, ca.diagcat(R.T, Jr)


@arguments()
def chart_function(eqs: EquilibriumEquations) -> ca.Function:
    """The constraint as a CasADi function ``point -> (r, jacobian, f)`` (dense outputs), named by
    ``function_name``: the equations' residual at the point, its Jacobian from the FGM (the
    pose's columns through the chart's d(twist)/d(chart)), the input columns, and the forces."""
    n_w, n_q, n_s = eqs.n_w, eqs.n_q, eqs.n_s
    p = ca.SX.sym("point", point_size(eqs))
    H, P = _pose(eqs, p[:n_w])
    at, xs = n_w + n_q + n_s, []
    for _, k in eqs.inputs:
        xs.append(p[at:at + k])
        at += k
    r, A, B, f, *_ = eqs.function(H, p[n_w:n_w + n_q], p[n_w + n_q:n_w + n_q + n_s], *xs)
    cols = [A[:, :n_w] @ P]
    at = n_w
    for elastic, n in ((eqs.elastic_joints, n_q), (eqs.elastic_synergy, n_s)):
        cols.append(A[:, at:at + n] if elastic else ca.SX.zeros(eqs.n_unknowns, n))  # not unknowns: no column
        at += n if elastic else 0
    J = ca.densify(ca.horzcat(*cols, B))
    return ca.Function(function_name(eqs), [p], [ca.densify(r), J, ca.densify(f)], ["point"], ["r", "jacobian", "f"],
                       {"cse": True})


class CasadiConstraint:
    """The constraint by CasADi's virtual machine (``chart_function``): what the planner uses
    unless handed another."""

    def __init__(self, eqs: EquilibriumEquations):
        self.function = chart_function(eqs)
        self.name = self.function.name()

    def __call__(self, point):
        """(r, jacobian, f) at ``point``."""
        r, J, f = self.function(np.asarray(point, dtype=float))
        return r.full().ravel(), J.full(), f.full().ravel()


def check_constraint(eqs: EquilibriumEquations, constraint, points: dict, reference, tol: float):
    """``constraint`` if it is a ``Constraint`` that agrees with the CasADi equations at each of
    ``points`` (a label, "the start", -> a point): its outputs of the right shapes, finite, the
    residual within ``tol`` of ``reference(point)``'s (r, jacobian, f), the Jacobian and the
    forces within ``AGREEMENT_RTOL`` of theirs, relative to their largest entry.

    Raises:
        ParameterError: naming the constraint, the output and the point, with the shapes or the
            difference.
    """
    if not isinstance(constraint, Constraint) or not isinstance(getattr(constraint, "name", None), str):
        raise ParameterError(f"constraint: expected a callable point -> (r, jacobian, f) with a name "
                             f"(manifold.constraint.Constraint), got {type(constraint).__name__} {constraint!r:.60}")
    n, m = eqs.n_unknowns, point_size(eqs)
    shapes = {"r": (n,), "jacobian": (n, m), "f": (eqs.n_f,)}
    for where, point in points.items():
        got = _outputs(constraint, point, where, shapes)
        for key, a, b in zip(shapes, got, reference(point), strict=True):
            bound = tol if key == "r" else AGREEMENT_RTOL * max(np.abs(b).max(initial=0.0), 1.0)
            off = float(np.abs(a - b).max(initial=0.0))
            if not off <= bound:
                raise ParameterError(f"constraint {constraint.name}: its {key} disagrees with the equations of "
                                     f"{eqs.grasp.name} ({function_name(eqs)}) at {where} by {off:.3g} (tolerance "
                                     f"{bound:.1e}); an evaluator of another grasp, or a stale one: regenerate it")
    return constraint


def _outputs(constraint, point, where: str, shapes: dict) -> list:
    """The constraint's outputs at ``point`` as float arrays, checked for shape and finiteness."""
    try:
        got = constraint(point.copy())  # a copy: a constraint that writes into its argument harms nothing
    except Exception as e:  # any failure of a foreign callable is named, not raised raw
        raise ParameterError(f"constraint {constraint.name}: raised {type(e).__name__} at {where}: {e}") from None
    if not isinstance(got, (tuple, list)) or len(got) != 3:
        raise ParameterError(f"constraint {constraint.name}: expected (r, jacobian, f) at {where}, got "
                             f"{type(got).__name__}")
    out = []
    for (key, shape), a in zip(shapes.items(), got, strict=True):
        try:
            if np.iscomplexobj(a) or np.asarray(a).dtype == bool:  # numpy would drop the imaginary part silently
                raise TypeError
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"constraint {constraint.name}: its {key} at {where} is not real numbers "
                                 f"({type(a).__name__})") from None
        if a.shape != shape:
            raise ParameterError(f"constraint {constraint.name}: its {key} at {where} has shape {a.shape}, "
                                 f"expected {shape} for {constraint_sizes(shapes)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"constraint {constraint.name}: its {key} at {where} is not finite")
        out.append(a)
    return out


def constraint_sizes(shapes: dict) -> str:
    """The sizes a constraint's outputs need, in words."""
    (n,), (_, m), (n_f,) = shapes.values()
    return f"{n} unknowns, points of {m} values, {n_f} force components"


def default_constraint(eqs: EquilibriumEquations) -> CasadiConstraint:
    """The planner's default constraint, built once per equations (its function takes a third of
    a second at Allegro size)."""
    made = eqs.__dict__.get("_planner_constraint")
    if made is None:
        made = eqs.__dict__["_planner_constraint"] = CasadiConstraint(eqs)
    return made


__all__ = ["Constraint", "CasadiConstraint", "chart_function", "check_constraint", "point_size", "function_name", "default_constraint"]
