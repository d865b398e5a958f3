"""The FLME (docs/theory/flme.md) on the same core: canonical forms against the dense solve, the
rigid-joint closed form, invariants, and the command line."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracles import assert_blocks_close, tolerance

import fundamental as F
from fundamental.cli import main

VARIANTS = [(j, g, c) for j in ("elastic", "rigid") for g in (False, True) for c in (False, True)]
_cache = {}


def cf_of(joints, geometric, com):
    key = (joints, geometric, com)
    if key not in _cache:
        sys = F.models.humanoid(joints, geometric=geometric, com=com)
        _cache[key] = (sys, F.canonical_form(sys))
    return _cache[key]


@pytest.mark.parametrize("joints, geometric, com", VARIANTS)
@given(seed=st.integers(0, 10_000), n_c=st.integers(6, 14), n_q=st.integers(3, 12))
def test_flme_against_dense(joints, geometric, com, seed, n_c, n_q):
    sys, cf = cf_of(joints, geometric, com)
    p = F.random_params(sys, {"n_c": n_c, "n_q": n_q}, np.random.default_rng(seed))
    num, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], tolerance(sys, p))


def test_rigid_joints_without_geometric_terms_closed_form():
    """R_f = (I - K_c G_b^T (G_b K_c G_b^T)^{-1} G_b) K_c J: the rigid-hand formula, G -> G_b."""
    sys, cf = cf_of("rigid", False, True)
    assert "M[f, q] = (I - K_c G_b^T C_u G_b) K_c J" in cf.text()
    p = F.random_params(sys, {"n_c": 12, "n_q": 9}, np.random.default_rng(3))
    G, K, J = p["G_b"], p["K_c"], p["J"]
    R_f = (np.eye(12) - K @ G.T @ np.linalg.inv(G @ K @ G.T) @ G) @ K @ J
    num = cf.evaluate(p)
    assert np.allclose(num.named("controllable_contact_forces"), R_f)
    assert np.linalg.norm(G @ num.named("controllable_contact_forces")) < 1e-10 * np.linalg.norm(R_f)


def test_base_equilibrium_holds_with_geometric_terms():
    sys, cf = cf_of("elastic", True, True)
    p = F.random_params(sys, {"n_c": 12, "n_q": 9}, np.random.default_rng(4))
    num = cf.evaluate(p)
    residual = p["G_b"] @ num.map("f", "q_r") + p["Q_b"] @ num.map("q", "q_r") + p["U_b"] @ num.map("u", "q_r")
    assert np.abs(residual).max() < 1e-9 * np.abs(num.map("f", "q_r")).max()
    assert np.allclose(p["G_b"] @ num.map("f", "w_e") + p["Q_b"] @ num.map("q", "w_e") + p["U_b"] @ num.map("u", "w_e"),
                       np.eye(6))


def test_humanoid_cli(tmp_path, capsys):
    assert main(["derive", "humanoid", "--joints", "rigid", "--no-geometric"]) == 0
    assert "controllable_contact_forces R_f" in capsys.readouterr().out
    assert main(["compare", "humanoid", "--random", "2", "--sizes", "n_c=12,n_q=8"]) == 0
    assert main(["codegen", "humanoid", "--sizes", "n_c=12,n_q=8", "--out", str(tmp_path / "c"), "--name", "flme"]) == 0
    import subprocess
    r = subprocess.run(["make", "-s", "check"], cwd=tmp_path / "c", capture_output=True, text=True)
    assert r.returncode == 0 and "singular instance: return code 1 (expected 1)" in r.stdout, r.stdout + r.stderr
    assert main(["derive", "humanoid", "--levels", "rigid"]) == 2
    assert "options of the grasp model" in capsys.readouterr().err
    assert main(["derive", "grasp", "--joints", "rigid"]) == 2


def test_bad_humanoid_model():
    with pytest.raises(F.ModelError, match=r"joints must be 'elastic' or 'rigid'"):
        F.models.humanoid("soft")


@pytest.mark.parametrize("grasp_levels, joints", [("rigid", "rigid"), ("elastic", "elastic")])
def test_grasp_and_humanoid_blocks_coincide_symbolically(grasp_levels, joints):
    """docs/theory/flme.md: under G <-> G_b, with the signs of u and f flipped, the derived forms (the
    named intermediates' definitions and the maps) are the same expressions."""
    from fundamental.analysis.coincidence import coincide

    g = F.canonical_form(F.models.grasp(grasp_levels, preload=False))
    h = F.canonical_form(F.models.humanoid(joints, geometric=False, com=False))
    result = coincide(g, h)
    assert all(result.values()), result
    assert len(result) >= 5
    # a control: geometric terms break it
    hg = F.canonical_form(F.models.humanoid(joints, geometric=True, com=False))
    assert not all(coincide(g, hg).values())
