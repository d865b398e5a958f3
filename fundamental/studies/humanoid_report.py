"""Tables and figures of the humanoid examples (``fundamental humanoid push|slope|controllability``).

Nothing is written unless an output directory is given; figures are PNG (matplotlib, Agg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import figures, files
from ..analysis.forces import side_by_side
from ..core.tolerance import numeric_rank
from . import locomanipulation as lm

DEFAULT_MUS = (0.1, 0.15, 0.2, 0.3, 0.5, 0.8)


def _out(out) -> Path | None:
    if out is None:
        return None
    return files.folder(out, "out")


# -- push ---------------------------------------------------------------------------------------
def push_table(rows) -> str:
    """The push results as a Markdown table."""
    lines = ["| foot mu | set | cones | push per hand (N) | binds | tipping limit (N) |", "|---|---|---|---|---|---|"]
    for r in rows:
        force = "-" if r.force is None else f"{r.force:.2f}" if r.accuracy is None else \
            f"{r.force:.3g} +- {r.accuracy:.1e} (inaccurate)"
        tip = f"{r.tipping_force:.2f}" if r.tipping_force is not None else "-"
        lines.append(f"| {r.mu:g} | {r.set} | {r.cone} | {force} | {r.binding} | {tip} |")
    return "\n".join(lines)


def push_report(robot, mus=DEFAULT_MUS, cones=("exact", "inner"), facets=4, out=None) -> str:
    """The push study's table (and, with ``out``, its Markdown and figure files)."""
    out = _out(out)  # the folder is checked (and made) before the work
    rows = [r for cone in cones for r in lm.push(robot, mus, cone, facets)]
    text = push_table(rows)
    rigid = {(r.mu, r.cone): r.force for r in rows if r.set == "rigid"}
    drops = [1 - r.force / rigid[r.mu, r.cone] for r in rows
             if r.set == "compliant" and r.force is not None and rigid.get((r.mu, r.cone))]
    if drops:
        text += (f"\n\ncompliance-aware push is {100 * min(drops):.0f}-{100 * max(drops):.0f}% below the "
                 f"rigid-body one")
    if out:
        files.write(out / "push.md", text + "\n")
        figures.push(rows, cones, out / "push.png")
        text += f"\n\nwrote {out / 'push.md'} and {out / 'push.png'}"
    return text


# -- slope --------------------------------------------------------------------------------------
def slope_report(robot, mus=DEFAULT_MUS, cones=("exact", "inner"), facets=4, out=None, grid=True) -> str:
    """The slope study's tables (and, with ``out``, its Markdown and figure files)."""
    out = _out(out)  # the folder is checked (and made) before the work
    stance = lm.slope_stance(robot)
    curves = {(cone, rc): [lm.steepest_slope(stance, mu, cone=cone, facets=facets, recentre=rc) for mu in mus]
              for cone in cones for rc in (True, False)}
    lines = ["| foot mu | atan(mu) | " + " | ".join(f"{c}{', CoM re-centred' if rc else ''}" for c, rc in curves)
             + " |", "|---" * (2 + len(curves)) + "|"]
    for i, mu in enumerate(mus):
        lines.append(f"| {mu:g} | {np.degrees(np.arctan(mu)):.2f} | "
                     + " | ".join(f"{v[i]:.2f}" for v in curves.values()) + " |")
    text = "steepest slope (degrees), robot facing uphill\n\n" + "\n".join(lines)
    table = lm.slope_grid(stance, mus, mus, cone=cones[0], facets=facets) if grid else None
    if table is not None:
        head = "| left \\ right | " + " | ".join(f"{m:g}" for m in mus) + " |"
        rows = [f"| {a:g} | " + " | ".join(f"{v:.2f}" for v in row) + " |" for a, row in zip(mus, table, strict=True)]
        text += (f"\n\ndifferent friction on the two feet ({cones[0]} cones, CoM re-centred):\n\n"
                 + "\n".join([head, "|---" * (len(mus) + 1) + "|"] + rows))
    if out:
        files.write(out / "slope.md", text + "\n")
        figures.slope(mus, curves, table, out / "slope.png")
        text += f"\n\nwrote {out / 'slope.md'} and {out / 'slope.png'}"
    return text


