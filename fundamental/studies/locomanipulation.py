"""The thesis's humanoid examples (docs/theory/flme.md, forces.md) on a URDF humanoid (TALOS by default).

* ``push``: the largest force each hand can push a heavy (fixed) object with, forward, over
  the foot friction; which limit binds (tipping: a sole corner unloads; slipping: the foot
  friction cones); rigid-body and compliance-aware answers side by side.
* ``slope``: the steepest ground slope the robot stands on, over inclination and friction
  (different friction on the two feet included); gravity is rotated instead of the ground.
* ``controllability``: rank R_f against n_c - 6 for contact sets with feet, hands, a knee and
  the torso: contacts on internal limbs lose contact-force controllability.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import checks
from ..analysis import forces
from ..analysis.forces import optimize, unit
from ..core.tolerance import null_basis, numeric_rank
from ..errors import ConvergenceError, ParameterError
from ..robots.humanoid import Humanoid

G0 = 9.81
PUSH = np.array([1.0, 0.0, 0.0])  # the hands push the object forward (+x)
# Foot friction at which slipping no longer limits a push (rubber soles stay below 1). Above
# the slip limit the push still grows by ~0.1% per unit of mu: TALOS's half-sitting soles roll
# by 1.7 mrad (corners 0.1 mm off the floor plane), so friction adds a tiny righting moment.
RELAXED_MU = 1.0


# -- pushing ------------------------------------------------------------------------------------
@dataclass
class Push:
    mu: float
    set: str
    cone: str
    force: float | None          # per hand (N), None when infeasible
    binding: str                 # tipping, slipping, or the solver status
    result: forces.ForceResult
    tipping_force: float | None = None   # the push with friction relaxed: the tipping limit
    accuracy: float | None = None        # the push's estimated error (N) when above ACCURACY_RTOL of it, else None


def push_stance(robot: Humanoid, mu: float, hand_mu=0.5, feet="corners", extra=()):
    """Feet on flat ground with friction mu, both hands on the object (normal -x), and the
    ``extra`` standard contact sets of ``Humanoid.contact_set`` (knees, torso) as they are."""
    foot = robot.feet(feet, mu=mu)
    braces = robot.contact_set(list(extra)) if extra else []
    capped = robot.stance(foot + braces + robot.hands(mu=hand_mu, f_max=0.0))  # reference: hands touching, no force
    return robot.stance(foot + braces + robot.hands(mu=hand_mu), f0=capped.f0)


def _hand_rows(stance):
    """S_h (selects the hand components) and D (the push direction stacked per hand)."""
    hands = set(stance.robot.info["hands"])
    idx = [s for c, s in zip(stance.contacts, stance.slices(), strict=True) if c.frame in hands]
    S = np.zeros((3 * len(idx), stance.n_c))
    for k, s in enumerate(idx):
        S[3 * k:3 * k + 3, s] = np.eye(3)
    return S, np.tile(PUSH, len(idx))[:, None]


def push_set(stance, which: str) -> forces.ForceSet:
    """Z = [free force coordinates, F]: the hands' forces are F * PUSH exactly."""
    S, D = _hand_rows(stance)
    base = forces.rigid_set(stance) if which == "rigid" else forces.compliant_set(stance)
    # F moves no force by itself (a zero column); it is tied to the hands by S f = F D
    return forces.with_columns(base, np.zeros((stance.n_c, 1)), np.hstack([S @ base.B, -D]), -S @ base.a)


def _max_push(stance, which, cone, facets):
    fs = push_set(stance, which)
    c = np.zeros(fs.n_z)
    c[-1] = 1.0
    return optimize(fs, stance.contacts, cone=cone, facets=facets, linear=c)


