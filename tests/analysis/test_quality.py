"""Grasp quality indices (analysis.quality) against their definitions computed another way:
closed forms on a symmetric three-contact grasp (G G^T = 3 I; the wrench space an antiprism whose
inscribed radius is derived by hand), SVDs and determinants, the rigid-body ellipsoid against the
motions it describes, and bad input."""

import numpy as np
import pytest

import fundamental as F
from fundamental.analysis import quality as Q
from fundamental.errors import ParameterError
from fundamental.robots.hands import Chain, Grasp, GraspContact, revolute


def three_contacts():
    """Three two-link fingers touching a unit circle at 0, 120 and 240 degrees, the contact
    frames' y axes the inward normals (planar hard fingers)."""
    chains, contacts = [], []
    for i, th in enumerate(np.deg2rad([0.0, 120.0, 240.0])):
        p = np.array([np.cos(th), np.sin(th)])
        side = np.array([-p[1], p[0]])
        chains.append(Chain(f"f{i}", [revolute(tuple(2.5 * p)), revolute(tuple(1.75 * p + 0.3 * side))]))
        contacts.append(GraspContact(f"f{i}", 1, tuple(p), float(np.arctan2(p[0], -p[1])), "hard_finger", 10.0))
    return Grasp(chains, contacts, object_position=(0.0, 0.0), planar=True, joint_stiffness=10.0)


def antiprism_epsilon(mu):
    """By hand: the primitive wrenches (n +- mu t, +-mu) of the three contacts form a twisted
    triangular antiprism. Its top and bottom faces lie at distance mu; a side face passes through
    two top vertices (x = rho/2 after a rotation, rho = sqrt(1 + mu^2)) and the bottom vertex
    turned by 2 atan(mu) from one of them, at distance (rho/2 + mu c) / sqrt(1 + c^2) with
    c = rho (cos(2 atan(mu) - 60 deg) - 1/2) / (2 mu)."""
    a, rho = np.arctan(mu), np.sqrt(1 + mu * mu)
    c = rho * (np.cos(2 * a - np.pi / 3) - 0.5) / (2 * mu)
    return min(mu, (rho / 2 + mu * c) / np.sqrt(1 + c * c))


def test_symmetric_grasp_matrix_indices():
    g = three_contacts()
    G = g.grasp_matrix()
    assert np.allclose(G @ G.T, 3 * np.eye(3))  # by hand: forces 3 I, moments 3, no coupling
    assert abs(Q.min_singular_value_G(G) - np.sqrt(3)) < 1e-12
    assert abs(Q.isotropy(G) - 1) < 1e-12


@pytest.mark.parametrize("mu", [0.3, 0.5, 1.5])
def test_wrench_space_epsilon_is_the_antiprisms(mu):
    ws = Q.wrench_space(three_contacts(), mu)
    assert ws.facets == 8 and ws.force_closure
    assert abs(ws.epsilon - antiprism_epsilon(mu)) < 1e-12


def test_hand_object_jacobian_indices_against_their_definitions():
    for g in (F.examples.load("precision-grasp"), three_contacts()):
        G, J = g.grasp_matrix(), g.jacobian()
        H = np.linalg.pinv(G).T @ J  # (G^+)^T J by the pseudo-inverse, not (G G^T)^-1 G
        s = np.linalg.svd(H, compute_uv=False)
        assert np.allclose(Q.hand_object_jacobian(G, J), H, atol=1e-12)
        assert abs(Q.manipulability_volume(G, J) - np.sqrt(np.linalg.det(H @ H.T))) < 1e-10
        assert abs(Q.singularity_distance(G, J) - s.min()) < 1e-12
        assert abs(Q.uniformity(G, J) - s.max() / s.min()) < 1e-10


