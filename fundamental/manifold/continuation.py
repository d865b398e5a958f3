"""Continuation along the equilibrium manifold (docs/theory/manifold.md).

The inputs move along the segment from a start equilibrium's inputs to target ones,
t in [0, 1]. Each step predicts with the canonical form at the current equilibrium (the maps
M = -FGM^-1 B times the input step) and corrects with Newton at the new inputs. The step grows
after an easy correction and halves after a hard or failed one. Events on the way:

* ``singular``: the FGM's determinant changes sign or its condition passes ``CONDITION_EVENT``:
  the object's compliance pivot C_u loses rank (a fold of the manifold); or the corrector stops
  where dt/ds along the curve of equilibria has fallen below ``FOLD_RATIO`` of its start (the
  fold lies just ahead: the equilibria turn back there, so no step in t reaches past it);
* ``pull``: a contact's normal force becomes negative (the hand would pull the object);
* ``slip``: a contact's force leaves its friction cone (with ``friction`` given).

An event is located by linear interpolation of its indicator between the two equilibria it
falls between, and reported with the equilibrium there; the path goes on through pull and
slip events (the springs model holds; the contact would not) and stops at a singular one. A
contact already outside at the start (pulling, or outside its cone) is an event at t = 0 with
``at_start`` set and the indicator's (negative) value there: the path starts violating it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ConvergenceError, ParameterError
from .equations import Equilibrium, EquilibriumEquations
from .newton import check_equilibrium, condition, solve

CONDITION_EVENT = 1e10
FOLD_RATIO = 0.1
CORRECTOR_ITERATIONS = 8


@dataclass
class Event:
    """Something that happens on a path: ``kind`` (singular, pull, slip), where (the path
    parameter t), which contact (None for singular), the indicator's value there; ``at_start``:
    the contact is already outside its bound at the start (t = 0), not crossing it on the way."""
    kind: str
    t: float
    contact: int | None
    value: float
    equilibrium: Equilibrium = field(repr=False, default=None)
    at_start: bool = False

    def describe(self) -> str:
        """One line for the terminal."""
        where = f"contact {self.contact}" if self.contact is not None else "the FGM"
        already = "; already at the start" if self.at_start else ""
        return f"{self.kind} at t = {self.t:.4f} ({where}: {self.value:.3g}{already})"


@dataclass
class Path:
    """Equilibria along a path of inputs: parameters ``t``, the equilibria, their events and
    ``status`` (complete, or stopped: why)."""
    t: list
    equilibria: list
    events: list
    status: str
    steps_rejected: int = 0

    @property
    def complete(self) -> bool:
        """Whether the path reached t = 1."""
        return self.status == "complete"


#: the smallest step of the path parameter t in [0, 1] (a million steps cross it), and the most
#: steps (accepted or rejected) one trace takes: past them a path is reported stopped, not run on
MIN_STEP = 1e-6
MAX_STEPS = 20_000

def _indicators(eqs, eq, v, friction) -> dict:
    """The event indicators at an equilibrium: sign of det(FGM) and its condition, normal forces,
    friction margins (positive inside)."""
    (lu, piv), cond = condition(v["A"])
    swaps = np.count_nonzero(piv != np.arange(piv.size))
    out = {"det": float(np.prod(np.sign(np.diag(lu))) * (-1) ** swaps), "condition": float(cond)}
    out["pull"] = eqs.normal_forces(v["f"])
    out["slip"] = eqs.friction_margins(v["f"], friction) if friction is not None else np.zeros(0)
    return out


def _crossings(before, after) -> list:
    """(kind, contact, fraction) of every indicator that changes sign between two equilibria."""
    found = []
    if before["det"] != after["det"] or after["condition"] > CONDITION_EVENT >= before["condition"]:
        found.append(("singular", None, 1.0))
    for kind in ("pull", "slip"):
        for i, (a, b) in enumerate(zip(before[kind], after[kind], strict=True)):
            if a >= 0 > b:
                found.append((kind, i, a / (a - b)))
    return found


@arguments()
def trace(eqs: EquilibriumEquations, target: dict, start: Equilibrium | None = None, step: float = 0.1,
          min_step: float = 1e-4, max_step: float = 0.25, friction: float | None = None,
          tol: float | None = None) -> Path:
    """Follow the equilibria from ``start`` (default: the reference) as the inputs move linearly
    to ``target`` (variations from the reference, completed with the start's). A contact that
    pulls, or (with ``friction``) leaves its cone, already at the start is reported as an event
    at t = 0 (``Event.at_start``); others as they cross (the module's docstring).

    Raises:
        ParameterError: bad inputs, a start that is not an equilibrium, bad step sizes.
    """
    step, min_step, max_step = (checks.real_scalar(v, n, low=MIN_STEP, high=1.0)
                                for v, n in ((step, "step"), (min_step, "min_step"), (max_step, "max_step")))
    if not min_step <= step <= max_step:
        raise ParameterError(f"step: the steps must satisfy 0 < min_step <= step <= max_step <= 1, got {min_step}, "
                             f"{step}, {max_step}")
    if friction is not None:
        friction = checks.positive(friction, "friction")
    if tol is not None:
        tol = checks.positive(tol, "tol")
    if not isinstance(target, dict):
        raise ParameterError(f"target: expected a dict from input names to values, got {type(target).__name__}")
    start = start or eqs.reference()
    v = check_equilibrium(eqs, start, tol)
    x0 = eqs.input_vector(start.inputs)
    x1 = eqs.input_vector({**start.inputs, **target})
    eq, t, h = eqs.evaluated(start), 0.0, step
    path = Path([0.0], [eq], [], "complete")
    ind = _indicators(eqs, eq, v, friction)
    for kind in ("pull", "slip"):  # a bound the start already violates: no crossing would report it
        path.events += [Event(kind, 0.0, i, float(value), eq, at_start=True)
                        for i, value in enumerate(ind[kind]) if value < 0]
    while t < 1 - 1e-12:
        if len(path.t) + path.steps_rejected > MAX_STEPS:  # a bound on the work, whatever the steps
            path.status = f"stopped at t = {t:.4f}: more than {MAX_STEPS} steps"
            break
        h = min(h, 1 - t)
        nxt = _advance(eqs, eq, x0 + (t + h) * (x1 - x0), (x1 - x0) * h, tol)
        if nxt is None:
            path.steps_rejected += 1
            h /= 2
            if h < min_step:
                path.status = f"stopped at t = {t:.4f}: the corrector fails for steps down to {min_step}"
                _fold_ahead(eqs, path, eq, t, x1 - x0)
                break
            continue
        new, iterations = nxt
        v = eqs.evaluate(new)
        new_ind = _indicators(eqs, new, v, friction)
        stop = _events(eqs, path, eq, new, t, h, (ind, new_ind), (x0, x1), tol, friction)
        t, eq, ind = t + h, new, new_ind
        path.t.append(t)
        path.equilibria.append(eq)
        if stop:
            path.status = f"stopped at t = {t:.4f}: a singular point (the FGM loses rank)"
            break
        h = min(max_step, h * 1.5) if iterations <= 3 else h
    return path


def _advance(eqs, eq, x_new, dx, tol):
    """Predict with the canonical form's maps, correct with Newton; None when the corrector fails
    or moves farther than the prediction did (the step is too long for the linear model)."""
    M = eqs.tangent(eq)
    dz = M @ dx
    guess = eqs._step(eq, dz).with_inputs(**eqs.input_dict(x_new))  # a NaN step fails in the corrector
    try:
        new = solve(eqs, start=guess, tol=tol, max_iterations=CORRECTOR_ITERATIONS)
    except ConvergenceError:
        return None
    moved = np.linalg.norm(eqs.coordinates(new) - eqs.coordinates(guess))
    if moved > 0.5 * max(np.linalg.norm(dz), 1e-12):
        return None
    return new, len(new.history) - 1


def _speed(eqs, eq, dx) -> float:
    """dt/ds along the curve of equilibria (s its arc length in (z, t)): 1 / sqrt(1 + norm(dz/dt)^2)
    with FGM dz/dt = -B dx; it falls to zero at a fold, where the curve turns back in t."""
    v = eqs.evaluate(eq)
    dz = np.linalg.lstsq(v["A"], -v["B"] @ dx, rcond=None)[0]
    return float(1 / np.sqrt(1 + dz @ dz))


def _fold_ahead(eqs, path, eq, t, dx):
    """A stop where dt/ds has fallen below a tenth of its start: a singular point ahead, where
    C_u loses rank and the equilibria turn back."""
    start, here = _speed(eqs, path.equilibria[0], dx), _speed(eqs, eq, dx)
    if here < FOLD_RATIO * start:
        path.events.append(Event("singular", t, None, eq.condition, eq))
        path.status += (f" (a fold ahead: dt/ds fell from {start:.3g} to {here:.3g}, the FGM's condition rose to "
                        f"{eq.condition:.3g})")


def _events(eqs, path, eq, new, t, h, indicators, ends, tol, friction) -> bool:
    """Record the events between two equilibria; True when the path must stop (singular)."""
    stop, (x0, x1) = False, ends
    for kind, contact, fraction in _crossings(*indicators):
        if kind == "singular":
            path.events.append(Event(kind, t + h, None, indicators[1]["condition"], new))
            stop = True
            continue
        # secant iterations on the indicator, from the two equilibria that bracket its zero
        lo, hi = (t, indicators[0][kind][contact]), (t + h, indicators[1][kind][contact])
        at, located, value = t + fraction * h, new, hi[1]
        for _ in range(4):
            located = solve(eqs, start=eq.with_inputs(**eqs.input_dict(x0 + at * (x1 - x0))), tol=tol)
            value = _indicators(eqs, located, eqs.evaluate(located), friction)[kind][contact]
            if abs(value) <= 1e-9 * max(1.0, abs(lo[1])):
                break
            lo, hi = ((at, value), hi) if value > 0 else (lo, (at, value))
            at = lo[0] + lo[1] / (lo[1] - hi[1]) * (hi[0] - lo[0])
        path.events.append(Event(kind, at, contact, float(value), located))
    return stop
