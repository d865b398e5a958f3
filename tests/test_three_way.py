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
import scipy.linalg as sl
from oracles import tolerance

import codegen
import fundamental as F
from fundamental.core import dense
from fundamental.core.algebra import BlockEvaluator
from fundamental.core.params import bind
from fundamental.core.tolerance import ACCURACY_RTOL, block_errors

SEED = int(os.environ.get("FUNDAMENTAL_SEED", "0"))
EPS = np.finfo(float).eps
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
    """M = -Phi_D^-1 Phi_I with 34 significant digits (mpmath), stacked (dependents by inputs):
    one LU in extended precision, then a solve per column."""
    sizes, arrays = bind(system, p)
    phi_d, phi_i, _, _ = dense.partition(system, BlockEvaluator(arrays, sizes), inputs)
    mpmath.mp.dps = 34
    lu, perm = mpmath.mp.LU_decomp(mpmath.matrix(phi_d.tolist()))
    cols = [mpmath.mp.U_solve(lu, mpmath.mp.L_solve(lu, mpmath.matrix((-phi_i[:, j]).tolist()), perm))
            for j in range(phi_i.shape[1])]
    return np.array([[float(c[i]) for c in cols] for i in range(phi_d.shape[0])])


SPLIT = 2.0**27 + 1  # Dekker's splitting: a = hi + lo, each half exactly multipliable


def _halves(a):
    t = SPLIT * a
    hi = t - (t - a)
    return hi, a - hi


def doubled_residual(a, x, b):
    """b - a x as if computed in twice the working precision: every product exact (Dekker's
    two-product), the sums compensated (Ogita, Rump and Oishi's Sum2)."""
    ah, al = _halves(a)
    xh, xl = _halves(x)
    s, comp = b.copy(), np.zeros_like(b)
    for k in range(a.shape[1]):
        p = np.outer(a[:, k], x[k])
        e = (((np.outer(ah[:, k], xh[k]) - p) + np.outer(ah[:, k], xl[k]) + np.outer(al[:, k], xh[k]))
             + np.outer(al[:, k], xl[k]))
        for t in (-p, -e):
            new = s + t
            z = new - s
            comp += (s - (new - z)) + (t - z)
            s = new
    return s + comp


def exact_maps(system, p, inputs):
    """M = -Phi_D^-1 Phi_I to the rounding of its doubles: an LU in double refined with residuals
    in doubled precision (each step gains what the condition number leaves, down to the last
    bit: checked against mpmath at condition 1e15); mpmath where refinement does not converge.
    Phi_D holds the parameters themselves (no product), so this is the exact map of the inputs."""
    sizes, arrays = bind(system, p)
    phi_d, phi_i, _, _ = dense.partition(system, BlockEvaluator(arrays, sizes), inputs)
    lu = sl.lu_factor(phi_d, check_finite=False)
    x, last = sl.lu_solve(lu, -phi_i), np.inf
    for _ in range(30):
        d = sl.lu_solve(lu, doubled_residual(phi_d, x, -phi_i))
        x = x + d
        size = np.linalg.norm(d) / max(np.linalg.norm(x), 1e-300)
        if size <= 2 * EPS:
            return x
        if not size < 0.5 * last:
            break
        last = size
    return mp_maps(system, p, inputs)


def c_error(cf, out, exact, n):
    """The relative error of instance n of a batch, every output taken together (stacked), the
    measure of the C's estimate (its header, Accuracy)."""
    got = np.vstack([np.hstack([out.map(o, i)[n] for i in cf.inputs]) for o in cf.outputs])
    return np.linalg.norm(got - exact) / np.linalg.norm(exact)


def c_block_errors(cf, out, exact, n):
    """Instance n of a batch against the stacked exact maps, per block as the header defines the
    estimate (Frobenius norm, a numerically zero block against the largest)."""
    want, got, r = {}, {}, 0
    for o in cf.outputs:
        rows, c = out.map(o, cf.inputs[0]).shape[1], 0
        for i in cf.inputs:
            cols = out.map(o, i).shape[2]
            want[o, i], got[o, i] = exact[r:r + rows, c:c + cols], out.map(o, i)[n]
            c += cols
        r += rows
    return block_errors(got, want)


SCALES = [(1e-6, 1e6), (1e6, 1e-6), (1e9, 1e-3), (1e-3, 1e9), (1.0, 1e12), (1e12, 1.0)]


# every scale on the fullest stack in the default run; the two other stacks at every scale in the slow
# tier (a C folder each: a minute of the default run's CPU)
@pytest.mark.parametrize("stack, preload", [("soft_synergy_elastic", True),
                                            pytest.param("soft_synergy_elastic", False, marks=pytest.mark.slow),
                                            pytest.param("elastic", True, marks=pytest.mark.slow)])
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
        # the C estimates its own error: within it, or status 5 (its estimate above ACCURACY_RTOL)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", F.AccuracyWarning)
            out = ev.batch({k: v[None] for k, v in p.items()})
        est = out.accuracy[0]
        assert (out.status[0] == 5) == (est > ACCURACY_RTOL) or out.status[0] not in (0, 5), (out.status[0], est)
        if out.status[0] == 0:
            assert c_error(cf, out, exact, 0) <= est, ("C", c_error(cf, out, exact, 0), est)