def test_rigid_body_ellipsoid_bounds_the_rigid_motions():
    """Every rigid-body motion (J q = G^T u) with |q| = 1 lands on or inside the ellipsoid, and the
    principal semi-axes are reached."""
    g = F.examples.load("precision-grasp")
    G, J = g.grasp_matrix(), g.jacobian()
    E = Q.rigid_body_ellipsoid(G, J)
    A = np.hstack([J, -G.T])
    N = np.linalg.svd(A)[2][np.linalg.matrix_rank(A):].T
    rng = np.random.default_rng(0)
    inside = []
    for _ in range(200):
        z = N @ rng.standard_normal(N.shape[1])
        q, u = z[:J.shape[1]], z[J.shape[1]:]
        u = u / np.linalg.norm(q)
        coords = E.axes.T @ u / E.semi_axes
        inside.append(np.linalg.norm(coords))
        assert np.allclose(E.axes @ (E.axes.T @ u), u, atol=1e-9)  # in the ellipsoid's subspace
    assert max(inside) <= 1 + 1e-9 and max(inside) > 0.9


def test_force_ellipsoids():
    g = F.examples.load("precision-grasp")
    e = Q.force_ellipsoids(g)
    p = g.parameters()
    nf = F.canonical_form(g.system()).evaluate(p)
    Kg = np.linalg.inv(nf.named("grasp_compliance"))
    assert np.allclose(np.sort(e["passive"].semi_axes), np.sort(np.linalg.svd(Kg, compute_uv=False)))
    R_f = nf.named("controllable_internal_forces")
    assert e["internal"].dimension == np.linalg.matrix_rank(R_f, 1e-9 * np.abs(R_f).max())
    # the active ellipsoid: wrenches at u = 0 per unit q_r; its map balances the forces it needs
    assert np.allclose(e["active"].map, -F.canonical_form(g.system(), ("u", "q_r")).evaluate(p).map("w_e", "q_r"))


def test_indices_by_name_and_bad_input():
    g = three_contacts()
    out = Q.indices(g, mu=0.5)
    assert set(out) == set(Q.INDICES) and abs(out["epsilon"] - 0.5) < 1e-12
    with pytest.raises(ParameterError, match="unknown quality index"):
        Q.indices(g, which=["grip"])
    with pytest.raises(ParameterError, match=r"^k \(pyramid facets\)"):
        Q.wrench_space(F.examples.load("allegro-sphere"), 0.5, k=2)
    with pytest.raises(ParameterError, match=r"^mu\b"):
        Q.wrench_space(g, -0.1)
    with pytest.raises(ParameterError, match="^norm"):
        Q.wrench_space(g, 0.5, norm="L2")
    with pytest.raises(ParameterError, match="^J: the hand Jacobian"):
        Q.manipulability_volume(g.grasp_matrix(), np.ones((5, 2)))


def test_a_grasp_without_force_closure_has_zero_epsilon():
    """Frictionless contacts through the centre cannot resist a moment about it."""
    ws = Q.wrench_space(three_contacts(), 0.0)
    assert ws.epsilon == 0.0 and not ws.force_closure


def test_spatial_wrench_space_of_the_allegro_grasp():
    g = F.examples.load("allegro-sphere")
    lo, hi = Q.wrench_space(g, 0.5, k=4), Q.wrench_space(g, 0.5, k=16)
    assert 0 < lo.epsilon <= hi.epsilon  # the inner pyramid grows towards the cone
    assert lo.volume < hi.volume


def test_the_precision_grasp_wrench_space_by_hand():
    """The precision grasp's fingertips are antipodal on its unit circle: with mu = 0.5 the
    primitive wrenches are (1, +-0.5, -+0.5) and (-1, +-0.5, +-0.5), a tetrahedron whose faces
    lie at 1/3 from the origin (the face through (1, .5, -.5), (1, -.5, .5), (-1, .5, .5) has
    normal (-1, -2, -2) / 3 and offset -1/3); its volume is 2/3."""
    ws = Q.wrench_space(F.examples.load("precision-grasp"), 0.5)
    assert abs(ws.epsilon - 1 / 3) < 1e-12 and abs(ws.volume - 2 / 3) < 1e-12