def push(robot: Humanoid, mus=(0.1, 0.2, 0.3, 0.5, 0.8), cone="exact", facets=4, sets=("rigid", "compliant"),
         feet="corners", rtol=1e-3, extra=()) -> list:
    """The largest forward push per hand, over foot friction; ``extra`` contact sets (the torso
    against a wall behind, the knees against a support in front) brace the robot.

    A push whose estimated error is above ``ACCURACY_RTOL`` of it (at a foot friction near 1e-9,
    where the friction forces are a billionth of the load) keeps its value with the estimate in
    ``accuracy``; its optimization warns (``AccuracyWarning``) and its result says ``inaccurate``.

    Which limit binds is decided by relaxing friction (mu = max(RELAXED_MU, 2 mu) on the feet):
    if the push does not grow by more than ``rtol``, tipping binds (a sole edge unloads),
    otherwise slipping does. Multipliers are not used for this: at an unloaded corner the cone's apex
    makes them ambiguous, and a sole that is not exactly flat couples the two limits weakly.
    """
    mus = _frictions(mus, "mus")
    sets = _choices(sets, "sets", ("rigid", "compliant"))
    cone = checks.choice(cone, "cone", forces.CONES)
    rtol = checks.real_scalar(rtol, "rtol", low=0.0, high=1.0, low_open=True, high_open=True)
    out = []

    def usable(r):  # optimal, or a point within its constraints whose value is estimated less accurate
        return r.ok or r.estimated
    for mu in mus:
        stance = push_stance(robot, mu, feet=feet, extra=extra)
        loose = push_stance(robot, max(RELAXED_MU, 2 * mu), feet=feet, extra=extra)
        for which in sets:
            res = _max_push(stance, which, cone, facets)
            if not usable(res):
                out.append(Push(mu, which, res.cone, None, res.status, res))
                continue
            tip = _max_push(loose, which, cone, facets)
            binding = "slipping" if not usable(tip) or res.value < (1 - rtol) * tip.value else "tipping"
            out.append(Push(mu, which, res.cone, res.value, binding, res, tip.value if usable(tip) else None,
                            res.accuracy if res.estimated else None))
    return out


#: the most friction values one study sweeps (each a handful of conic solves)
MAX_FRICTIONS = 1000
#: the largest friction coefficient taken (a cone this wide is a half-space to 1e-6 rad)
MAX_MU = 1e6
#: bisections on the inclination: 60 halve 85 degrees to below 1e-16 degree
MAX_BISECTIONS = 60
#: the finest inclination tolerance: the conic solver decides feasibility to about 1e-8, and
#: closer to the limit it reports no progress instead of a verdict
MIN_TOL_DEG = 1e-6


def _friction(value, name: str) -> float:
    return checks.positive(value, name, high=MAX_MU)


def _frictions(values, name: str) -> list:
    if isinstance(values, (str, bytes)) or not isinstance(values, (list, tuple, np.ndarray)):
        raise ParameterError(f"{name}: expected a list of friction coefficients, got {type(values).__name__}")
    checks.count(len(values), f"{name}: the number of friction coefficients", least=1, most=MAX_FRICTIONS)
    return [_friction(v, f"{name}[{k}]") for k, v in enumerate(values)]


def _choices(values, name: str, known) -> list:
    if isinstance(values, str) or not isinstance(values, (list, tuple)) or not values:
        raise ParameterError(f"{name}: expected a non-empty list from {list(known)}, got {values!r}")
    return [checks.choice(v, name, known) for v in values]


# -- slope --------------------------------------------------------------------------------------
def gravity_wrench(stance, theta: float, recentre=True, heading=0.0) -> np.ndarray:
    """The gravity wrench on the base (base frame) on a slope of inclination theta, facing
    uphill along ``heading`` (rad, about z); with ``recentre`` the CoM is moved along gravity
    over the centre of the support, as a robot that leans into the slope would do."""
    theta = checks.real_scalar(theta, "theta", low=-np.pi / 2, high=np.pi / 2)
    heading = checks.real_scalar(heading, "heading", low=-2 * np.pi, high=2 * np.pi)
    recentre = checks.flag(recentre, "recentre")
    robot = stance.robot
    up = np.array([np.cos(heading), np.sin(heading), 0.0])
    g = G0 * (-np.sin(theta) * up - np.array([0, 0, np.cos(theta)]))
    F = robot.mass * g
    c = stance.com
    if recentre:
        centre = stance.points.mean(axis=0)
        gh = unit(g)
        c = centre + ((c - centre) @ gh) * gh
    R, p = stance.base_rotation, stance.base_position
    return np.concatenate([R.T @ F, R.T @ np.cross(c - p, F)])


def stands(stance, contacts, theta, cone="exact", facets=4, recentre=True) -> bool:
    fs = forces.rigid_set(stance, gravity_wrench(stance, theta, recentre))
    res = optimize(fs, contacts, "min_norm", cone, facets)
    if res.status not in ("optimal", "infeasible"):
        raise ConvergenceError(f"slope at {np.degrees(theta):.3f} deg: solver {res.solver} returned {res.status}")
    return res.ok


