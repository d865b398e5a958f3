"""The thesis humanoid examples on TALOS (docs/theory/forces.md) against statics worked out by hand."""

from functools import lru_cache

import numpy as np
import pytest

import fundamental as F
from fundamental.cli import main
from fundamental.robots.humanoid import Humanoid
from fundamental.studies import locomanipulation as lm


@lru_cache(maxsize=None)
def talos():
    return Humanoid("talos")


@lru_cache(maxsize=None)
def feet_stance():
    return lm.slope_stance(talos())


def test_push_limits_against_statics():
    """Slipping: the feet's friction carries both pushes, 2 F = mu m g. Tipping: the weight's
    moment about the rear sole edge balances the pushes at hand height, 2 F h = m g (x_c - x_rear)."""
    h = talos()
    rows = {(r.mu, r.set): r for r in lm.push(h, mus=(0.1, 0.5))}
    W = h.mass * 9.81
    low, high = rows[0.1, "rigid"], rows[0.5, "rigid"]
    assert low.binding == "slipping" and np.isclose(low.force, 0.1 * W / 2, rtol=1e-3)
    st = lm.push_stance(h, 0.5)
    x_rear = st.points[:8, 0].min()
    z_hand = st.points[8:, 2].mean()
    assert high.binding == "tipping"
    assert np.isclose(high.force, W * (st.com[0] - x_rear) / (2 * z_hand), rtol=2e-3)


def test_a_push_at_a_friction_of_1e_9_says_how_accurate_it_is():
    """6-D soles at mu = 1e-9: the push is mu m g / 2 (slipping; it was 3.2 times that, 'optimal'),
    within the accuracy the result states; the estimate is above 1e-6 of it, so it is said."""
    h = talos()
    with pytest.warns(F.AccuracyWarning, match="estimated accurate to"):
        r, = lm.push(h, mus=(1e-9,), sets=("rigid",), feet="surface")
    closed = 1e-9 * h.mass * lm.G0 / 2
    assert r.binding == "slipping" and r.result.status == "inaccurate" and r.accuracy is not None
    assert abs(r.force - closed) <= max(r.accuracy, 1e-4 * closed)
    from fundamental.studies.humanoid_report import push_table

    assert "inaccurate" in push_table([r])


def test_compliance_aware_push_is_lower():
    for r in lm.push(talos(), mus=(0.2, 0.5), cone="inner"):
        if r.set == "compliant":
            rigid = next(x for x in lm.push(talos(), mus=(r.mu,), cone="inner", sets=("rigid",)))
            assert r.force < rigid.force
            # the push is realized by a joint-reference change: R_f q_r = f - f_0
            res = r.result
            st = lm.push_stance(talos(), r.mu)
            assert np.abs(res.f[-6:] - np.tile([r.force, 0, 0], 2)).max() < 1e-6 * r.force
            assert np.abs(st.G_b @ res.f - st.w_g).max() < 1e-6 * np.abs(st.w_g).max()


def test_a_torso_braced_on_a_wall_behind_pushes_harder_within_every_cone():
    """The wall takes the hands' reaction: the push is no longer tipping-bound; the optimum is in
    equilibrium and inside every friction cone (f is what the robot applies, -f.n >= 0)."""
    free, = lm.push(talos(), mus=(0.5,), sets=("rigid",))
    braced, = lm.push(talos(), mus=(0.5,), sets=("rigid",), extra=("torso",))
    assert free.binding == "tipping" and braced.binding == "slipping" and braced.force > 10 * free.force
    st = lm.push_stance(talos(), 0.5, extra=("torso",))
    f, scale = braced.result.f, np.abs(braced.result.f).max()
    assert np.abs(st.G_b @ f - st.w_g).max() < 1e-8 * scale
    normal = {}
    for c, s in zip(st.contacts, st.slices(), strict=True):
        n = np.asarray(c.normal, dtype=float)
        fn = -f[s] @ n
        assert fn >= -1e-6 * scale and np.linalg.norm(f[s] + fn * n) <= c.mu * fn + 1e-6 * scale
        normal[c.frame] = fn
    assert normal[talos().info["torso"]] > 0.5 * braced.force  # the wall carries the push


@pytest.mark.parametrize("mu", [0.3, 0.5, 0.8])
def test_slope_reaches_atan_mu_with_exact_cones(mu):
    assert abs(lm.steepest_slope(feet_stance(), mu) - np.degrees(np.arctan(mu))) < 2e-3


def test_a_slope_bisection_next_to_its_limit_gets_a_verdict_at_every_step():
    """Feet of mu 0.5 and 0.8: one bisection step lands 1e-3 degree from the limit, where
    Clarabel made no progress on the cones written in units of mu (the form as given still
    decides). The slope lies between the two feet's atan(mu), and is the same either way round."""
    st = feet_stance()
    one, other = lm.steepest_slope(st, 0.5, 0.8), lm.steepest_slope(st, 0.8, 0.5)
    assert np.degrees(np.arctan(0.5)) < one < np.degrees(np.arctan(0.8)) and abs(one - other) < 2e-3


def test_slope_with_an_inner_pyramid_and_without_recentring():
    st = feet_stance()
    assert abs(lm.steepest_slope(st, 0.5, cone="inner") - np.degrees(np.arctan(0.5 * np.cos(np.pi / 4)))) < 2e-3
    # with the CoM where the posture puts it, the robot tips before it slides
    tip = lm.steepest_slope(st, 0.8, recentre=False)
    assert tip < np.degrees(np.arctan(0.8)) - 10
    assert abs(lm.steepest_slope(st, 0.5, recentre=False) - tip) < 0.05


