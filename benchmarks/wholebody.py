"""The whole-body closed forms on numbers, side by side in one run (medians): the humanoid with a
box (elastic joints, geometric terms, CoM), n_f = 10, n_h = 8, n_q = 9:

* ``cf.evaluate(p)``: every map from its closed form, word suffixes shared across the maps;
* the same with every word evaluated on its own (as before the suffixes were shared);
* the dense solve of the whole coefficient matrix (``numeric_canonical_form``).

    python benchmarks/wholebody.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import fundamental as F
from fundamental.core import algebra, derivation


class Unshared(algebra.BlockEvaluator):
    """Each word right to left from its last atom, nothing kept between words."""

    def _word(self, w):
        last = w[-1]
        acc = self.apply(last, np.eye(self.dim(last.shape[1]))) if self._solves(last) else self.atom(last)
        for a in reversed(w[:-1]):
            acc = self.apply(a, acc)
        return acc


def timed(f) -> float:
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    system = F.models.humanoid_with_box("elastic", geometric=True, com=True)
    cf = F.canonical_form(system, policies=["displacement_method"])
    p = F.random_params(system, {"n_f": 10, "n_h": 8, "n_q": 9}, np.random.default_rng(1))
    def unshared():
        derivation.BlockEvaluator = Unshared  # evaluate() looks the class up at each call
        try:
            return cf.evaluate(p, accuracy=False)
        finally:
            derivation.BlockEvaluator = algebra.BlockEvaluator

    a, b = cf.evaluate(p, accuracy=False), unshared()
    assert all(np.array_equal(a.map(*k), b.map(*k)) for k in a.pairs()), "sharing changed a bit"
    variants = {"cf.evaluate, suffixes shared": lambda: cf.evaluate(p, accuracy=False),
                "cf.evaluate, every word on its own": unshared,
                "dense solve (numeric_canonical_form)": lambda: F.numeric_canonical_form(system, p)}
    rounds = {k: [] for k in variants}
    for _ in range(args.repeat):
        for k, f in variants.items():
            rounds[k].append(timed(f))
    t = {k: statistics.median(v) for k, v in rounds.items()}
    base = t["cf.evaluate, suffixes shared"]
    print(f"humanoid with a box, {len(a.pairs())} maps; the same bits either way")
    for k, secs in t.items():
        print(f"  {k:40s} {secs * 1e3:9.1f} ms  {secs / base:6.2f}x shared")


if __name__ == "__main__":
    main()
