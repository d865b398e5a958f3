"""The generated C's range of input magnitudes: from C_MIN_MAGNITUDE to MAX_MAGNITUDE the maps of
a problem rescaled to other units are the rescaled maps (against the dense solve in the original
units); a nonzero input below the range is refused by name (one call, prepared call, batch), where
it used to give C_g 99% off with status 0."""

import numpy as np
import pytest

import codegen
import fundamental as F
from codegen.emit import C_MIN_MAGNITUDE
from fundamental.errors import ParameterError

SIZES = {"n_c": 9, "n_q": 5, "n_s": 2}
STIFF = {"K_c", "K_q", "K_sigma", "Q", "U", "Sigma"}  # scale as a stiffness: the maps C_g scale inversely


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    system = F.models.grasp("soft_synergy_elastic", preload=True)
    cf = F.canonical_form(system)
    ev = codegen.load(codegen.generate(cf, SIZES, name="units", out_dir=tmp_path_factory.mktemp("u") / "c"))
    p = F.random_params(system, SIZES, np.random.default_rng(2))
    return system, ev, p


def scaled(p, s):
    return {n: v * s if n in STIFF else v for n, v in p.items()}


@pytest.mark.parametrize("exponent", [-97, -60, 0, 60, 97])
def test_rescaled_units_give_rescaled_maps_within_the_range(built, exponent):
    system, ev, p = built
    want = F.numeric_canonical_form(system, p).named("grasp_compliance")
    s = 10.0 ** exponent
    got = ev(scaled(p, s)).named("grasp_compliance") * s
    assert np.abs(got - want).max() <= 1e-11 * np.abs(want).max()


def test_values_below_the_range_are_refused_by_name(built):
    _, ev, p = built
    tiny = scaled(p, 1e-110)
    with pytest.raises(ParameterError, match=r"K_c: value .* is below 1e-100 in magnitude: the generated C's products"):
        ev(tiny)
    call = ev.prepare(p)
    call.update(**tiny)
    with pytest.raises(ParameterError, match="below 1e-100"):
        call()
    stacks = {k: np.stack([p[k], tiny[k], p[k]]) for k in p}
    out = ev.batch(stacks)
    assert out.status.tolist() == [0, 4, 0] and "below 1e-100 in magnitude" in out.problems[1]
    zero_ok = dict(p, J=np.where(np.abs(p["J"]) < 0.1, 0.0, p["J"]))  # exact zeros are in range
    ev(zero_ok)
    assert C_MIN_MAGNITUDE == 1e-100