# -- one stance: its numbers and its optimal forces ---------------------------------------------
def stance_report(stance) -> str:
    """Sizes, the equilibrium at the reference, the geometric terms against finite differences,
    and the ranks of G_b and R_f."""
    res = stance.residuals()
    R_f = stance.canonical(com=False).map("f", "q_r")
    lines = [f"{len(stance.contacts)} contacts, n_c = {stance.n_c} force components, n_q = {stance.robot.n_q} joints",
             f"vertical reaction of the reference forces {-sum(stance.f0[s][2] for s in stance.slices()):.2f} N, "
             f"weight {stance.robot.mass * 9.81:.2f} N",
             "equilibrium at the reference (N, N m): " + ", ".join(f"{k} {v:.1e}" for k, v in res.items()),
             f"geometric and gravity terms against finite differences: {stance.derivative_error():.1e} (relative)",
             f"rank G_b = {numeric_rank(stance.G_b)}, n_c - 6 = {stance.n_c - 6}, rank R_f = {numeric_rank(R_f)}"]
    return "\n".join(lines)


#: the unit of each objective's value: the largest smallest margin (N), the squared norm of the
#: forces (N^2), the barrier's sum of 1/(2 s^2) over the margins s in N (N^-2)
OBJECTIVE_UNITS = {"margin": "N", "min_norm": "N^2", "barrier": "N^-2"}


def forces_report(stance, objectives=("margin", "min_norm", "barrier"), cones=("exact", "inner"), facets=4) -> str:
    """Rigid-body and compliance-aware optima side by side, per objective and cone model; the
    value's unit is the objective's (``OBJECTIVE_UNITS``)."""
    lines = ["| objective | cones | set | status | value | unit of the value | smallest margin (N) | solver "
             "| max abs q_r (rad) |", "|---|---|---|---|---|---|---|---|---|"]
    for objective in objectives:
        for cone in cones:
            for r in side_by_side(stance, objective, cone, facets).values():
                value = f"{r.value:.6g}" if r.value is not None else "-"
                margin = f"{r.margin:.4g}" if r.margin is not None else "-"
                q_r = f"{np.abs(r.q_r).max():.3g}" if r.q_r is not None else "-"
                lines.append(f"| {objective} | {r.cone} | {r.set} | {r.status} | {value} | {OBJECTIVE_UNITS[objective]} "
                             f"| {margin} | {r.solver} | {q_r} |")
    return "\n".join(lines)


# -- controllability ----------------------------------------------------------------------------
def controllability_report(robot, out=None) -> str:
    """The controllability table (and, with ``out``, its Markdown and figure files)."""
    out = _out(out)  # the folder is checked (and made) before the work
    rows = lm.controllability(robot)
    lines = ["| contacts | n_c: force components | n_c - 6 = dim ker G_b: internal forces "
             "| no geometric terms: rank R_f (steerable internal forces) "
             "| with geometric and gravity terms: rank R_f (force changes the joints can make) "
             "| of which internal: rank of R_f projected on ker G_b "
             "| forces and CoM: rank [R_f; R_g] | rank R_f + 3 (an independent CoM) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.case} | {r.n_c} | {r.internal} | {r.rank_rigid} | {r.rank_geometric} | "
                     f"{r.rank_internal} | {r.rank_with_com} | {r.expected_with_com} |")
    text = ("Contact-force controllability: how many independent directions the joint references q_r move the "
            "contact forces in (rank R_f, R_f = M[f, q_r]).\n"
            "Without geometric terms R_f lies in ker G_b (the forces stay in equilibrium with the same load), so "
            "rank R_f <= n_c - 6, and a rank below n_c - 6 means internal forces the joints cannot steer.\n"
            "With the geometric and gravity terms a change of posture also changes the load the base carries "
            "(G_b R_f != 0): rank R_f may exceed n_c - 6, and its internal part (projected on ker G_b) is what "
            "compares with n_c - 6. R_g = M[x_g, q_r] moves the centre of mass.\n\n" + "\n".join(lines))
    if out:
        files.write(out / "controllability.md", text + "\n")
        figures.controllability(rows, out / "controllability.png")
        text += f"\n\nwrote {out / 'controllability.md'} and {out / 'controllability.png'}"
    return text