def slope_stance(robot: Humanoid, feet="corners"):
    """Both feet on the ground; the friction is set per query (``steepest_slope``)."""
    return robot.stance(robot.feet(feet))


def steepest_slope(stance, mu_left: float, mu_right: float | None = None, cone="exact", facets=4,
                   recentre=True, tol_deg=1e-3) -> float:
    """The steepest inclination (degrees) at which some contact force balances gravity, by
    bisection on the inclination (feasibility is monotone in it for a convex stance), to
    ``tol_deg`` (from ``MIN_TOL_DEG`` to 85).

    Raises:
        ParameterError: a friction that is not a positive real, an unknown cone, a tol_deg out
            of range.
        ConvergenceError: the solver gives no verdict at some inclination.
    """
    mu_left = _friction(mu_left, "mu_left")
    mu_right = mu_left if mu_right is None else _friction(mu_right, "mu_right")
    cone = checks.choice(cone, "cone", forces.CONES)
    tol_deg = checks.real_scalar(tol_deg, "tol_deg", low=MIN_TOL_DEG, high=85.0)
    left = stance.robot.info["feet"][0]
    contacts = [replace(c, mu=mu_left if c.frame == left else mu_right) for c in stance.contacts]
    lo, hi = 0.0, np.radians(85.0)
    if not stands(stance, contacts, lo, cone, facets, recentre):
        return 0.0
    for _ in range(MAX_BISECTIONS):  # bounded: a tol_deg below float spacing would never be met
        mid = 0.5 * (lo + hi)
        if not np.degrees(hi - lo) > tol_deg or not lo < mid < hi:
            break
        lo, hi = (mid, hi) if stands(stance, contacts, mid, cone, facets, recentre) else (lo, mid)
    return float(np.degrees(lo))


def slope_grid(stance, mus_left, mus_right, **kw) -> np.ndarray:
    """Steepest slope (degrees) for each (left, right) foot friction pair."""
    mus_left, mus_right = _frictions(mus_left, "mus_left"), _frictions(mus_right, "mus_right")
    return np.array([[steepest_slope(stance, a, b, **kw) for b in mus_right] for a in mus_left])


# -- contact-force controllability --------------------------------------------------------------
def contact_cases(robot: Humanoid) -> dict:
    """Contact sets of growing extent on internal limbs."""
    feet, hands = robot.feet("corners"), robot.hands()
    knee, torso = robot.knees()[0], robot.torso()
    return {"feet": feet, "feet + hands": feet + hands, "feet + hands + knee": feet + hands + [knee],
            "feet + hands + knee + torso": feet + hands + [knee, torso],
            "feet (6-D soles) + hands": robot.feet("surface") + hands}


@dataclass
class Controllability:
    case: str
    n_c: int
    internal: int          # n_c - 6: the dimension of ker G_b for full-rank G_b
    rank_rigid: int        # rank R_f, no geometric or gravity terms
    rank_geometric: int    # rank R_f with them (R_f may leave ker G_b: G_b R_f balances the change of load)
    rank_internal: int     # rank of R_f's projection on ker G_b with them: the steerable internal forces
    rank_with_com: int     # rank [R_f; M[x_g, q_r]] with them
    expected_with_com: int  # rank R_f + 3: what independent CoM directions would add


def controllability(robot: Humanoid, cases=None) -> list:
    """Rank R_f, with and without geometric terms and with the CoM, per contact set."""
    rows = []
    for name, contacts in (cases or contact_cases(robot)).items():
        stance = robot.stance(contacts)
        plain = stance.canonical(geometric=False, com=False).map("f", "q_r")
        cf = stance.canonical()
        R_f, R_g = cf.map("f", "q_r"), cf.map("x_g", "q_r")
        rk = numeric_rank(R_f)
        internal = null_basis(stance.G_b).T @ R_f  # coordinates of R_f's internal part in ker G_b
        rows.append(Controllability(name, stance.n_c, stance.n_c - 6, numeric_rank(plain), rk,
                                    numeric_rank(internal, scale=float(np.abs(R_f).max())),
                                    numeric_rank(np.vstack([R_f / np.abs(R_f).max(), R_g / np.abs(R_g).max()])), rk + 3))
    return rows


__all__ = ["push", "steepest_slope", "slope_grid", "controllability", "gravity_wrench"]