# -- the generated C's own estimate, at stiffness ratios up to 1e12 (and the hostile 1e15) ----------
def stiffness(rng, n, low, high, rotated):
    """An SPD stiffness of eigenvalues logspace(low, high) in random order, rotated or diagonal."""
    d = np.logspace(low, high, n)
    rng.shuffle(d)
    if not rotated:
        return np.diag(d)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    k = (q * d) @ q.T
    return (k + k.T) / 2


@lru_cache(maxsize=None)
def scaled_evaluator(stack, preload, folder):
    system, cf = derived("grasp", tuple(sorted(dict(levels=stack, preload=preload).items())))
    sizes = sizes_of(system, {"n_c": 6, "n_q": 5, "n_s": 2})
    out = codegen.generate(cf, sizes, outputs="all", name="own", out_dir=folder, command="test_three_way")
    return system, cf, sizes, codegen.load(out)


def run_c(ev, ps):
    """One batch of the instances ps; the status-5 warning is what is being tested, not noise."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", F.AccuracyWarning)
        return ev.batch({k: np.stack([p[k] for p in ps]) for k in ps[0]})


@pytest.mark.parametrize("rotated", [False, True], ids=["diagonal", "rotated"])
@pytest.mark.parametrize("stack, preload", [("soft_synergy_elastic", False), ("soft_synergy_elastic", True),
                                            ("elastic", True)])
def test_c_is_within_its_estimate_or_says_inaccurate(stack, preload, rotated, tmp_path):
    """The campaign's K_c of eigenvalues 1e-6 .. 1e9 (the C used to return 0 with errors of 1e-5),
    and ratios 1e0 .. 1e12: status 0 only within the estimate, status 5 exactly past ACCURACY_RTOL."""
    system, cf, sizes, ev = scaled_evaluator(stack, preload, tmp_path / "c")
    rng = np.random.default_rng([SEED, zlib.crc32(f"{stack}{preload}{rotated}".encode())])
    ps = []
    for low, high in [(-6, 9)] * 3 + [(-e / 2, e / 2) for e in (0, 3, 6, 9, 12)]:
        p = F.random_params(system, sizes, rng)
        p["K_c"] = stiffness(rng, p["K_c"].shape[0], low, high, rotated)
        ps.append(p)
    out = run_c(ev, ps)
    assert set(out.status.tolist()) <= {0, 1, 5}  # 1: a pivot below C_PIVOT_RTOL of the largest, refused
    for n, p in enumerate(ps):
        est = out.accuracy[n]
        if out.status[n] == 1:
            assert est == np.inf
            continue
        assert (out.status[n] == 5) == (est > ACCURACY_RTOL), (n, out.status[n], est)
        exact = exact_maps(system, p, cf.inputs)
        assert out.status[n] == 5 or c_error(cf, out, exact, n) <= est, (n, c_error(cf, out, exact, n), est)
        # and here (no block far smaller than the others) every block on its own
        worst = max(c_block_errors(cf, out, exact, n).values())
        assert out.status[n] == 5 or worst <= est, (n, worst, est)
        if out.status[n] == 5:
            assert f"instance {n}:" in out.problems[n] and np.all(np.isfinite(out.map(cf.outputs[0], cf.inputs[0])[n]))
    assert (out.status[:3] != 0).all() or not rotated  # rotated 1e-6 .. 1e9 is beyond six digits: flagged


def coverage(stack, preload, count, folder, seed):
    """(statuses, estimates, true errors, worst per-block errors) of ``count`` random instances at
    stiffness ratios 10^U(0, 12), K_c (and K_q half the time) diagonal or rotated."""
    system, cf, sizes, ev = scaled_evaluator(stack, preload, folder)
    rng = np.random.default_rng(seed)
    ps = []
    for _ in range(count):
        p = F.random_params(system, sizes, rng)
        for name in [k for k in (("K_c", "K_q") if rng.integers(2) else ("K_c",)) if k in p]:
            e = rng.uniform(0, 12)
            low = -rng.uniform(0, e)
            p[name] = stiffness(rng, p[name].shape[0], low, low + e, bool(rng.integers(2)))
        ps.append(p)
    out = run_c(ev, ps)
    exact = [exact_maps(system, p, cf.inputs) for p in ps]
    errors = np.array([c_error(cf, out, x, n) for n, x in enumerate(exact)])
    blocks = np.array([max(c_block_errors(cf, out, x, n).values()) for n, x in enumerate(exact)])
    return out.status, out.accuracy, errors, blocks


COVERAGE = [("soft_synergy_elastic", False), ("soft_synergy_elastic", True), ("elastic", True), ("rigid", True)]
PER_COVERAGE = 40  # 160 instances: a few seconds (the reference is a refined solve, not mpmath)


@pytest.mark.parametrize("stack, preload", COVERAGE)
def test_estimate_covers_the_true_error(stack, preload, tmp_path):
    """Over random instances at ratios 1e0 .. 1e12 the true error never exceeds the estimate where
    the status is 0 (benchmarks/accuracy.py --coverage counts it over many more)."""
    status, est, err, _ = coverage(stack, preload, PER_COVERAGE, tmp_path / "c",
                                   [SEED, zlib.crc32(f"coverage{stack}{preload}".encode())])
    ok = status == 0
    assert set(status.tolist()) <= {0, 1, 5}
    assert not np.any(err[ok] > est[ok]), (err[ok] / est[ok]).max()
    assert ok.sum() >= PER_COVERAGE // 4  # the estimate is not so pessimistic that it flags everything