def test_different_friction_on_the_two_feet():
    st = feet_stance()
    grid = lm.slope_grid(st, (0.2, 0.6), (0.2, 0.6))
    lo, hi = np.degrees(np.arctan(0.2)), np.degrees(np.arctan(0.6))
    assert abs(grid[0, 0] - lo) < 2e-3 and abs(grid[1, 1] - hi) < 2e-3
    assert lo < grid[0, 1] < hi and abs(grid[0, 1] - grid[1, 0]) < 0.2


def test_gravity_wrench_matches_pinocchio_on_flat_ground():
    st = feet_stance()
    assert np.abs(lm.gravity_wrench(st, 0.0, recentre=False) - st.w_g).max() < 1e-10 * np.abs(st.w_g).max()


def test_internal_limb_contacts_lose_controllability():
    rows = {r.case: r for r in lm.controllability(talos())}
    for r in rows.values():
        assert r.rank_rigid < r.internal or r.case.startswith("feet (6-D")
    knee, base = rows["feet + hands + knee"], rows["feet + hands"]
    assert knee.n_c - base.n_c == 3 and knee.rank_rigid - base.rank_rigid < 3


def test_humanoid_cli(tmp_path, capsys):
    assert main(["humanoid", "push", "--mu", "0.1,0.5", "--cone", "exact", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| 0.1 | rigid | exact | 44.2" in out and "tipping" in out
    assert (tmp_path / "push.png").stat().st_size > 1000 and (tmp_path / "push.md").exists()
    assert main(["humanoid", "slope", "--mu", "0.5", "--cone", "exact", "--no-grid"]) == 0
    assert "| 0.5 | 26.57 | 26.56" in capsys.readouterr().out
    assert main(["humanoid", "controllability", "--out", str(tmp_path)]) == 2  # not empty: refused
    assert "--out" in capsys.readouterr().err
    assert main(["humanoid", "controllability", "--out", str(tmp_path / "ctrl")]) == 0
    assert "| feet + hands | 30 | 24 | 12 | 14 | 12 | 15 | 17 |" in capsys.readouterr().out
    # one stance from the command line: docs/theory/flme.md's TALOS ranks, equilibrium, derivatives
    assert main(["humanoid", "stance", "--contacts", "feet,hands"]) == 0
    out = capsys.readouterr().out
    assert "n_c = 30 force components" in out and "rank G_b = 6, n_c - 6 = 24, rank R_f = 14" in out
    eq = [float(x.split()[-1]) for x in out.split("(N, N m): ")[1].split("\n")[0].split(", ")]
    assert max(eq) < 1e-9
    assert float(out.split("finite differences: ")[1].split()[0]) < 1e-6
    assert main(["humanoid", "forces", "--contacts", "feet,hands", "--objective", "margin", "--cone", "exact"]) == 0
    rows = [r.split("|") for r in capsys.readouterr().out.splitlines() if r.startswith("| margin")]
    rigid, compliant = (float(next(r for r in rows if r[3].strip() == s)[5]) for s in ("rigid", "compliant"))
    assert compliant <= rigid
    assert main(["humanoid", "stance", "--contacts", "feet,wings"]) == 2
    assert "unknown ['wings']" in capsys.readouterr().err
    assert main(["humanoid", "push", "--mu", "0.2,-1"]) == 2
    assert "--mu: friction coefficients lie in (0, 10]" in capsys.readouterr().err


HOSTILE_MU = [float("nan"), float("inf"), True, 1 + 2j, "0.5", None, [], -1.0, 0.0, 1e308]


def test_slope_and_push_arguments_are_refused_by_name_before_any_solve():
    """Frictions are positive reals, tol_deg at least MIN_TOL_DEG (1e-300 looped for ever, then
    drove the solver past its accuracy), choices are names; all refused before a solver runs."""
    st = feet_stance()
    for value in HOSTILE_MU:
        with pytest.raises(F.ParameterError, match=r"^mu_left\b"):
            lm.steepest_slope(st, value)
        if value is not None:  # None: the right foot's friction is the left one's
            with pytest.raises(F.ParameterError, match=r"^mu_right\b"):
                lm.steepest_slope(st, 0.5, value)
        with pytest.raises(F.ParameterError, match=r"^mus\[0\]"):
            lm.push(talos(), mus=(value,))
    for value in (0.0, 1e-300, -1.0, float("nan"), True, "1e-3", 100.0):
        with pytest.raises(F.ParameterError, match=r"^tol_deg\b"):
            lm.steepest_slope(st, 0.5, tol_deg=value)
    for kw, name in ((dict(mus=()), "mus"), (dict(mus=0.5), "mus"), (dict(mus=[0.5] * 1001), "mus"),
                     (dict(sets="rigid"), "sets"), (dict(sets=("soft",)), "sets"), (dict(cone="round"), "cone"),
                     (dict(rtol=0.0), "rtol"), (dict(rtol=True), "rtol")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            lm.push(talos(), **kw)
    for kw, name in ((dict(theta=float("nan")), "theta"), (dict(theta=2.0), "theta"), (dict(theta=True), "theta"),
                     (dict(theta=0.1, heading="x"), "heading"), (dict(theta=0.1, recentre=1), "recentre")):
        with pytest.raises(F.ParameterError, match=rf"^{name}\b"):
            lm.gravity_wrench(st, **kw)
    with pytest.raises(F.ParameterError, match=r"^mus_left\b"):
        lm.slope_grid(st, "0.2", (0.2,))

