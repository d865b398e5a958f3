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
    status: str                 # optimal, infeasible, unbounded, inaccurate, failed (see ``ok``, ``estimated``)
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
    accuracy: float | None = None    # an estimate of the value's error (its units), where the solver gives one
    verified: bool = False           # the point satisfies its constraints (``verify``)

    @property
    def estimated(self) -> bool:
        """True when the point satisfies its constraints but the value's estimated error
        (``accuracy``) is above ``ACCURACY_RTOL`` of it: status ``inaccurate``, the value kept."""
        return self.status == "inaccurate" and self.verified and self.accuracy is not None

    @property
    def ok(self) -> bool:
        """True when the status is optimal: the point passed the check, and the value's estimated
        error (where the solver gives one) is within ``ACCURACY_RTOL`` of it."""
        return self.status == "optimal"

    def __str__(self):
        if not self.ok:
            return f"{self.set} set, {self.cone} cones, {self.objective}: {self.status} ({self.solver}) {self.detail}"
        return (f"{self.set} set, {self.cone} cones, {self.objective}: value {self.value:.6g}, smallest margin "
                f"{self.margin:.6g} N ({self.solver})")


def verify(res: ForceResult, fs, cons, need_margin=0.0) -> ForceResult:
    """Check the solver's point against the constraints it was given: the equalities to
    ``FEASIBILITY_RTOL`` of the force scale, every margin to that fraction of the force scale in
    its own unit (``Constraints.units``: a friction margin in units of mu, so that a point whose
    tangential forces exceed a cone of mu = 1e-9 by ten times its capacity is not passed)."""
    f = fs.f(res.z)
    scale = max(1.0, np.abs(f).max(), np.abs(fs.d).max() if fs.d.size else 0.0)
    eq = np.abs(fs.C @ res.z - fs.d).max() if fs.d.size else 0.0
    margins = cons.margins(f) if cons.G.size or cons.socs else np.zeros(0)
    margin = margins.min() if margins.size else np.inf
    short = ((need_margin - margins) / cons.unit).max() if margins.size else -np.inf  # below need, in units
    res.f, res.margin = f, float(margin)
    res.verified = bool(eq <= FEASIBILITY_RTOL * scale and short <= FEASIBILITY_RTOL * scale)
    if res.ok and not res.verified:
        res.status = "inaccurate"
        res.detail = (f"equality residual {eq:.2e}, smallest margin {margin:.2e}"
                      + (f" (a margin short by {short:.2e} of its unit)" if short > FEASIBILITY_RTOL * scale else ""))
    if res.ok and fs.E is not None:
        res.q_r = np.linalg.lstsq(fs.R_f, f - fs.a, rcond=None)[0]
    return res