# -- hostile input and Qhull failures ---------------------------------------------------------
def radial(points, u):
    """By linear programming on the points alone: the largest t with t u in their convex hull
    (the hull's radial function). The distance from the origin to the hull's boundary, epsilon,
    is its least value over unit directions, reached along the nearest facet's normal."""
    from scipy.optimize import linprog

    n = points.shape[0]
    # variables (lambda_1..n, t): maximise t with sum lambda_i w_i - t u = 0, sum lambda = 1
    a_eq = np.vstack([np.hstack([points.T, -u[:, None]]), np.hstack([np.ones(n), 0.0])])
    b_eq = np.concatenate([np.zeros(points.shape[1]), [1.0]])
    res = linprog(np.concatenate([np.zeros(n), [-1.0]]), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(0, None)] * n + [(None, None)], method="highs")
    assert res.status == 0
    return -res.fun


def test_the_allegro_epsilon_against_a_linear_program():
    """The epsilon Qhull gives is the LP's radial value along the nearest facet's normal (an upper
    bound the LP attains), and no sampled direction has a smaller radial value (the lower side)."""
    from scipy.spatial import ConvexHull

    ws = Q.wrench_space(F.examples.load("allegro-sphere"), 0.5, k=8)
    hull = ConvexHull(ws.points)
    nearest = hull.equations[np.argmax(hull.equations[:, -1]), :-1]  # the facet of least distance
    assert abs(radial(ws.points, nearest) - ws.epsilon) < 1e-9
    rng = np.random.default_rng(1)
    for _ in range(60):
        u = rng.standard_normal(6)
        assert radial(ws.points, u / np.linalg.norm(u)) >= ws.epsilon - 1e-9
    assert 0.16 < ws.epsilon < 0.17


def test_a_qhull_failure_is_retried_never_read_as_no_force_closure(monkeypatch):
    """The plain Qhull call fails (as it did on the Allegro grasp with 200-facet pyramids, a
    topology error): the joggled retry gives the hull, and epsilon is still the precision grasp's
    1/3 by hand; if every attempt fails, an error, never epsilon 0."""
    import scipy.spatial
    from scipy.spatial import QhullError

    real = scipy.spatial.ConvexHull
    calls = []

    def plain_fails(points, qhull_options=None):
        calls.append(qhull_options)
        if qhull_options is None:
            raise QhullError("QH6271 qhull topology error (qh_check_dupridge): wide merge")
        return real(points, qhull_options=qhull_options)

    monkeypatch.setattr(scipy.spatial, "ConvexHull", plain_fails)
    ws = Q.wrench_space(F.examples.load("precision-grasp"), 0.5)
    assert calls == [None, "QJ"]
    assert ws.force_closure and abs(ws.epsilon - 1 / 3) < 1e-8

    def always_fails(points, qhull_options=None):
        raise QhullError("QH6271 qhull topology error")

    monkeypatch.setattr(scipy.spatial, "ConvexHull", always_fails)
    with pytest.raises(F.FundamentalError, match="Qhull cannot build"):
        Q.wrench_space(F.examples.load("precision-grasp"), 0.5)


def test_only_a_flat_wrench_set_has_epsilon_zero_without_qhull():
    """Two antipodal frictionless fingers push along one line: their wrenches span one dimension
    of three (SVD rank 1), so epsilon and volume are 0, decided before any hull."""
    g = F.examples.load("precision-grasp")
    points = np.vstack([w for w in Q._primitive_wrenches(g, 0.0, 8, None)[0]])
    assert np.linalg.matrix_rank(points) < 3
    ws = Q.wrench_space(g, 0.0)
    assert ws.epsilon == 0.0 and ws.volume == 0.0 and not ws.force_closure


@pytest.mark.parametrize("mu", [1e300, 1e7, float("inf"), float("nan")])
def test_a_friction_coefficient_beyond_the_documented_maximum_is_refused(mu):
    with pytest.raises(ParameterError, match=r"^mu\b"):
        Q.wrench_space(F.examples.load("allegro-sphere"), mu)


