"""The equilibrium manifold of an example grasp, as reports: an equilibrium against the canonical
form's prediction, a continuation path with its events, a compliance regulation run, a planned
motion of the object (``fundamental manifold``; docs/theory/manifold.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import checks, figures
from ..errors import ModelError, ParameterError
from ..manifold import EquilibriumEquations, plan, regulate, solve, trace
from ..robots.hands import LOADS, rot_z
from . import examples

#: the longest an OMPL plan may search (seconds)
MAX_TIME_LIMIT = 3600.0


def grasp_for(name: str, synergies: bool = False, vsa: bool = False, load: str = "object"):
    """An example grasp for the manifold: its two-synergy variant, variable stiffness joints, the
    frame its reference load is fixed in."""
    if not isinstance(name, str) or name not in examples.VARIANTS:
        raise ModelError(f"unknown example {name!r} for the manifold; examples are {sorted(examples.VARIANTS)}")
    synergies, vsa = checks.flag(synergies, "synergies"), checks.flag(vsa, "vsa")
    load = checks.choice(load, "load", LOADS)
    kwargs = {"synergies": examples.VARIANTS[name]["two synergies"]["synergies"]} if synergies else {}
    grasp = examples.load(name, **kwargs)
    grasp.load = load
    grasp.__post_init__()  # the load is checked like every other field
    return examples.with_variable_stiffness(grasp) if vsa else grasp


def _vec(a) -> str:
    return "[" + ", ".join(f"{x: .6g}" for x in np.asarray(a, dtype=float).ravel()) + "]"


def _history(h) -> str:
    return ", ".join(f"{r:.1e}" for r in h)


def equilibrium_report(eqs: EquilibriumEquations, inputs: dict) -> str:
    """Newton's residuals, the equilibrium, and the canonical form's linear prediction of it."""
    eq = solve(eqs, inputs)
    ref = eqs.reference()
    z = eqs.coordinates(eq)
    x = eqs.input_vector(eq.inputs)
    lin = eqs.tangent(ref) @ x
    lines = [f"{eqs.grasp.name}: levels {eqs.grasp.levels}, load fixed in the {eqs.grasp.load} frame",
             f"unknowns {[n for n, _ in eqs.unknowns]}, inputs {[n for n, _ in eqs.inputs]}",
             "inputs (from the reference): " + "; ".join(f"{k} = {_vec(v)}" for k, v in eq.inputs.items()),
             f"Newton residual per iteration: {_history(eq.history)}",
             f"object displacement u = {_vec(eqs.displacement(eq))}",
             f"joint angles q = {_vec(eq.q)}",
             f"contact forces f = {_vec(eq.forces)}",
             f"FGM condition number {eq.condition:.3g}",
             f"linear prediction (canonical form at the reference) misses by {np.abs(z - lin).max():.3e} "
             f"(|step| = {np.abs(x).max():.3g}: second order in the step)"]
    return "\n".join(lines)


def path_report(eqs: EquilibriumEquations, target: dict, friction, out: Path | None) -> str:
    """A continuation to ``target`` and back: its steps, events and the return error."""
    path = trace(eqs, target, friction=friction)
    back = trace(eqs, {n: np.zeros(k) for n, k in eqs.inputs}, start=path.equilibria[-1], friction=friction) \
        if path.complete else None
    lines = [f"{eqs.grasp.name}: continuation to " + "; ".join(f"{k} = {_vec(v)}" for k, v in target.items()),
             f"status: {path.status}; {len(path.t) - 1} steps accepted, {path.steps_rejected} rejected",
             "events: " + ("; ".join(e.describe() for e in path.events) or "none")]
    if back is not None:
        err = np.abs(eqs.coordinates(back.equilibria[-1]) - eqs.coordinates(eqs.reference())).max()
        lines.append(f"retraced back to the start: {back.status}, within {err:.2e}")
    if out is not None:
        figures.manifold_path(eqs, path, friction, out / "path.png")
        lines.append(f"wrote {out / 'path.png'}")
    return "\n".join(lines)


def regulation_report(eqs: EquilibriumEquations, target, kind: str, entries, directions, friction,
                      out: Path | None) -> str:
    """A compliance regulation run: its error per step, the largest du, the controls reached."""
    run = regulate(eqs, target, kind=kind, entries=entries, directions=directions, friction=friction)
    last = run.equilibria[-1]
    lines = [f"{eqs.grasp.name}: compliance regulation ({kind}) towards {_vec(run.target)}",
             f"status: {run.status}" + (f" ({'; '.join(run.limits)})" if run.limits else ""),
             f"relative error per step: {_history(run.errors)}",
             f"largest object displacement on the way: {max(run.displacements):.2e}",
             f"reached {_vec(run.achieved)}",
             "controls at the end: " + "; ".join(f"{k} = {_vec(v)}" for k, v in last.inputs.items() if k != "w_e")]
    if out is not None:
        figures.manifold_regulation(eqs, run, out / "regulation.png")
        lines.append(f"wrote {out / 'regulation.png'}")
    return "\n".join(lines)


def goal_pose(eqs: EquilibriumEquations, rotate: float, move) -> np.ndarray:
    """The object's reference pose turned by ``rotate`` (about z) and moved by ``move`` (palm frame)."""
    rotate = checks.real_scalar(rotate, "rotate", low=-2 * np.pi, high=2 * np.pi)
    move = checks.real_array(move, "--move", ndim=1)
    if move.size != (2 if eqs.planar else 3) or np.abs(move).max() > checks.MAX_LENGTH:
        raise ParameterError(f"--move: {2 if eqs.planar else 3} values (palm frame), got {move.size}")
    g = eqs.pose_ref.copy()
    g[:3, :3] = rot_z(rotate) @ g[:3, :3]
    g[:move.size, 3] += move
    return g


def plan_report(eqs: EquilibriumEquations, goal: np.ndarray, friction, seed: int, time_limit: float,
                out: Path | None, constraint=None) -> str:
    """An OMPL plan to the goal pose: its states, residuals and friction margins (``constraint``:
    the planner's, ``manifold.plan``'s)."""
    seed = checks.seed(seed, "seed")
    time_limit = checks.positive(time_limit, "time_limit", high=MAX_TIME_LIMIT)
    res = plan(eqs, goal, friction=friction, seed=seed, time_limit=time_limit, constraint=constraint)
    lines = [f"{eqs.grasp.name}: planned motion of the object to u = {_vec(eqs.twist(eqs.pose_ref, goal))} "
             f"(body twist from the reference)",
             f"OMPL: {res.status} in {res.seconds:.2f} s (seed {seed}), {len(res.equilibria)} states",
             f"constraint: {'CasADi' if constraint is None else 'compiled ' + constraint.name}, every state verified "
             f"by the CasADi equations"]
    if res.equilibria:
        mid = res.equilibria[len(res.equilibria) // 2]
        lines += [f"largest equilibrium residual on the path {res.residuals.max():.2e} (tolerance {res.tolerance:.1e})",
                  f"midway: u = {_vec(eqs.displacement(mid))}, {eqs.command} = {_vec(mid.inputs[eqs.command])}",
                  f"smallest margin (friction cones, joint limits, stiffness range) {res.margins.min():.3g}"]
        if out is not None:
            figures.manifold_plan(eqs, res, out / "plan.png")
            lines.append(f"wrote {out / 'plan.png'}")
    return "\n".join(lines)
