"""A grasp planner: sample object poses around a nominal one, close the hand on each, rank the
grasps by a quality index (docs/theory/quality.md). Reproducible by its seed; progress on the
terminal (stderr)."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..analysis import quality as Q
from ..analysis.forces.constraints import MAX_FACETS
from ..checks import arguments
from ..core.tolerance import numeric_rank
from ..errors import FundamentalError, ParameterError
from ..robots.closing import GRASP_OPTIONS, close, closing_arguments, grasp_arguments
from ..robots.hands import ChainSet

SMALLER_IS_BETTER = {"uniformity"}
#: the most poses one plan samples (each closes the hand and builds a grasp: about 0.1 s)
MAX_SAMPLES = 10_000
#: the largest friction coefficient taken (a cone this wide is a half-space to 1e-6 rad)
MAX_MU = 1e6
CLOSE_OPTIONS = ("s_max", "steps", "link_radius", "tips", "tol", "palm")


def _options(given, known, what) -> dict:
    if given is None:
        return {}
    if not isinstance(given, dict):
        raise ParameterError(f"{what}: expected a dict of {list(known)}, got {type(given).__name__}")
    for key in given:
        checks.choice(key, what, known)
    return dict(given)


def _planner_arguments(samples, seed, index, mu, facets, spread, turn, progress) -> tuple:
    return (checks.count(samples, "samples", least=1, most=MAX_SAMPLES), checks.seed(seed, "seed"),
            checks.choice(index, "index", Q.INDICES), checks.positive(mu, "mu", high=MAX_MU),
            checks.count(facets, "facets", least=3, most=MAX_FACETS),
            checks.real_scalar(spread, "spread", low=0.0, high=checks.MAX_LENGTH),
            checks.real_scalar(turn, "turn", low=0.0, high=np.pi), checks.flag(progress, "progress"))


@dataclass
class Candidate:
    """A sampled grasp: its sample number, the object's pose, the closure, the grasp (None if the
    closure made no grasp), its quality and, if rejected, why."""
    sample: int
    pose: np.ndarray
    closure: object = None
    grasp: object = None
    quality: float = float("nan")
    reason: str = ""


def _turn(rng, max_angle: float) -> np.ndarray:
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    a = rng.uniform(0, max_angle)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * Kx + (1 - np.cos(a)) * Kx @ Kx


@arguments()
def plan_grasps(hand, obj, direction, samples: int = 20, seed: int = 0, index: str = "epsilon", mu: float = 0.5,
                facets: int = 8, spread: float = 0.01, turn: float = 0.3, progress: bool = True,
                grasp_options: dict | None = None, **close_options) -> list:
    """Sample ``samples`` object poses (the nominal pose moved by N(0, spread) per axis and turned by
    up to ``turn`` rad about a random axis), close ``hand`` along ``direction`` on each, build the
    grasps and rank them by ``index`` (``analysis.quality.INDICES``), best first; the rejected
    samples come last with their reason. The same seed gives the same ranking.

    Raises:
        ParameterError: an unknown index or option; a sample count outside 1..MAX_SAMPLES; a
            seed that is not an integer in [0, 2^63); mu, spread or turn out of range; facets
            outside 3..MAX_FACETS; any argument ``close`` or ``Closure.grasp`` refuses.
    """
    samples, seed, index, mu, facets, spread, turn, progress = _planner_arguments(
        samples, seed, index, mu, facets, spread, turn, progress)
    close_options = _options(close_options, CLOSE_OPTIONS, "close option")
    grasp_options = _options(grasp_options, GRASP_OPTIONS, "grasp_options")
    # every argument of every closing and grasp is checked here, once, not refused per sample
    hand, direction, *closing = closing_arguments(hand, obj, direction, **close_options)
    close_options = dict(zip(CLOSE_OPTIONS, closing, strict=True))
    grasp_options = dict(zip(GRASP_OPTIONS, grasp_arguments(hand, isinstance(hand, ChainSet) and hand.planar,
                                                            **grasp_options), strict=True))
    rng = np.random.default_rng(seed)
    out = []
    iterator = range(samples)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="grasp samples", unit="sample")
    for i in iterator:
        pose = obj.pose.copy()
        pose[:3, 3] = pose[:3, 3] + spread * rng.standard_normal(3)
        pose[:3, :3] = _turn(rng, turn) @ pose[:3, :3]
        out.append(_try(i, hand, dataclasses.replace(obj, pose=pose), direction, index, mu, facets,
                        grasp_options, close_options))
    sign = 1.0 if index in SMALLER_IS_BETTER else -1.0
    return sorted(out, key=lambda c: (not np.isfinite(c.quality), sign * c.quality if np.isfinite(c.quality) else 0,
                                      c.sample))


def _try(i, hand, obj, direction, index, mu, facets, grasp_options, close_options) -> Candidate:
    cand = Candidate(i, obj.pose)
    try:
        cand.closure = close(hand, obj, direction, **close_options)
        cand.pose = cand.closure.obj.pose  # the object as the closing held it (set down on a palm)
        with warnings.catch_warnings():  # a rank-deficient G is refused below, in words
            warnings.simplefilter("ignore")
            cand.grasp = cand.closure.grasp(**grasp_options)
        G = cand.grasp.grasp_matrix()
        if numeric_rank(G) < G.shape[0]:
            cand.reason = (f"the {len(cand.closure.contacts)} contacts cannot balance every wrench (G has rank "
                           f"{numeric_rank(G)} < {G.shape[0]})")
            return cand
        cand.quality = float(Q.indices(cand.grasp, mu=mu, k=facets, which=[index])[index])
        if not np.isfinite(cand.quality):  # uniformity at a singular H_O: ranked last, and said why
            cand.reason = (f"{index} is {cand.quality:g}: the joints cannot move the object in every direction "
                           f"(H_O loses rank)")
    except FundamentalError as e:  # this pose gives no grasp: say why, go on
        cand.reason = " ".join(str(e).split())
    return cand
