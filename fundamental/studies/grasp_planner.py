"""A grasp planner: sample object poses around a nominal one, close the hand on each, rank the
grasps by a quality index (docs/theory/quality.md). Reproducible by its seed; progress on the
terminal (stderr)."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ..analysis import quality as Q
from ..core.tolerance import numeric_rank
from ..errors import FundamentalError, ParameterError
from ..robots.closing import close

SMALLER_IS_BETTER = {"uniformity"}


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


def plan_grasps(hand, obj, direction, samples: int = 20, seed: int = 0, index: str = "epsilon", mu: float = 0.5,
                facets: int = 8, spread: float = 0.01, turn: float = 0.3, progress: bool = True,
                grasp_options: dict | None = None, **close_options) -> list:
    """Sample ``samples`` object poses (the nominal pose moved by N(0, spread) per axis and turned by
    up to ``turn`` rad about a random axis), close ``hand`` along ``direction`` on each, build the
    grasps and rank them by ``index`` (``analysis.quality.INDICES``), best first; the rejected
    samples come last with their reason. The same seed gives the same ranking.

    Raises:
        ParameterError: an unknown index, a bad sample count, spread or turn.
    """
    if index not in Q.INDICES:
        raise ParameterError(f"unknown quality index {index!r}; indices are {list(Q.INDICES)}")
    if not (isinstance(samples, (int, np.integer)) and samples >= 1 and spread >= 0 and turn >= 0):
        raise ParameterError(f"planner: samples >= 1, spread >= 0, turn >= 0; got {samples}, {spread}, {turn}")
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
                        grasp_options or {}, close_options))
    sign = 1.0 if index in SMALLER_IS_BETTER else -1.0
    return sorted(out, key=lambda c: (not np.isfinite(c.quality), sign * c.quality if np.isfinite(c.quality) else 0,
                                      c.sample))


def _try(i, hand, obj, direction, index, mu, facets, grasp_options, close_options) -> Candidate:
    cand = Candidate(i, obj.pose)
    try:
        cand.closure = close(hand, obj, direction, **close_options)
        with warnings.catch_warnings():  # a rank-deficient G is refused below, in words
            warnings.simplefilter("ignore")
            cand.grasp = cand.closure.grasp(**grasp_options)
        G = cand.grasp.grasp_matrix()
        if numeric_rank(G) < G.shape[0]:
            cand.reason = (f"the {len(cand.closure.contacts)} contacts cannot balance every wrench (G has rank "
                           f"{numeric_rank(G)} < {G.shape[0]})")
            return cand
        cand.quality = float(Q.indices(cand.grasp, mu=mu, k=facets, which=[index])[index])
    except FundamentalError as e:  # this pose gives no grasp: say why, go on
        cand.reason = " ".join(str(e).split())
    return cand