def test_a_huge_friction_coefficient_within_the_maximum_is_computed():
    """mu = 1e6: the pyramid's edges are mu times its tangents (plus the normal): epsilon grows as
    mu, to the digits the normal part leaves (mu = 1e3 and 1e6 agree per unit mu)."""
    g = F.examples.load("allegro-sphere")
    a, b = Q.wrench_space(g, 1e3).epsilon / 1e3, Q.wrench_space(g, 1e6).epsilon / 1e6
    assert b > 0 and abs(a - b) < 1e-2 * b


def test_facets_beyond_the_maximum_are_refused_before_any_hull():
    with pytest.raises(ParameterError, match=r"^k \(pyramid facets\): expected an integer from 3 to 64, got 200"):
        Q.wrench_space(F.examples.load("allegro-sphere"), 0.5, k=200)


@pytest.mark.parametrize("call, name", [
    (lambda g: Q.wrench_space(g, True), "mu"),
    (lambda g: Q.wrench_space(g, 0.5 + 0j), "mu"),
    (lambda g: Q.wrench_space(g, "0.5"), "mu"),
    (lambda g: Q.wrench_space(g, 0.5, k=8.0), "k"),
    (lambda g: Q.wrench_space(g, 0.5, k=True), "k"),
    (lambda g: Q.wrench_space(g, 0.5, k="8"), "k"),
    (lambda g: Q.wrench_space(g, 0.5, torque_scale=-1.0), "torque_scale"),
    (lambda g: Q.wrench_space(g, 0.5, torque_scale=True), "torque_scale"),
    (lambda g: Q.wrench_space(g, 0.5, norm=1), "norm"),
    (lambda g: Q.indices(g, which="epsilon"), "which"),
    (lambda g: Q.indices(g, mu=False), "mu"),
    (lambda g: Q.isotropy(g.grasp_matrix() > 0), "G"),
    (lambda g: Q.isotropy(g.grasp_matrix() + 0j), "G"),
    (lambda g: Q.isotropy([["1", "0", "0"]] * 3), "G"),
    (lambda g: Q.min_singular_value_G(np.full((3, 4), np.nan)), "G"),
    (lambda g: Q.uniformity(g.grasp_matrix(), g.jacobian() > 0), "J"),
    (lambda g: Q.singularity_distance(g.grasp_matrix(), g.jacobian() + 1j), "J"),
    (lambda g: Q.cone_edges([0.0, 0.0, 0.0], 0.5, 8, False), "normal"),
    (lambda g: Q.cone_edges([0.0, 0.0, 1.0], 0.5, 8, 1), "planar"),
])
def test_booleans_complex_numbers_and_text_are_refused_by_name(call, name):
    with pytest.raises(ParameterError) as e:
        call(F.examples.load("precision-grasp"))
    assert str(e.value).startswith(name)


def test_a_thin_wrench_space_is_not_flat_epsilon_is_linear_in_mu():
    """The antipodal precision grasp's primitive wrenches are (+-1, +-mu, -+mu) and (-1, +-mu, +-mu),
    a tetrahedron whose faces lie at mu / sqrt(mu^2 + 2) from the origin (the face through
    (-1, -mu, -mu), (-1, mu, mu), (1, -mu, mu) has normal (mu, 1, -1)), of volume 8 mu^2 / 3: for a
    small mu the set spreads 1 along and mu across, thin but not flat. (Before, a rank test
    relative to 1e-9 called it flat for mu <= 1e-9 and returned epsilon 0.)"""
    import warnings

    g = F.examples.load("precision-grasp")
    for mu in np.logspace(-12, -2, 11):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ws = Q.wrench_space(g, mu)
        exact = mu / np.sqrt(mu * mu + 2)
        assert ws.force_closure and abs(ws.epsilon - exact) <= 1e-9 * exact, mu
        assert abs(ws.volume - 8 * mu * mu / 3) <= 1e-9 * 8 * mu * mu / 3
        # a warning exactly where one rounding of the largest wrench exceeds 1e-6 of epsilon
        thin = np.finfo(float).eps * np.sqrt(1 + 2 * mu * mu) > 1e-6 * exact
        assert any(issubclass(w.category, F.errors.AccuracyWarning) for w in caught) == thin, mu
    assert not Q.wrench_space(g, 1e-14).force_closure  # a spread of 45 roundings: flat to working precision


