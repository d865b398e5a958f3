"""The nonlinear equilibrium equations (manifold.equations): their Jacobian against the rFGE
assembled from the grasp's blocks and against finite differences on the manifold, the tangent
maps against the canonical form, Newton's quadratic convergence, and the canonical form's linear
prediction against the nonlinear equilibrium to second order in the step."""

import warnings

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ConvergenceError, ParameterError
from fundamental.manifold import EquilibriumEquations, hold, regulate, solve, trace
from fundamental.robots import kinematics as K
from fundamental.robots.hands import Chain, Grasp, GraspContact, revolute
from fundamental.studies.examples import with_variable_stiffness


def rel(a, b):
    return np.abs(np.asarray(a) - b).max() / max(np.abs(b).max(), 1e-300)


def precision(load="object", vsa=False, synergies=None):
    g = F.examples.load("precision-grasp", synergies=synergies)
    g.load = load
    return with_variable_stiffness(g) if vsa else g


@pytest.fixture(scope="module", params=["object", "world"])
def planar(request):
    return EquilibriumEquations(precision(request.param, vsa=True))


@pytest.fixture(scope="module")
def allegro():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = with_variable_stiffness(F.examples.load("allegro-sphere", synergies="two"))
        return EquilibriumEquations(g)


def rfge(p, has_sigma):
    """The reduced FGE's coefficient matrix from the blocks (docs/theory/manifold.md), rows
    (hand, object, synergy), columns (u, q, sigma), signs of the residual."""
    J, G, Kc, Kq, Q, U = (p[k] for k in ("J", "G", "K_c", "K_q", "Q", "U"))
    W = p.get("W", np.zeros((G.shape[0], G.shape[0])))
    rows = [[U - J.T @ Kc @ G.T, J.T @ Kc @ J + Q + Kq], [-G @ Kc @ G.T + W, G @ Kc @ J]]
    if not has_sigma:
        return np.block(rows)
    S, Ks = p["S"], p["K_sigma"]
    z = np.zeros
    rows[0].append(-Kq @ S)
    rows[1].append(z((G.shape[0], S.shape[1])))
    rows.append([z((S.shape[1], G.shape[0])), -S.T @ Kq, S.T @ Kq @ S + Ks])
    return np.block(rows)


def test_the_fgm_is_the_jacobian_at_the_reference(planar, allegro):
    for eqs, has_sigma in ((planar, False), (allegro, True)):
        v = eqs.evaluate(eqs.reference())
        assert np.abs(v["r"]).max() < 1e-12  # the reference is an equilibrium by construction
        assert rel(v["A"], rfge(eqs.params, has_sigma)) < 1e-12


def test_the_tangent_maps_are_the_canonical_form(planar, allegro):
    for eqs in (planar, allegro):
        nf = F.canonical_form(eqs.grasp.system()).evaluate(eqs.params)
        M = eqs.tangent(eqs.reference())
        n, cmd = eqs.n_w, eqs.n_w + dict(eqs.inputs)[eqs.command]
        assert rel(M[:n, :n], nf.named("grasp_compliance")) < 1e-10
        assert rel(M[:n, n:cmd], nf.named("controllable_object_displacements")) < 1e-10
        assert rel(M[:n, cmd:], nf.named("stiffness_object_displacements")) < 1e-10


def _finite_differences(eqs, eq, h=1e-6):
    """Central differences of the residual along the unknowns, the object's on its group."""
    cols = []
    for k in range(eqs.n_unknowns):
        e = np.zeros(eqs.n_unknowns)
        e[k] = h
        plus, minus = eqs.evaluate(eqs.step(eq, e))["r"], eqs.evaluate(eqs.step(eq, -e))["r"]
        cols.append((plus - minus) / (2 * h))
    return np.column_stack(cols)


def test_the_jacobian_equals_finite_differences_away_from_the_reference(planar, allegro):
    for eqs, inputs in ((planar, {"q_r": [0.2, -0.1, 0.15, 0.05], "w_e": [0.1, -0.2, 0.05]}),
                        (allegro, {"sigma_r": [0.1, -0.05], "p": 0.3 * np.ones(16)})):
        eq = solve(eqs, inputs)
        A = eqs.evaluate(eq)["A"]
        assert rel(A, _finite_differences(eqs, eq)) < 1e-6
        # and the input columns
        x = eqs.input_vector(eq.inputs)
        B = eqs.evaluate(eq)["B"]
        for k in range(0, x.size, 3):
            d = np.zeros(x.size)
            d[k] = 1e-6
            fd = (eqs.evaluate(eq, eqs.input_dict(x + d))["r"] - eqs.evaluate(eq, eqs.input_dict(x - d))["r"]) / 2e-6
            assert np.abs(fd - B[:, k]).max() < 1e-6 * max(1.0, np.abs(B).max())


