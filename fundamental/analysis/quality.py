"""Grasp quality indices (docs/theory/quality.md): from the grasp matrix, from the hand-object
Jacobian, manipulability ellipsoids, and the grasp wrench space.

Every index takes a grasp's G and J (numbers, planar or spatial) or the grasp itself; the larger
the better, but for the uniformity (best at 1):

* ``min_singular_value_G``: sigma_min(G) (Li and Sastry 1988);
* ``isotropy``: sigma_min(G) / sigma_max(G), towards 1 (Kim et al. 2001);
* ``manipulability_volume``: sqrt(det(H_O H_O^T)), H_O = (G^+)^T J (Yoshikawa 1985);
* ``singularity_distance``: sigma_min(H_O) (Shimoga 1996);
* ``uniformity``: sigma_max(H_O) / sigma_min(H_O), towards 1 (Salisbury and Craig 1982);
* ``epsilon``: the radius of the largest ball about 0 in the grasp wrench space (Ferrari and
  Canny 1992);
* ``wrench_volume``: the volume of the grasp wrench space (Miller and Allen 1999);

with G^+ = G^T (G G^T)^-1, so H_O = (G G^T)^-1 G J maps joint velocities to the object
velocities that rigid contacts would impose (the definitions SynGrasp's quality functions use).
The singular values of G and H_O are their n_w values, sqrt(eig(A A^T)) as SynGrasp takes them:
a map with fewer columns than n_w rows misses some wrench or velocity direction, so its least
ones are 0 (sigma_min 0, the volume 0, the uniformity infinite), not the least of min(n_w, n).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .. import checks
from ..checks import arguments
from ..core.tolerance import ACCURACY_RTOL, numeric_rank
from ..errors import AccuracyWarning, FundamentalError, ParameterError
from .manipulability import Ellipsoid, ellipsoid_of

INDICES = ("min_singular_value_G", "isotropy", "manipulability_volume", "singularity_distance", "uniformity",
           "epsilon", "wrench_volume")


def _matrices(G, J=None):
    G = checks.real_array(G, "G", ndim=2)  # refuses booleans, complex numbers, text, non-finite values
    if G.shape[0] not in (3, 6):
        raise ParameterError(f"G: the grasp matrix is n_w x n_c with n_w 3 or 6, got shape {G.shape}")
    if J is None:
        return G, None
    J = checks.real_array(J, "J", ndim=2)
    if J.shape[0] != G.shape[1]:
        raise ParameterError(f"J: the hand Jacobian is {G.shape[1]} x n_q (n_c = G's columns), got shape {J.shape}")
    return G, J


@arguments()
def hand_object_jacobian(G, J) -> np.ndarray:
    """H_O = (G^+)^T J = (G G^T)^-1 G J (n_w x n_q); refused when G loses rank (the contacts
    cannot balance every wrench, and G^+ is not G^T (G G^T)^-1)."""
    G, J = _matrices(G, J)
    if numeric_rank(G) < G.shape[0]:
        raise ParameterError(f"grasp matrix G has rank {numeric_rank(G)} < {G.shape[0]}: H_O = (G G^T)^-1 G J is "
                             f"not defined")
    return np.linalg.solve(G @ G.T, G @ J)


def _singular_values(A) -> np.ndarray:
    """The n_w singular values of an n_w x n map A, descending: sqrt(eig(A A^T)), so zeros past
    n when n < n_w (the directions its range misses)."""
    s = np.linalg.svd(A, compute_uv=False)
    return np.pad(s, (0, A.shape[0] - s.size))


@arguments()
def min_singular_value_G(G, J=None) -> float:
    """sigma_min(G): the smallest wrench a unit contact force produces in the worst direction (0
    when G has fewer columns than rows: some wrench direction is out of the contacts' reach)."""
    return float(_singular_values(_matrices(G)[0])[-1])


@arguments()
def isotropy(G, J=None) -> float:
    """sigma_min(G) / sigma_max(G), 1 for an isotropic grasp, 0 at a singular one (G = 0 too)."""
    s = _singular_values(_matrices(G)[0])
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _singular_values_H(G, J) -> np.ndarray:
    return _singular_values(hand_object_jacobian(G, J))


@arguments()
def manipulability_volume(G, J) -> float:
    """sqrt(det(H_O H_O^T)): the product of H_O's n_w singular values (the volume of the object
    velocities a unit joint velocity produces, up to the unit ball's volume; 0 when n_q < n_w)."""
    s = _singular_values_H(G, J)
    volume = float(np.prod(s))
    if np.all(s > 0) and not 0.0 < volume < np.inf:  # the product is past double precision, not singular
        log10 = float(np.sum(np.log10(s)))
        warnings.warn(f"manipulability_volume: the volume, 1e{log10:.0f}, is beyond double precision; reported "
                      f"{volume:g} (its singular values are all positive: the hand is not singular)",
                      AccuracyWarning, stacklevel=3)
    return volume


@arguments()
def singularity_distance(G, J) -> float:
    """sigma_min(H_O): how far the hand is from a configuration that cannot move the object in
    some direction (0 when n_q < n_w: fewer joints than object velocity components)."""
    return float(_singular_values_H(G, J)[-1])


@arguments()
def uniformity(G, J) -> float:
    """sigma_max(H_O) / sigma_min(H_O): 1 when every joint velocity moves the object alike in every
    direction; infinite at a singular configuration."""
    s = _singular_values_H(G, J)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


@arguments()
def rigid_body_ellipsoid(G, J) -> Ellipsoid:
    """The kinematic manipulability ellipsoid restricted to rigid-body motions: the object
    velocities u of the motions (q, u) with J q = G^T u (no contact stretches), for joint
    velocities of unit norm. With Gamma = [Gamma_q; Gamma_u] a basis of ker [J, -G^T] and
    Gamma_q^T Gamma_q = L L^T, it is the image of the unit ball under Gamma_u L^-T."""
    G, J = _matrices(G, J)
    A = np.hstack([J, -G.T])
    _, s, Vt = np.linalg.svd(A)
    r = numeric_rank(A)
    Gamma = Vt[r:].T
    Gq, Gu = Gamma[:J.shape[1]], Gamma[J.shape[1]:]
    if Gamma.shape[1] == 0:
        return ellipsoid_of(np.zeros((G.shape[0], 1)), "rigid-body kinematic")
    if numeric_rank(Gq) < Gamma.shape[1]:
        raise ParameterError("the grasp is indeterminate: the object moves with the joints still (ker G^T is not "
                             "trivial), so no joint-velocity bound limits its rigid-body motions")
    L = np.linalg.cholesky(Gq.T @ Gq)
    return ellipsoid_of(Gu @ np.linalg.inv(L).T, "rigid-body kinematic")


@arguments()
def force_ellipsoids(grasp) -> dict:
    """Force manipulability (as SoftGrasp's AFME and PFME, with the internal forces beside):

    * ``active``: the object wrenches the commands produce per unit command, the object held
      still: -M[w_e, command] with inputs (u, command);
    * ``passive``: the wrenches the grasp returns per unit object displacement: K_g u with
      K_g = C_g^-1, ||u|| <= 1;
    * ``internal``: the internal forces per unit command, R_f x, ||x|| <= 1.
    """
    from ..canonical import canonical_form

    system, params = grasp.system(), grasp.parameters()
    command = system.default_inputs[1]
    held = canonical_form(system, ("u", command)).evaluate(params)
    free = canonical_form(system).evaluate(params)
    return {"active": ellipsoid_of(-held.map("w_e", command), "active force"),
            "passive": ellipsoid_of(np.linalg.inv(free.named("grasp_compliance")), "passive force"),
            "internal": ellipsoid_of(free.named("controllable_internal_forces"), "internal force")}


# -- the grasp wrench space ------------------------------------------------------------------------
@dataclass
class WrenchSpace:
    """The grasp wrench space: its primitive wrenches, the hull, ``epsilon`` (the largest ball about
    the origin inside it; 0 when the origin is not inside: no force closure), its ``volume``, the
    norm bounding the contact forces, the torque scale moments were divided by, the hull's facets
    and ``error``, the estimated error of epsilon (see ``wrench_space``)."""
    points: np.ndarray
    epsilon: float
    volume: float
    norm: str
    torque_scale: float
    facets: int
    error: float = 0.0

    @property
    def force_closure(self) -> bool:
        """Whether the origin is strictly inside, by more than the estimated error: every wrench can
        be resisted."""
        return self.epsilon > self.error


#: the largest friction coefficient accepted: real contacts have mu below a few, and beyond this
#: the edges n + mu t are so long that their normal part drowns in the hull's round-off
MAX_FRICTION = 1e6
#: the most facets of a spatial friction pyramid: the hull of 4 contacts' 4 x 64 edges in 6-D has
#: about 2e5 facets and takes seconds; at 200 facets it has 4.5e6 and takes minutes
MAX_FACETS = 64
#: the most points of an Linf wrench space (the Minkowski sum of the contacts' edges and 0) before pruning
MAX_SUM_POINTS = 10**6


@arguments()
def cone_edges(normal, mu: float, k: int, planar: bool) -> np.ndarray:
    """The edges of a friction cone about the unit ``normal`` (contact-frame coordinates, a
    3-vector), each with unit normal force: the k edges of an inner pyramid in space, the cone's
    two edges in the plane (exact there).

    Raises:
        ParameterError: ``mu`` not a real number in [0, ``MAX_FRICTION``]; ``k`` not an integer
            from 3 to ``MAX_FACETS`` (in space); ``normal`` not a finite non-zero 3-vector.
    """
    mu = checks.real_scalar(mu, "mu (friction coefficient)", low=0.0, high=MAX_FRICTION)
    planar = checks.flag(planar, "planar")
    k = checks.count(k, "k (pyramid facets)", least=3, most=MAX_FACETS)  # unused in the plane, checked alike
    n = checks.real_array(normal, "normal", shape=(3,))
    if not np.abs(n).max() > 0:
        raise ParameterError("normal: a contact normal of zero length")
    n = n / np.abs(n).max()  # first to a largest component of 1: |n|^2 neither overflows (1e200) nor underflows
    n = n / np.linalg.norm(n)
    if planar:
        if abs(n[2]) > 1e-9:  # its tangent in the plane would be shorter than n: friction lost
            raise ParameterError(f"normal: a planar contact's normal lies in the x-y plane, got {n.tolist()} "
                                 "(normalized)")
        t = np.array([n[1], -n[0], 0.0])
        return np.array([n + mu * t, n - mu * t]) if mu > 0 else n[None]
    t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    a = 2 * np.pi * np.arange(k) / k
    return n + mu * (np.outer(np.cos(a), t1) + np.outer(np.sin(a), t2)) if mu > 0 else n[None]


def _primitive_wrenches(grasp, mu, k, torque_scale) -> tuple[list, float]:
    """Per contact, its primitive wrenches (rows; moments divided by the torque scale), and that scale."""
    G = grasp.grasp_matrix()
    planar, at, per_contact = grasp.planar, 0, []
    centre = grasp.object_pose()[:3, 3]
    frames = grasp._object_contact_frames()
    scale = torque_scale or max(np.linalg.norm(f[:3, 3] - centre) for f in frames) or 1.0
    for B, ct, n in zip(grasp.B, grasp.contacts, grasp.inward_normals(), strict=True):
        c = B.shape[1]
        edges = cone_edges(n, mu if ct.model != "frictionless" else 0.0, k, planar)
        # each transmitted force component takes the edge's, a moment component nothing
        full = np.column_stack([edges[:, comp] if comp < 3 else np.zeros(len(edges)) for comp in np.argmax(B, axis=0)])
        w = (G[:, at:at + c] @ full.T).T.copy()
        w[:, 3 if not planar else 2:] /= scale
        per_contact.append(w)
        at += c
    return per_contact, float(scale)


@arguments()
def wrench_space(grasp, mu: float, k: int = 8, norm: str = "L1", torque_scale: float | None = None) -> WrenchSpace:
    """The grasp wrench space of a grasp's contacts: unit normal forces along the inward normals
    (``Grasp.inward_normals``), friction cones of ``mu`` as k-facet inner pyramids, moments divided by
    ``torque_scale`` (default: the largest distance of a contact from the object frame's
    origin). ``norm`` L1: the convex hull of the primitive wrenches (total normal force at most
    1); Linf: each normal force at most 1, the Minkowski sum over the contacts of the hull of 0
    and the contact's primitive wrenches (a contact may push with any force from none to 1).
    Qhull (SciPy) builds the hull.

    A convex hull's facets do not change under an affine map, so the hull is built in the
    wrenches' principal coordinates (``_principal``: centred, turned onto the singular vectors
    and divided by the singular values), where a thin set (a small mu: the wrenches spread
    about mu across and 1 along) is as round as a thick one; the facet planes are mapped back to
    the wrenches' own metric for the distances. epsilon is the least support value
    max_i n . w_i over the facet normals n (exact for an exact hull, an upper bound within the
    joggle otherwise), the volume the principal hull's times the product of the singular values.

    epsilon is 0 in two cases only: the wrenches are flat to working precision (fewer than
    n_w + 1 of them, or a singular value of the centred wrenches at most ``FLAT_RTOL`` times the
    largest: a spread at round-off level), or the origin is not inside the hull. ``error``
    estimates epsilon's error: one rounding of the largest wrench (a perturbation of every wrench
    by at most that much moves the hull's boundary by at most as much). When it exceeds
    ``ACCURACY_RTOL`` times the origin's distance from the boundary (a spread too thin for six
    digits), an ``AccuracyWarning`` says so; ``force_closure`` holds only for an epsilon above
    ``error``. A hull Qhull fails to build is retried with joggled points ('QJ').

    Raises:
        ParameterError: a bad ``mu``, ``k``, ``norm`` or ``torque_scale`` (``cone_edges``;
            ``MAX_FRICTION``, ``MAX_FACETS``), or an Linf sum of more than ``MAX_SUM_POINTS`` points.
        FundamentalError: Qhull fails on the points and on the joggled points: no value is given.
    """
    norm = checks.choice(norm, "norm", ("L1", "Linf"))
    mu = checks.real_scalar(mu, "mu (friction coefficient)", low=0.0, high=MAX_FRICTION)
    k = checks.count(k, "k (pyramid facets)", least=3, most=MAX_FACETS)
    if torque_scale is not None:
        torque_scale = checks.positive(torque_scale, "torque_scale")
    W, scale = _primitive_wrenches(grasp, mu, k, torque_scale)
    if norm == "Linf":  # each contact's force set: conv({0} U its edges), 0 its force off
        W = [np.vstack([np.zeros((1, w.shape[1])), w]) for w in W]
        total = int(np.prod([float(len(w)) for w in W]))
        if total > MAX_SUM_POINTS:
            raise ParameterError(f"k (pyramid facets): the Linf wrench space of {len(W)} contacts with "
                                 f"{[len(w) - 1 for w in W]} edges and 0 sums {total} points, more than {MAX_SUM_POINTS}; "
                                 f"use fewer facets or the L1 norm")
    points = np.vstack(W) if norm == "L1" else _minkowski(W)
    points = np.unique(points, axis=0)  # a repeated point adds nothing and can trip Qhull
    d = points.shape[1]
    error = float(np.finfo(float).eps * np.linalg.norm(points, axis=1).max(initial=0.0))
    centre, s, vt = _principal(points)
    if points.shape[0] <= d or _flat_rank(s) < d:
        return WrenchSpace(points, 0.0, 0.0, norm, scale, 0, error)
    hull = _hull((points - centre) @ vt.T / s)
    # a facet a . y + b = 0 in principal coordinates y = S^-1 V^T (w - c) has the normal V S^-1 a in w
    normals = (hull.equations[:, :-1] / s) @ vt
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    # the support value of the points along each facet normal: the facet's distance from the origin
    support = (points @ normals.T).max(axis=0)
    margin = float(support.min())
    if error > ACCURACY_RTOL * abs(margin):
        warnings.warn(f"{grasp.name}: the wrench space is too thin for epsilon to six digits (mu = {mu:g}: the origin "
                      f"is {margin:.3g} from its boundary, the wrenches' round-off {error:.1e})", AccuracyWarning,
                      stacklevel=3)
    volume = float(hull.volume * np.prod(s))
    return WrenchSpace(points, max(0.0, margin), volume, norm, scale, len(hull.equations), error)


#: a set of wrenches whose centred singular values fall to this fraction of the largest is flat:
#: a spread of a few hundred roundings of the largest wrench is round-off, not a dimension
FLAT_RTOL = 256 * np.finfo(float).eps


def _principal(points) -> tuple:
    """(centre c, singular values s, V^T) of the centred points: w = c + y diag(s) V^T, with y
    the principal coordinates, in which the point set spreads alike along every axis."""
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    return centre, s, vt


def _flat_rank(s) -> int:
    """How many of the centred singular values ``s`` (descending) are above round-off: the
    dimension of the points' affine hull to working precision (``FLAT_RTOL``)."""
    return int(np.sum(s > FLAT_RTOL * s[0])) if s.size and s[0] > 0 else 0


def _hull(points):
    """Qhull's convex hull of full-dimensional points; joggled ('QJ') when the plain one fails."""
    from scipy.spatial import ConvexHull, QhullError

    failures = []
    for options in (None, "QJ"):
        try:
            return ConvexHull(points) if options is None else ConvexHull(points, qhull_options=options)
        except QhullError as e:
            failures.append(f"{options or 'default'}: {str(e).splitlines()[0][:160]}")
    raise FundamentalError(f"the grasp wrench space: Qhull cannot build the hull of {points.shape[0]} wrenches in "
                           f"{points.shape[1]}-D ({'; '.join(failures)}); no epsilon is given")


def _minkowski(sets: list) -> np.ndarray:
    out = np.zeros((1, sets[0].shape[1]))
    for s in sets:
        out = (out[:, None, :] + s[None, :, :]).reshape(-1, s.shape[1])
        if out.shape[0] > 20000:  # keep the hull's vertices: the sum's vertices are among their sums
            out = out[_vertices(out)]
    return out


def _vertices(points) -> np.ndarray:
    """The indices of the vertices of the points' convex hull, found in the principal coordinates
    of their affine hull (a flat or thin set too: vertices do not change under an affine map)."""
    centre, s, vt = _principal(points)
    r = _flat_rank(s)
    if r == 0:
        return np.arange(min(1, points.shape[0]))
    y = (points - centre) @ vt[:r].T / s[:r]
    if r == 1:
        return np.unique([int(np.argmin(y[:, 0])), int(np.argmax(y[:, 0]))])
    return _hull(y).vertices


@arguments()
def indices(grasp, mu: float = 0.5, k: int = 8, which=None) -> dict:
    """The quality indices of a grasp by name (``INDICES``; ``which``, a list of names, to choose some)."""
    if which is None:
        which = list(INDICES)
    elif isinstance(which, (list, tuple)) and which:
        for w in which:
            if not isinstance(w, str) or w not in INDICES:
                raise ParameterError(f"which: unknown quality index {w!r:.60}; indices are {list(INDICES)}")
        which = list(which)
    else:
        raise ParameterError(f"which: expected a non-empty list of quality indices from {list(INDICES)}, got "
                             f"{type(which).__name__} {which!r:.60}")
    G, J = grasp.grasp_matrix(), grasp.jacobian()
    out = {}
    space = wrench_space(grasp, mu, k) if {"epsilon", "wrench_volume"} & set(which) else None
    for name in which:
        if name == "epsilon":
            out[name] = space.epsilon
        elif name == "wrench_volume":
            out[name] = space.volume
        else:
            out[name] = globals()[name](G, J)
    return out