@pytest.mark.parametrize("a, kw, name", [
    (np.array([[np.nan, 1.0]]), {}, "a"), (np.ones(3), {}, "a"), (np.ones((2, 2), bool), {}, "a"),
    ([[True, False]], {}, "a"), ("ab", {}, "a"), (np.eye(2) + 1j, {}, "a"), ([["1", "0"]], {}, "a"),
    (np.eye(2), {"rtol": -1}, "rtol"), (np.eye(2), {"rtol": 0.0}, "rtol"), (np.eye(2), {"rtol": True}, "rtol"),
    (np.eye(2), {"scale": float("nan")}, "scale"),
])
def test_numeric_rank_checks_its_matrix_and_tolerance(a, kw, name):
    """numeric_rank (re-exported by the grasp planner) refuses by name what is not a finite real
    matrix or a positive tolerance: nothing is cast (a complex matrix would lose its imaginary part)."""
    from fundamental.studies.grasp_planner import numeric_rank

    with pytest.raises(ParameterError) as e:
        numeric_rank(a, **kw)
    assert str(e.value).startswith(name)
    assert Q.numeric_rank(np.diag([2.0, 1e-12])) == 1 and Q.numeric_rank(np.diag([2.0, 1e-12]), rtol=1e-13) == 2


def test_indices_of_maps_with_fewer_columns_than_rows_take_all_n_w_singular_values():
    """As SynGrasp's sqrt(eig(A A^T)): a 3 x 2 or 6 x 3 G misses a wrench direction and a 6 x 4 H_O
    an object velocity, so det(A A^T) = 0 and sigma_min = 0, not the least of min(m, n) values
    (before: 0.489, 0.901, a volume 0.54, a distance 0.257, a uniformity 11.5)."""
    rng = np.random.default_rng(3)
    G32, G63, G69, J94 = (rng.standard_normal(s) for s in ((3, 2), (6, 3), (6, 9), (9, 4)))
    for G in (G32, G63):
        assert abs(np.linalg.det(G @ G.T)) < 1e-12  # by the Gram determinant: singular
        assert Q.min_singular_value_G(G) == 0.0 and Q.isotropy(G) == 0.0
    assert Q.isotropy(np.zeros((3, 4))) == 0.0  # not 0 / 0
    H = Q.hand_object_jacobian(G69, J94)
    assert abs(np.linalg.det(H @ H.T)) < 1e-12
    assert Q.manipulability_volume(G69, J94) == 0.0 and Q.singularity_distance(G69, J94) == 0.0
    assert Q.uniformity(G69, J94) == np.inf
    # where A A^T is regular, the values are its eigenvalues' square roots
    J96 = rng.standard_normal((9, 6))
    H = Q.hand_object_jacobian(G69, J96)
    e = np.sqrt(np.linalg.eigvalsh(H @ H.T))
    assert abs(Q.singularity_distance(G69, J96) - e[0]) < 1e-12 and abs(Q.uniformity(G69, J96) - e[-1] / e[0]) < 1e-9
    assert abs(Q.manipulability_volume(G69, J96) - np.prod(e)) < 1e-10 * np.prod(e)
    e = np.sqrt(np.linalg.eigvalsh(G69 @ G69.T))
    assert abs(Q.min_singular_value_G(G69) - e[0]) < 1e-12 and abs(Q.isotropy(G69) - e[0] / e[-1]) < 1e-12


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.5])
def test_the_linf_wrench_space_of_the_precision_grasp_by_hand(mu):
    """Each fingertip pushes with a normal force from 0 to 1: the Linf space is
    conv{0, a+, a-} + conv{0, b+, b-} with a+- = (1, +-mu, -+mu), b+- = (-1, +-mu, +-mu), whose
    support function along a unit u = (x, y, z) is h = max(0, x + mu |y - z|) + max(0, -x + mu |y + z|).
    On y = -z, h = max(0, x + mu p) - x (x <= 0, p = |y - z| = sqrt(2 (1 - x^2))) is least where
    -x = mu p: epsilon = sqrt(2) mu / sqrt(1 + 2 mu^2) (1/sqrt(3) at mu = 0.5, above L1's 1/3).
    Before, the sum took one edge per contact (each force exactly 1) and epsilon was 0."""
    g = F.examples.load("precision-grasp")
    ws = Q.wrench_space(g, mu, norm="Linf")
    exact = np.sqrt(2) * mu / np.sqrt(1 + 2 * mu * mu)
    assert ws.force_closure and abs(ws.epsilon - exact) < 1e-12
    u = np.random.default_rng(0).standard_normal((20000, 3))
    x, y, z = (u / np.linalg.norm(u, axis=1)[:, None]).T
    h = np.maximum(0, x + mu * abs(y - z)) + np.maximum(0, -x + mu * abs(y + z))
    assert exact - 1e-12 <= h.min() < 1.05 * exact  # by sampling: no smaller support