def test_newton_converges_quadratically(planar, allegro):
    for eqs, inputs in ((planar, {"q_r": [0.1, -0.05, 0.08, 0.02]}),
                        (allegro, {"sigma_r": [0.05, -0.03], "p": 0.2 * np.ones(16)})):
        eq = solve(eqs, inputs)
        h = eq.history
        print(eqs.grasp.name, "Newton residuals:", " ".join(f"{r:.1e}" for r in h))
        assert h[-1] <= 1e-10 * 2 and len(h) <= 8
        # each of the last steps squares the residual (up to a constant): log r_{k+1} ~ 2 log r_k
        tail = [r for r in h if r < 1e-2]
        for a, b in zip(tail, tail[1:], strict=False):
            if b > 1e-13:
                assert b < 100 * a ** 2


def test_linear_prediction_agrees_to_second_order(planar):
    eqs = planar
    M = eqs.tangent(eqs.reference())
    d = eqs.input_vector({"q_r": [0.1, -0.05, 0.08, 0.02], "w_e": [0.05, -0.1, 0.02], "p": [0.2, 0.1, -0.1, 0.3]})
    errors = []
    for eps in (0.2, 0.1, 0.05, 0.025):
        eq = solve(eqs, eqs.input_dict(eps * d))
        errors.append(np.abs(eqs.coordinates(eq) - M @ (eps * d)).max())
    ratios = [a / b for a, b in zip(errors, errors[1:], strict=False)]
    print("prediction errors", errors, "ratios", ratios)
    assert all(3.6 < r < 4.4 for r in ratios[1:])  # halving the step quarters the error


def test_a_world_fixed_load_changes_the_compliance_as_the_issue_measured():
    """The precision grasp's preload balances a 2 N downward load: C_g's (x, x) entry is 0.513
    with the load turning with the object, 0.392 with it fixed in the world (issue 15); each
    agrees with the nonlinear equilibria under a small push."""
    for load, expected in (("object", 0.513), ("world", 0.392)):
        g = precision(load)
        nf = F.canonical_form(g.system()).evaluate(g.parameters())
        C = nf.named("grasp_compliance")
        assert abs(C[0, 0] - expected) < 5e-4
        eqs = EquilibriumEquations(g)
        errs = []
        for eps in (0.02, 0.01):
            u = eqs.displacement(solve(eqs, {"w_e": [eps, 0.0, 0.0]}))
            errs.append(np.abs(u - C[:, 0] * eps).max())
        assert errs[1] < errs[0] / 3.5  # second order: the linear model is the exact tangent


def test_world_load_term_is_the_derivative_of_the_turned_load():
    g = precision("world")
    W = g.parameters()["W"]
    w0 = g.reference_load()
    h = 1e-6
    turned = [np.r_[K.hat3([0, 0, -a])[:2, :2] @ w0[:2] + w0[:2], w0[2]] for a in (h, -h)]  # exp(-hat(a z)) w0, first order
    assert np.allclose(W[:, 2], (turned[0] - turned[1]) / (2 * h), atol=1e-8)
    assert np.allclose(W[:, :2], 0)
    assert np.allclose(W[:, 2], [-2.0, 0.0, 0.0])  # the weight (0, -2) turning about z


def test_bad_inputs_are_refused_by_name(planar):
    with pytest.raises(ParameterError, match="unknown input 'sigma_r'"):
        solve(planar, {"sigma_r": [0.1]})
    with pytest.raises(ParameterError, match="input q_r needs 4 finite values"):
        solve(planar, {"q_r": [0.1, 0.2]})
    with pytest.raises(ParameterError, match="non-finite"):
        solve(planar, {"q_r": [0.1, np.nan, 0, 0]})
    with pytest.raises(ParameterError, match="leave their range"):
        solve(planar, {"p": [5.0, 0, 0, 0]})


@pytest.fixture(scope="module")
def plain():
    return EquilibriumEquations(precision())


@pytest.mark.parametrize("field, value, shapes", [
    ("q", np.zeros(2), r"\(4,\), got \(2,\)"),
    ("q", np.zeros((4, 1)), r"\(4,\), got \(4, 1\)"),
    ("sigma", np.zeros(3), r"\(0,\), got \(3,\)"),
    ("forces", np.zeros(1), r"\(4,\), got \(1,\)"),
    ("torques", np.zeros(5), r"\(4,\), got \(5,\)"),
    ("q", np.full(4, np.nan), "non-finite"),
    ("pose", 2 * np.eye(4), "rigid"),
    ("inputs", None, "expected a dict of input name -> values, got NoneType"),  # a raw TypeError / AttributeError
])
def test_a_start_that_does_not_fit_the_grasp_is_refused_by_field(plain, field, value, shapes):
    """Mis-sized q or sigma reached CasADi (a raw RuntimeError, or a ValueError at (4, 1)): every
    solver now checks its start's fields, by name and shape, before any work."""
    import dataclasses

    ref = plain.reference()
    bad = dataclasses.replace(ref, **{field: value})
    q_r = {"q_r": [0.1, 0.0, 0.0, 0.0]}
    for call in (lambda: solve(plain, q_r, start=bad), lambda: hold(plain, ref.pose, bad),
                 lambda: trace(plain, q_r, start=bad), lambda: regulate(plain, 0.9 * plain.compliance(ref), start=bad)):
        with pytest.raises(ParameterError, match=rf"^start\.{field}: .*{shapes}"):
            call()
    with pytest.raises(ParameterError, match=rf"^eq\.{field}: .*{shapes}"):
        plain.tangent(bad)  # a NaN pose gave a NaN map


