"""Contact-force optimization (docs/theory/forces.md) against analytic cases and second solvers."""

from functools import lru_cache
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import minimize

import fundamental as F
from fundamental import forces
from fundamental.analysis.forces import solvers
from fundamental.core.tolerance import null_basis
from fundamental.robots.humanoid import Humanoid
from fundamental.robots.humanoid import HumanoidContact as Contact

W = 800.0  # weight on the synthetic stance (N)


def flat(mu=0.5, f_min=0.0, f_max=None, half=(0.1, 0.2)):
    """Four point contacts at the corners of a rectangle, the load W straight down through its
    centre: G_b f = [sum f_i; sum p_i x f_i] in world axes about the centre."""
    a, b = half
    pts = [np.array([sx * a, sy * b, 0.0]) for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    G = np.vstack([np.hstack([np.eye(3)] * 4),
                   np.hstack([np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]]) for p in pts])])
    contacts = [Contact("c", mu=mu, f_min=f_min, f_max=f_max, name=f"c{i}") for i in range(4)]
    st = SimpleNamespace(n_c=12, G_b=G, w_g=np.array([0, 0, -W, 0, 0, 0.0]), w_e0=np.zeros(6), contacts=contacts)
    return st, forces.rigid_set(st)


def pushing(mu):
    """Two feet (four corners each, friction mu) and two hands at the soles' height pushing an
    object forward with F each (the hands' forces F x exactly): no moment, nothing tips, and the
    feet's friction carries both pushes: the largest F is mu W / 2 (the normal forces sum to W)."""
    feet = [np.array([sx * 0.1, s * 0.1 + sy * 0.05, 0.0]) for s in (1, -1) for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    pts = feet + [np.array([0.4, 0.2, 0.0]), np.array([0.4, -0.2, 0.0])]
    G = np.vstack([np.hstack([np.eye(3)] * len(pts)),
                   np.hstack([np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]]) for p in pts])])
    contacts = [Contact("foot", mu=mu, name=f"c{i}") for i in range(8)] + \
               [Contact("hand", mu=0.5, normal=(-1.0, 0.0, 0.0), name=f"h{i}") for i in range(2)]
    st = SimpleNamespace(n_c=30, G_b=G, w_g=np.array([0, 0, -W, 0, 0, 0.0]), w_e0=np.zeros(6), contacts=contacts)
    base = forces.rigid_set(st)
    S = np.zeros((6, 30))
    S[:3, 24:27], S[3:, 27:] = np.eye(3), np.eye(3)
    fs = forces.with_columns(base, np.zeros((30, 1)), np.hstack([S @ base.B, -np.tile([1.0, 0, 0], 2)[:, None]]),
                             -S @ base.a)
    c = np.zeros(fs.n_z)
    c[-1] = 1.0
    return contacts, fs, c


@pytest.mark.parametrize("mu", [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.5, 1.0])
def test_the_largest_push_is_mu_w_over_2_at_any_friction_or_says_how_inaccurate(mu):
    """At mu = 1e-9 the push was 1.3 to 3 times mu W / 2, 'optimal': the solver's absolute
    tolerances are 1e-8 of the load, ten times the friction force. Each cone is now solved in
    units of mu: the push is mu W / 2 to 1e-6, or (where double precision runs out) inaccurate
    with an AccuracyWarning and an accuracy that bounds its actual error."""
    import warnings

    contacts, fs, c = pushing(mu)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = forces.optimize(fs, contacts, cone="exact", linear=c)
    flagged = [w for w in caught if issubclass(w.category, F.AccuracyWarning)]
    closed = mu * W / 2
    assert res.accuracy is not None and abs(res.value - closed) <= res.accuracy  # the estimate holds
    lam = -res.f[:24].reshape(8, 3)  # the ground's forces on the feet: inside the cones of mu, to 1e-6 of mu W
    assert np.all(np.linalg.norm(lam[:, :2], axis=1) <= mu * lam[:, 2] + 1e-6 * mu * W)
    if res.ok:
        assert abs(res.value - closed) <= 1e-6 * closed and res.accuracy <= 1e-6 * (closed + mu * W) and not flagged
    else:
        assert mu <= 1e-9 and res.status == "inaccurate" and res.estimated and flagged
        assert "estimated accurate to" in res.detail and abs(res.value - closed) <= 1e-4 * closed