def test_the_linf_epsilon_of_the_allegro_grasp_is_its_support_function_minimum():
    """Spatially, by the Minkowski sum's support function h(u) = sum_i max(0, max_j u . w_ij) over
    the contacts' primitive wrenches w_ij (never forming the sum): epsilon is h along the nearest
    facet's normal and no sampled direction has a smaller h; and Linf contains L1."""
    from scipy.spatial import ConvexHull

    g = F.examples.load("allegro-sphere")
    ws, l1 = Q.wrench_space(g, 0.5, k=4, norm="Linf"), Q.wrench_space(g, 0.5, k=4)
    W = Q._primitive_wrenches(g, 0.5, 4, None)[0]

    def h(u):
        return sum(np.maximum(0.0, (w @ u.T).max(axis=0)) for w in W)

    hull = ConvexHull(ws.points)
    nearest = hull.equations[np.argmax(hull.equations[:, -1]), :-1]
    assert abs(h(nearest[None])[0] - ws.epsilon) < 1e-9
    u = np.random.default_rng(1).standard_normal((20000, 6))
    assert h(u / np.linalg.norm(u, axis=1)[:, None]).min() >= ws.epsilon - 1e-9
    assert ws.epsilon > l1.epsilon > 0


@pytest.mark.parametrize("scale", [1e200, 1e-200, 1e-300, 4e307])
def test_cone_edges_of_a_normal_of_any_finite_length(scale):
    """A normal is a direction: 1e200 (x, y, z) gives the edges of (x, y, z) / |(x, y, z)|, each with
    a unit normal part and a tangential part of length mu (before, |n|^2 overflowed to inf and the
    edges were NaN; at 1e-200 it underflowed to a 'zero length')."""
    d = np.array([1.0, -2.0, 2.0])
    for planar, v in ((False, d), (True, np.array([3.0, -4.0, 0.0]))):
        e, unit = Q.cone_edges(scale * v, 0.3, 5, planar), v / np.linalg.norm(v)
        assert np.allclose(e @ unit, 1.0, atol=1e-14)
        assert np.allclose(np.linalg.norm(e - unit, axis=1), 0.3, atol=1e-14)
        assert np.allclose(e, Q.cone_edges(v, 0.3, 5, planar), atol=1e-15)


def test_a_volume_past_double_precision_warns_instead_of_reading_as_singular():
    """1e-60 J: the volume, 1e-360, underflowed to 0 with no word, as if the hand were singular."""
    import warnings

    from fundamental.analysis.quality import manipulability_volume

    rng = np.random.default_rng(0)
    G, J = rng.standard_normal((6, 9)), rng.standard_normal((9, 7))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert manipulability_volume(G, J) > 0  # in range: no warning
    with pytest.warns(F.AccuracyWarning, match=r"beyond double precision; reported 0 .*not singular"):
        assert manipulability_volume(G, 1e-60 * J) == 0.0