def test_the_equations_methods_refuse_bad_arguments_by_name(plain):
    """These truncated, broadcast or took NaN silently, or raised numpy's own errors."""
    ref = plain.reference()
    for vector, why in (([1.0, 2.0], r"expected shape \(7,\), got \(2,\)"), (np.arange(20.0), r"got \(20,\)"),
                        (np.full(7, np.nan), "non-finite")):
        with pytest.raises(ParameterError, match=f"^vector: .*{why}"):
            plain.input_dict(vector)
    with pytest.raises(ParameterError, match="beyond 1e"):
        plain.input_dict(np.full(7, 1e200))
    for dz, why in ((np.zeros(3), r"expected shape \(7,\)"), (np.zeros(30), r"got \(30,\)"),
                    (np.full(7, np.nan), "non-finite"), (np.full(7, 1e200), "beyond 1e")):
        with pytest.raises(ParameterError, match=f"^dz: .*{why}"):
            plain.step(ref, dz)
    for mu in (np.nan, -1.0, 0.0):
        with pytest.raises(ParameterError, match="^friction: "):
            plain.friction_margins(ref.forces, mu)
    with pytest.raises(ParameterError, match=r"^forces: expected shape \(4,\), got \(2,\)"):
        plain.friction_margins(ref.forces[:2], 0.5)
    with pytest.raises(ParameterError, match=r"^forces: expected shape \(4,\), got \(1,\)"):
        plain.normal_forces(ref.forces[:1])
    with pytest.raises(ParameterError, match="^g_to: a rigid transformation ends with the row"):
        plain.twist(np.eye(4), 2 * np.eye(4))
    with pytest.raises(ParameterError, match="^inputs: expected a dict from input names to values, got list"):
        plain.check_inputs([("q_r", [0.0, 0, 0, 0])])
    with pytest.raises(ParameterError, match="^start.inputs: precision-grasp: unknown input 'zz'"):
        solve(plain, start=ref.with_inputs(zz=np.zeros(2)))
    x = np.arange(7.0)  # the good ones still round-trip
    assert np.array_equal(plain.input_vector(plain.input_dict(x)), x)


def test_a_singular_grasp_is_refused_clearly():
    """One frictionless fingertip cannot hold a planar object: the FGM is singular and Newton
    says so instead of returning a number."""
    chains = [Chain("finger", [revolute((0.0, 0.0)), revolute((0.0, 1.0))])]
    contact = GraspContact("finger", 1, (0.5, 1.8), 0.0, "frictionless", 10.0, (1.0,))
    g = Grasp(chains, [contact], object_position=(0.5, 2.8), planar=True, joint_stiffness=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eqs = EquilibriumEquations(g)
    with pytest.raises(ConvergenceError, match="the FGM is singular here"):
        solve(eqs, {"q_r": [0.1, 0.0]})


def test_no_convergence_is_refused_with_the_residuals(planar):
    with pytest.raises(ConvergenceError, match="residual per iteration") as e:
        solve(planar, {"q_r": [3.0, -3.0, 3.0, 3.0]}, max_iterations=3)
    assert len(e.value.history) == 4


def test_a_stepped_state_carries_no_residual_it_did_not_compute():
    """step() moved the state but kept the reference's residual 0.0 (and its forces), so a state
    trace refuses as "not an equilibrium" reported itself converged. Now the residual, condition
    and forces are not computed (NaN, None) until evaluated: then the object row holds the two
    springs' pull, -2 k_c du for the object moved by du = 0.01 along x (k_c = 10 per contact)."""
    eqs = EquilibriumEquations(precision())
    ref = eqs.reference()
    moved = eqs.step(ref, np.r_[0.01, 0, 0, 0, 0, 0, 0])
    assert np.isnan(moved.residual) and np.isnan(moved.condition) and moved.forces is None and moved.torques is None
    k_c = eqs.params["K_c"][0, 0]
    done = eqs.evaluated(moved)
    assert done.residual >= 2 * k_c * 0.01 - 1e-12 and abs(eqs.evaluate(moved)["r"][4] + 2 * k_c * 0.01) < 1e-12
    other = ref.with_inputs(q_r=np.full(4, 0.1))  # new inputs: the residual there is not the reference's 0
    assert np.isnan(other.residual) and np.isnan(other.condition) and np.array_equal(other.forces, ref.forces)
    assert eqs.evaluated(other).residual > 0