def test_a_point_outside_a_tiny_cone_by_its_whole_capacity_is_not_verified():
    """The point that pushes at mu = 1e-6 put against the cones of mu = 1e-9: its friction forces
    are a thousand times the capacity, 1e-4 N, below 1e-6 of the load; judged in units of mu."""
    from fundamental.analysis.forces.constraints import constraints
    from fundamental.analysis.forces.result import ForceResult, verify

    contacts, fs, c = pushing(1e-6)
    wide = forces.optimize(fs, contacts, cone="exact", linear=c)
    tiny, _, _ = pushing(1e-9)
    res = verify(ForceResult("optimal", fs.name, "exact", "linear", "clarabel", z=wide.z, value=wide.value), fs,
                 constraints(tiny, fs.a.size, "exact"))
    assert wide.ok and res.status == "inaccurate" and "short by" in res.detail


@lru_cache(maxsize=None)
def talos_stance():
    h = Humanoid("talos")
    return h.stance(h.feet() + h.hands())


@pytest.mark.parametrize("solver", ["clarabel", "ipopt"])
def test_flat_min_norm_is_even_and_vertical(solver):
    st, fs = flat()
    res = forces.optimize(fs, st.contacts, "min_norm", "exact", solver=solver)
    assert res.ok
    assert np.allclose(res.f, np.tile([0, 0, -W / 4], 4), atol=1e-5 * W)


@pytest.mark.parametrize("mu", [0.3, 0.7, 1.5])
@pytest.mark.parametrize("cone, solver, factor", [
    ("exact", "clarabel", 1.0), ("outer", "highs", 1.0), ("inner", "highs", np.cos(np.pi / 4)),
    ("inner", "qpoases", np.cos(np.pi / 4)), ("inner", "clarabel", np.cos(np.pi / 4))])
def test_flat_largest_margin_closed_form(mu, cone, solver, factor):
    """Even vertical forces maximize the smallest margin: min(1, mu_k) W / 4."""
    st, fs = flat(mu)
    res = forces.optimize(fs, st.contacts, "margin", cone, 4, solver=solver)
    assert res.ok
    assert np.isclose(res.value, min(1.0, mu * factor) * W / 4, rtol=1e-6)
    assert np.isclose(res.margin, res.value, rtol=1e-6)


def test_flat_soft_fingers_torsion_margin():
    """Soft fingers add |m_n| <= gamma lambda_n: with gamma < mu the torsion margin binds."""
    st, fs = flat(mu=0.8)
    soft = [Contact("c", "soft_finger", mu=0.8, torsion=0.05, name=f"c{i}") for i in range(4)]
    G4 = np.zeros((6, 16))
    for i in range(4):  # the moment component about z adds to the yaw row
        G4[:, 4 * i:4 * i + 3] = st.G_b[:, 3 * i:3 * i + 3]
        G4[5, 4 * i + 3] = 1.0
    st4 = SimpleNamespace(n_c=16, G_b=G4, w_g=st.w_g, w_e0=np.zeros(6), contacts=soft)
    res = forces.optimize(forces.rigid_set(st4), soft, "margin", "exact")
    assert np.isclose(res.value, 0.05 * W / 4, rtol=1e-6)
    assert np.allclose(res.f[3::4], 0.0, atol=1e-6 * W)  # no torsion at the optimum


def test_flat_margin_with_an_upper_bound():
    st, fs = flat(mu=2.0, f_max=W / 4 + 40)
    res = forces.optimize(fs, st.contacts, "margin", "exact")
    assert np.isclose(res.value, 40.0, rtol=1e-6)  # f_max - lambda_n binds at even forces


def test_talos_two_flat_soles_two_solvers():
    """A flat two-foot stance with 6-D soles (friction, torsion, centre of pressure): Clarabel
    and Ipopt agree, and the soles carry the weight with their CoPs inside the soles."""
    h = Humanoid("talos")
    st = h.stance(h.feet("surface"))
    a = forces.optimize(forces.rigid_set(st), st.contacts, "min_norm", "exact", solver="clarabel")
    b = forces.optimize(forces.rigid_set(st), st.contacts, "min_norm", "exact", solver="ipopt")
    assert a.ok and b.ok and np.abs(a.f - b.f).max() < 1e-4 * np.abs(a.f).max()
    lam = -a.f.reshape(2, 6)
    assert np.isclose(lam[:, 2].sum(), h.mass * 9.81, rtol=1e-9)
    cop = np.stack([-lam[:, 4] / lam[:, 2], lam[:, 3] / lam[:, 2]], axis=1)  # about each sole's point
    assert np.all(np.abs(cop) <= np.array(h.info["foot"]) + 1e-9)


