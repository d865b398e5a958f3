"""Three ways to the same maps, on many random instances: the closed forms (cf.evaluate), the
dense solve, and the generated C (batch). Every grasp stack with and without preload, every FLME
variant and the humanoid with a box; at least 1000 instances per run. Each instance's maps agree
within a tolerance from the conditioning of Phi_D, or the path says it may be inaccurate.

Then an extended-precision check (mpmath, 34 digits) on badly scaled instances, stiffness ratios
up to 1e12: every path is within its own estimate of its error, or flagged.

Seeds are fixed in CI; ``FUNDAMENTAL_SEED=<n> python -m pytest tests/test_three_way.py`` runs
other instances (README, Tests).
"""

import os
import warnings
import zlib
from functools import lru_cache

import mpmath
import numpy as np
import pytest
from oracles import tolerance

import codegen
import fundamental as F
from fundamental.core import dense
from fundamental.core.algebra import BlockEvaluator
from fundamental.core.params import bind
from fundamental.core.tolerance import ACCURACY_RTOL, block_errors

SEED = int(os.environ.get("FUNDAMENTAL_SEED", "0"))
STACKS = ("rigid", "elastic", "hard_synergy", "soft_synergy", "soft_synergy_elastic", "adaptive_synergy")
CASES = ([("grasp", dict(levels=s, preload=p), {"n_c": 6, "n_q": 5, "n_s": 2}) for s in STACKS for p in (True, False)]
         + [("humanoid", dict(joints=j, geometric=g, com=c), {"n_c": 9, "n_q": 7})
            for j in ("elastic", "rigid") for g in (True, False) for c in (True, False)]
         + [("humanoid-box", dict(joints="elastic", geometric=False, com=True), {"n_f": 6, "n_h": 6, "n_q": 7}),
            ("humanoid-box", dict(joints="rigid", geometric=False, com=False), {"n_f": 6, "n_h": 6, "n_q": 7})])
PER_CASE = 50  # 22 cases: 1100 instances


@lru_cache(maxsize=None)
def derived(model, key):
    kwargs = dict(key)
    make = {"grasp": F.models.grasp, "humanoid": F.models.humanoid, "humanoid-box": F.models.humanoid_with_box}
    system = make[model](**kwargs)
    return system, F.canonical_form(system)


def sizes_of(system, sizes):
    used = {str(s) for s in system.size_symbols()}
    return {k: v for k, v in sizes.items() if k in used}


def test_the_run_covers_a_thousand_instances():
    assert len(CASES) * PER_CASE >= 1000


@pytest.mark.parametrize("model, kwargs, sizes", CASES, ids=[f"{m}-{'-'.join(map(str, k.values()))}" for m, k, _ in CASES])
def test_symbolic_dense_and_c_agree(model, kwargs, sizes, tmp_path):
    system, cf = derived(model, tuple(sorted(kwargs.items())))
    sizes = sizes_of(system, sizes)
    out = codegen.generate(cf, sizes, outputs="all", name="three", out_dir=tmp_path / "c", command="test_three_way")
    ev = codegen.load(out)
    rng = np.random.default_rng([SEED, zlib.crc32(repr((model, sorted(kwargs.items()))).encode())])
    ps = [F.random_params(system, sizes, rng) for _ in range(PER_CASE)]
    batch = ev.batch({k: np.stack([p[k] for p in ps]) for k in ps[0]})
    checked = 0
    for n, p in enumerate(ps):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", F.AccuracyWarning)
            ref = F.numeric_canonical_form(system, p)
            sym = cf.evaluate(p)
        # within the conditioning's tolerance or the paths' own error estimates (the C lowers the
        # closed forms: theirs is its), or flagged by a warning or a status
        flagged = bool(caught) or batch.status[n] != 0
        allowed = tolerance(system, p) + 10 * (sym.accuracy.error_estimate + ref.accuracy.error_estimate)
        want = {q: ref.map(*q) for q in ref.pairs()}
        worst = max(max(block_errors({q: sym.map(*q) for q in want}, want).values()),
                    max(block_errors({q: batch.map(*q)[n] for q in want}, want).values()))
        assert worst <= allowed or flagged, (n, worst, allowed)
        checked += 1
    assert checked == PER_CASE and (batch.status == 0).mean() > 0.9


# -- extended precision on badly scaled instances -----------------------------------------------
def mp_maps(system, p, inputs):
    """M = -Phi_D^-1 Phi_I with 34 significant digits (mpmath), stacked (dependents by inputs)."""
    sizes, arrays = bind(system, p)
    phi_d, phi_i, _, _ = dense.partition(system, BlockEvaluator(arrays, sizes), inputs)
    mpmath.mp.dps = 34
    a = mpmath.matrix(phi_d.tolist())
    cols = [mpmath.lu_solve(a, mpmath.matrix((-phi_i[:, j]).tolist())) for j in range(phi_i.shape[1])]
    return np.array([[float(c[i]) for c in cols] for i in range(phi_d.shape[0])])


SCALES = [(1e-6, 1e6), (1e6, 1e-6), (1e9, 1e-3), (1e-3, 1e9), (1.0, 1e12), (1e12, 1.0)]


@pytest.mark.parametrize("stack, preload", [("soft_synergy_elastic", True), ("soft_synergy_elastic", False),
                                            ("elastic", True)])
@pytest.mark.parametrize("k_c, k_q", SCALES)
def test_every_path_is_within_its_estimate_or_flagged(stack, preload, k_c, k_q, tmp_path):
    system, cf = derived("grasp", tuple(sorted(dict(levels=stack, preload=preload).items())))
    sizes = sizes_of(system, {"n_c": 6, "n_q": 5, "n_s": 2})
    ev = codegen.load(codegen.generate(cf, sizes, outputs="all", name="scaled", out_dir=tmp_path / "c", command="t"))
    for seed in range(2):
        p = F.random_params(system, sizes, np.random.default_rng([SEED, seed]))
        p["K_c"], p["K_q"] = k_c * p["K_c"], k_q * p["K_q"]
        exact = mp_maps(system, p, cf.inputs)
        norm = np.linalg.norm(exact)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", F.AccuracyWarning)
            forms = {"dense": lambda q=p: F.numeric_canonical_form(system, q), "closed forms": lambda q=p: cf.evaluate(q)}
            estimates = {}
            for name, run in forms.items():
                try:
                    form = run()
                except F.SingularPivot:
                    continue  # refused, by name: flagged
                err = np.linalg.norm(dense.stacked(form) - exact) / norm
                est = form.accuracy.error_estimate
                estimates[name] = est
                assert err <= 10 * est or est > ACCURACY_RTOL, (name, err, est)
        # the C lowers the closed forms with the same factorizations: their estimate is its own
        out = ev.batch({k: v[None] for k, v in p.items()})
        if out.status[0] == 0 and "closed forms" in estimates:
            got = np.vstack([np.hstack([out.map(o, i)[0] for i in cf.inputs]) for o in cf.outputs])
            err = np.linalg.norm(got - exact) / norm
            est = estimates["closed forms"]
            assert err <= 100 * est or est > ACCURACY_RTOL, ("C", err, est)
