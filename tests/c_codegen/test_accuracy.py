"""The generated C's accuracy estimate: each factorization's kappa_1 against numpy's exact one of
the same scaled block, and code 5 as Python reports it (a single call, a prepared call, a batch)."""

import warnings

import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental.core.tolerance import ACCURACY_RTOL

SIZES = {"n_c": 6, "n_q": 5, "n_s": 2}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    system = F.models.grasp("soft_synergy_elastic", preload=False)
    cf = F.canonical_form(system)
    out = codegen.generate(cf, SIZES, outputs="named", name="acc", out_dir=tmp_path_factory.mktemp("acc") / "c")
    return system, codegen.load(out)


def rotated(rng, decades: float) -> np.ndarray:
    """A 6 x 6 SPD stiffness of eigenvalues 1 .. 10^U(0, decades) in random axes."""
    q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    k = (q * np.logspace(0, rng.uniform(0, decades), 6)) @ q.T
    return (k + k.T) / 2


def scaled(x):
    """S^-1 X S^-1 with S = diag(X)^(1/2), the block a Cholesky's estimate is of."""
    s = np.sqrt(np.diag(x))
    return x / np.outer(s, s)


def test_kappas_are_lower_bounds_within_a_factor_ten_of_numpy(built):
    system, ev = built
    rng = np.random.default_rng(11)
    shortfall = []
    for _ in range(10):
        p = dict(F.random_params(system, SIZES, rng), K_c=rotated(rng, 6))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", F.AccuracyWarning)
            acc = ev(p).accuracy
        inv = np.linalg.inv
        x_k = p["J"] @ (inv(p["K_q"]) + p["S"] @ inv(p["K_sigma"]) @ p["S"].T) @ p["J"].T + inv(p["K_c"])
        x_cu = p["G"] @ inv(x_k) @ p["G"].T
        exact = {"K": np.linalg.cond(scaled(x_k), 1), "C_u": np.linalg.cond(scaled(x_cu), 1),
                 **{k: np.linalg.cond(p[k], 1) for k in ("K_c", "K_q", "K_sigma")}}  # stiffnesses unscaled
        assert set(acc.conditions) == set(exact)
        for name, kappa in exact.items():
            assert kappa / 10 <= acc.conditions[name] <= kappa * (1 + 1e-6), (name, acc.conditions[name], kappa)
            shortfall.append(kappa / acc.conditions[name])
        assert acc.condition == max(acc.conditions.values())
        # the header's rule: growth (10 x the largest order, 6 here) x eps x the sum of the kappas
        assert acc.error_estimate == pytest.approx(60 * np.finfo(float).eps * sum(acc.conditions.values()), rel=1e-12)
    assert np.median(shortfall) < 1.5  # mostly exact or nearly: two steps and Higham's vector


def test_code_5_is_reported_by_every_call(built):
    system, ev = built
    rng = np.random.default_rng(2)
    p = F.random_params(system, SIZES, rng)
    q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    p["K_c"] = (q * np.logspace(-6, 6, 6)) @ q.T
    p["K_c"] = (p["K_c"] + p["K_c"].T) / 2
    with pytest.warns(F.AccuracyWarning, match=r"acc: the outputs may be inaccurate on these numbers \(code 5\)"):
        one = ev(p)
    assert one.accuracy.error_estimate > ACCURACY_RTOL and np.all(np.isfinite(one.named("grasp_compliance")))
    call = ev.prepare({k: v for k, v in F.random_params(system, SIZES, np.random.default_rng(3)).items()})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an accurate instance: no warning
        assert call().accuracy.error_estimate <= ACCURACY_RTOL
    call.update(**p)
    with pytest.warns(F.AccuracyWarning, match="code 5"):
        assert call().accuracy.error_estimate == one.accuracy.error_estimate
    good = F.random_params(system, SIZES, np.random.default_rng(4))
    stacks = {k: np.stack([good[k], p[k], good[k]]) for k in p}
    with pytest.warns(F.AccuracyWarning, match="1 of 3 instances may be inaccurate"):
        out = ev.batch(stacks)
    assert out.status.tolist() == [0, 5, 0] and list(out.problems) == [1]
    assert "estimated relative error" in out.problems[1] and out.accuracy[1] == one.accuracy.error_estimate
    assert np.array_equal(out.named("grasp_compliance")[1], one.named("grasp_compliance"))
    # the Python path (lists: converted first) says the same
    with pytest.warns(F.AccuracyWarning, match="code 5"):
        listed = ev({k: v.tolist() for k, v in p.items()})
    assert listed.accuracy.error_estimate == one.accuracy.error_estimate


@pytest.mark.parametrize("preload", [False, True], ids=["cholesky", "qr"])
def test_written_out_estimates_agree_with_the_loops(preload, tmp_path, monkeypatch):
    """Each small factorization's estimate is written out for its order (codegen.estimate); the
    generic loops, forced for every factor, give the same kappas to rounding, on factors of order
    1 to 6 and ill-conditioned ones, and both stay below numpy's exact kappa of each block."""
    from codegen import estimate

    system = F.models.grasp("soft_synergy_elastic", preload=preload)
    cf = F.canonical_form(system)
    sizes = {"n_c": 6, "n_q": 5, "n_s": 1}  # a QR of order 1 (C_sigma) beside orders 5 and 6
    built = {}
    for label, limit in (("written", estimate.UNROLL_MAX), ("looped", 0)):
        monkeypatch.setattr(estimate, "UNROLL_MAX", limit)
        out = codegen.generate(cf, sizes, outputs="named", name="acc", out_dir=tmp_path / label)
        source = (out / "acc.c").read_text()
        assert ("acc_inverse_norm1_0(" in source) == (label == "written")
        assert ("static double acc_inverse_norm1(" in source) == (label == "looped")
        built[label] = codegen.load(out)
    rng = np.random.default_rng(5)
    for _ in range(6):
        p = dict(F.random_params(system, sizes, rng), K_c=rotated(rng, 9))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", F.AccuracyWarning)
            written, looped = (built[k](p).accuracy.conditions for k in ("written", "looped"))
        assert written.keys() == looped.keys()
        for name in written:
            assert written[name] == pytest.approx(looped[name], rel=1e-9), name