def test_exact_cones_two_solvers_at_talos():
    st = talos_stance()
    a = forces.optimize(forces.rigid_set(st), st.contacts, "min_norm", "exact", solver="clarabel")
    b = forces.optimize(forces.rigid_set(st), st.contacts, "min_norm", "exact", solver="ipopt")
    assert a.ok and b.ok
    assert np.abs(a.f - b.f).max() < 1e-4 * np.abs(a.f).max()


@pytest.mark.parametrize("objective, solvers", [("min_norm", ["daqp", "qpoases", "clarabel"]),
                                                ("margin", ["highs", "qpoases", "clarabel"])])
def test_pyramids_three_solvers_at_talos(objective, solvers):
    st = talos_stance()
    res = [forces.optimize(forces.rigid_set(st), st.contacts, objective, "inner", 4, solver=s) for s in solvers]
    assert all(r.ok for r in res)
    assert np.allclose([r.value for r in res], res[0].value, rtol=1e-6)


def test_barrier_against_quasi_newton():
    """The barrier's Newton minimizer against BFGS on the same V written in numpy."""
    st, fs = flat(mu=0.6, f_max=400.0)
    res = forces.optimize(fs, st.contacts, "barrier", "inner", 4)
    assert res.ok and res.margin > forces.BARRIER_EPS
    cons = forces.constraints(st.contacts, 12, "inner", 4)
    N = null_basis(fs.C)
    f_p = np.linalg.lstsq(fs.C, fs.d, rcond=None)[0]

    def V(y):
        s = cons.margins(f_p + N @ y)
        return np.sum(np.where(s > 0, 1 / (2 * np.maximum(s, 1e-9) ** 2), 1e12))
    ref = minimize(V, N.T @ (res.f - f_p) + 1.0, method="BFGS", options={"gtol": 1e-14, "maxiter": 5000})
    assert V(N.T @ (res.f - f_p)) <= ref.fun * (1 + 1e-6)
    assert np.isclose(V(N.T @ (res.f - f_p)), res.value, rtol=1e-9)


@pytest.mark.parametrize("objective, cone, solver", [
    ("min_norm", "exact", "clarabel"), ("min_norm", "inner", "daqp"), ("min_norm", "inner", "qpoases"),
    ("margin", "inner", "highs"), ("barrier", "exact", None)])
def test_infeasible_is_reported(objective, cone, solver):
    st, fs = flat(f_min=W / 2)  # four contacts cannot each carry half the weight
    res = forces.optimize(fs, st.contacts, objective, cone, 4, solver=solver)
    if objective == "margin":  # infeasible, with how far: the best smallest margin
        assert res.status == "infeasible" and not res.ok and res.value < 0 and res.margin < 0, res
    else:
        assert res.status == "infeasible" and not res.ok, res


def test_a_wrong_solver_answer_is_caught(monkeypatch):
    st, fs = flat()
    real = solvers._clarabel

    def wrong(*args):
        status, x, z, time = real(*args)
        return status, x + 1.0, z, time
    monkeypatch.setattr(solvers, "_clarabel", wrong)
    res = forces.optimize(fs, st.contacts, "min_norm", "exact")
    assert res.status == "inaccurate" and "equality residual" in res.detail


@pytest.mark.parametrize("objective, cone", [("margin", "exact"), ("margin", "inner"), ("barrier", "exact"),
                                             ("min_norm", "exact")])
def test_compliance_aware_never_beats_rigid(objective, cone):
    st = talos_stance()
    both = forces.side_by_side(st, objective, cone)
    r, c = both["rigid"], both["compliant"]
    assert r.ok and c.ok
    if objective == "min_norm":
        assert c.value >= r.value * (1 - 1e-7)
    elif objective == "margin":
        assert c.value <= r.value * (1 + 1e-7)
    else:
        assert c.margin <= r.margin * (1 + 1e-6) or c.value >= r.value
    # the joint-reference change realizes the optimum: R_f q_r = f - f_0
    fs = forces.compliant_set(st)
    assert np.abs(fs.R_f @ c.q_r - (c.f - st.f0)).max() < 1e-8 * np.abs(c.f).max()
    assert np.abs(st.G_b @ c.f - st.w_g).max() < 1e-8 * np.abs(st.w_g).max()


