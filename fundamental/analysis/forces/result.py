"""What a force optimization returns, checked against the constraints it was given: a solver
that says "optimal" on a point that violates them gives status "inaccurate", never a silent
answer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.tolerance import FEASIBILITY_RTOL


@dataclass
class ForceResult:
    """The outcome of one optimization: status, the optimum (z, f), its value and smallest
    margin, and for a compliance-aware set the joint references q_r that realize it."""
    status: str                 # optimal, infeasible, unbounded, inaccurate, failed
    set: str
    cone: str
    objective: str
    solver: str
    z: np.ndarray | None = None
    f: np.ndarray | None = None
    margin: float | None = None
    value: float | None = None
    q_r: np.ndarray | None = None
    detail: str = ""
    duals: dict | None = None   # |multiplier| per constraint label: which limits bind
    solve_time: float | None = None  # the solver's own wall time (s), from its statistics

    @property
    def ok(self) -> bool:
        """True when the status is optimal (and the point passed the check)."""
        return self.status == "optimal"

    def __str__(self):
        if not self.ok:
            return f"{self.set} set, {self.cone} cones, {self.objective}: {self.status} ({self.solver}) {self.detail}"
        return (f"{self.set} set, {self.cone} cones, {self.objective}: value {self.value:.6g}, smallest margin "
                f"{self.margin:.6g} N ({self.solver})")


def verify(res: ForceResult, fs, cons, need_margin=0.0) -> ForceResult:
    """Check the solver's point against the constraints it was given."""
    f = fs.f(res.z)
    scale = max(1.0, np.abs(f).max(), np.abs(fs.d).max() if fs.d.size else 0.0)
    eq = np.abs(fs.C @ res.z - fs.d).max() if fs.d.size else 0.0
    margin = cons.margins(f).min() if cons.G.size or cons.socs else np.inf
    res.f, res.margin = f, float(margin)
    if res.ok and (eq > FEASIBILITY_RTOL * scale or margin < need_margin - FEASIBILITY_RTOL * scale):
        res.status = "inaccurate"
        res.detail = f"equality residual {eq:.2e}, smallest margin {margin:.2e}"
    if res.ok and fs.E is not None:
        res.q_r = np.linalg.lstsq(fs.R_f, f - fs.a, rcond=None)[0]
    return res