def test_bad_optimization_input():
    st, fs = flat()
    with pytest.raises(F.ParameterError, match="cone must be one of"):
        forces.optimize(fs, st.contacts, cone="round")
    with pytest.raises(F.ParameterError, match="facets must be an integer from 3 to 64"):
        forces.optimize(fs, st.contacts, cone="inner", facets=2)
    with pytest.raises(F.ParameterError, match="daqp needs a positive definite Hessian"):
        forces.optimize(fs, st.contacts, "margin", "inner", solver="daqp")
    with pytest.raises(F.ParameterError, match="exact cones need a conic solver"):
        forces.optimize(fs, st.contacts, "min_norm", "exact", solver="daqp")
    with pytest.raises(F.ParameterError, match="linear objective: expected 12 finite coefficients"):
        forces.optimize(fs, st.contacts, linear=np.ones(3))
    with pytest.raises(F.ParameterError, match="objective must be one of"):
        forces.optimize(fs, st.contacts, "max_volume")
    with pytest.raises(F.ParameterError, match="contact 'c0': friction coefficient mu must be positive"):
        Contact("c", mu=0.0, name="c0")  # refused where it is made
    broken = Contact("c", name="c0")
    object.__setattr__(broken, "mu", 0.0)  # past the frozen dataclass: the optimizer checks again
    with pytest.raises(F.ParameterError, match="contact 'c0': friction coefficient mu must be positive"):
        forces.optimize(fs, [broken] + st.contacts[1:])


def test_hostile_optimization_arguments_are_refused_not_raised_raw():
    """Unhashable or mistyped choices reached the cache (a TypeError) or numpy (a silent cast)."""
    st, fs = flat()
    for kw, pattern in ((dict(cone=["exact"]), "cone"), (dict(cone=None), "cone"),
                        (dict(cone="inner", facets=4.0), "^facets"),
                        (dict(cone="inner", facets=True), "^facets"),
                        (dict(objective=["margin"]), "^objective"),
                        (dict(solver=["clarabel"]), "^solver|unknown solver"),
                        (dict(linear=[True] + [0.0] * 11), "^linear objective: expected real numbers, got (the )?booleans?"),
                        (dict(linear=np.full(12, 1 + 2j)), "^linear objective: expected real numbers"),
                        (dict(linear="1"), "^linear objective")):
        with pytest.raises(F.ParameterError, match=pattern):
            forces.optimize(fs, st.contacts, **kw)
    for contacts in (None, "c", 3):
        with pytest.raises(F.ParameterError, match="^contacts"):
            forces.optimize(fs, contacts)
    for value in ("fs", None, {"a": 1}):
        with pytest.raises(F.ParameterError, match="^fs: expected a ForceSet"):
            forces.optimize(value, st.contacts)
    boolean = forces.ForceSet("b", fs.a.astype(bool), fs.B, fs.C, fs.d)
    with pytest.raises(F.ParameterError, match=r"^force set 'b': a: expected real numbers, got booleans"):
        forces.optimize(boolean, st.contacts)


@pytest.mark.parametrize("load", [1.0, 10.0, 100.0, 1000.0])
def test_cones_and_pyramids_agree_on_feasibility_at_any_load(load):
    """The same verdict from the inner pyramid, the exact cone and the outer pyramid at 1x to
    1000x the weight (feasible: the load is vertical), and with twice what friction can carry
    sideways (infeasible, with a negative best margin): the problem is solved in its own scale."""
    st = talos_feet()
    fs = forces.rigid_set(st, st.w_g * load)
    ok = {cone: forces.optimize(fs, st.contacts, "min_norm", cone).ok for cone in ("outer", "exact", "inner")}
    assert ok == {"outer": True, "exact": True, "inner": True}, ok
    weight = -st.w_g[2] * load
    side = forces.rigid_set(st, st.w_g * load + np.array([0.0, 2 * 0.5 * weight, 0, 0, 0, 0]))  # twice mu W
    res = {cone: forces.optimize(side, st.contacts, "margin", cone) for cone in ("outer", "exact", "inner")}
    assert all(r.status == "infeasible" and r.value < 0 for r in res.values()), res


def test_ipopt_solves_the_default_margin_problem_as_clarabel_does():
    st = talos_stance()
    a = forces.optimize(forces.rigid_set(st), st.contacts, "margin", "exact", solver="clarabel")
    b = forces.optimize(forces.rigid_set(st), st.contacts, "margin", "exact", solver="ipopt")
    assert a.ok and b.ok and np.isclose(a.value, b.value, rtol=1e-5), (a, b)


@lru_cache(maxsize=None)
def talos_feet():
    h = Humanoid("talos")
    return h.stance(h.feet())
