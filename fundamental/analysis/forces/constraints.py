"""Constraints on contact forces as margins s(f) >= 0 (docs/theory/forces.md).

Per contact, with lambda = -f the environment's force on the robot, n the surface normal and
(t1, t2) its tangents: friction (an exact second-order cone mu lambda_n - ||lambda_t||, or k
facets mu_k lambda_n - d_j . lambda_t with mu_k = mu cos(pi/k) for the inner pyramid and mu for
the outer one), normal bounds lambda_n - f_min and f_max - lambda_n, the soft finger's torsion
and, for surface contacts, the torsion gamma lambda_n -+ n . m and the centre of pressure inside
the sole.

A contact is anything with the fields of ``robots.humanoid.HumanoidContact`` (kind, normal, mu,
f_min, f_max, torsion, half_size, label, dim, model, check).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from ... import checks
from ...checks import arguments
from ...errors import ModelError, ParameterError

CONES = ("exact", "inner", "outer")
MAX_FACETS = 64  # beyond this a pyramid is the cone to 0.1 %, at the cost of rows


def unit(v) -> np.ndarray:
    """``v`` scaled to unit length (a vector of zero length has no direction: refused)."""
    v = np.asarray(v, dtype=float)
    norm = np.linalg.norm(v)
    if v.ndim != 1 or not norm > 0:
        raise ParameterError(f"v: expected a vector of non-zero length, got shape {v.shape} and length {norm:g}")
    return v / norm


def tangents(n) -> np.ndarray:
    """Two unit tangents (t1, t2) of the plane with normal ``n``, t1 along the world x axis
    projected on the plane (or y when n is nearly x)."""
    if np.shape(n) != (3,):
        raise ParameterError(f"n: expected a normal of 3 components, got shape {np.shape(n)}")
    n = unit(n)
    seed = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t1 = unit(seed - (seed @ n) * n)
    t2 = np.array([n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]])
    return np.vstack([t1, t2])  # np.cross costs ~100 us a call: too much inside optimizer loops


@dataclass
class Constraints:
    """Margins in f: linear rows ``G f + h >= t`` and cones ``c0 . f + h0 - t >= ||T f||``.

    ``units``, one per margin (linear rows, then cones): what the margin is measured in, as a
    fraction of the forces: the friction coefficient (at most 1) of a friction facet or cone, 1
    for every other margin. A friction margin is mu lambda_n less the norm of lambda_t: at
    mu = 1e-9 it is a billionth of the forces, and a violation is judged (``result.verify``)
    and solved for (the solvers divide each row by its unit) against that, not the whole load."""
    G: np.ndarray
    h: np.ndarray
    socs: list = field(default_factory=list)   # (c0, h0, T) per exact friction cone
    labels: list = field(default_factory=list)  # one per linear row, then one per cone
    units: np.ndarray | None = None             # one per margin; None: all 1

    @property
    def unit(self) -> np.ndarray:
        """``units``, or ones."""
        n = self.G.shape[0] + len(self.socs)
        return np.ones(n) if self.units is None else self.units

    def margins(self, f) -> np.ndarray:
        """Every margin at f: the linear rows, then one per cone."""
        lin = self.G @ f + self.h
        if self._stacked is None:  # cones of different sizes, or none
            soc = [c0 @ f + h0 - np.linalg.norm(T @ f) for c0, h0, T in self.socs]
        else:  # cones of one size: one product for all (a loop over them cost 100 us)
            C0, H0, T = self._stacked
            soc = C0 @ f + H0 - np.linalg.norm((T @ f).reshape(len(self.socs), -1), axis=1)
        return np.concatenate([lin, soc])

    @functools.cached_property
    def _stacked(self):
        if len({T.shape[0] for _, _, T in self.socs}) != 1:
            return None
        return (np.array([c0 for c0, _, _ in self.socs]), np.array([h0 for _, h0, _ in self.socs]),
                np.vstack([T for _, _, T in self.socs]))


def _facets(k: int) -> np.ndarray:
    th = 2 * np.pi * np.arange(k) / k
    return np.stack([np.cos(th), np.sin(th)], axis=1)


@arguments()
def constraints(contacts, n_f: int, cone="exact", facets=4) -> Constraints:
    """The margins of every contact, in the components of f (robot on environment).

    Raises:
        ParameterError: a cone not in ``CONES``, a facet count that is not an integer from 3 to
            ``MAX_FACETS`` (for a pyramid), contacts that are not a list, a bad n_f.
    """
    if not isinstance(cone, str) or cone not in CONES:  # checked before the cache hashes it
        raise ParameterError(f"cone must be one of {CONES}, got {cone!r}")
    if cone != "exact" and (isinstance(facets, bool) or not isinstance(facets, (int, np.integer))
                            or not 3 <= facets <= MAX_FACETS):
        raise ParameterError(f"facets must be an integer from 3 to {MAX_FACETS} for a pyramid, got {facets!r}")
    if isinstance(contacts, (str, bytes)) or not isinstance(contacts, (list, tuple)):
        raise ParameterError(f"contacts: expected a list of contacts (HumanoidContact), got {type(contacts).__name__}")
    n_f = checks.count(n_f, "n_f", least=0)
    try:
        return _constraints(tuple(contacts), n_f, cone, int(facets))
    except TypeError:  # lru_cache hashes every contact: only frozen contacts are
        raise ParameterError("contacts: expected immutable contacts (robots.humanoid.HumanoidContact)") from None


@functools.lru_cache(maxsize=256)
def _constraints(contacts, n_f, cone, facets) -> Constraints:
    # cached: contacts are immutable, and sweeps (friction grids, slope bisection) repeat them
    if cone not in CONES:
        raise ParameterError(f"cone must be one of {CONES}, got {cone!r}")
    if cone != "exact" and (isinstance(facets, bool) or not isinstance(facets, (int, np.integer))
                            or not 3 <= facets <= MAX_FACETS):
        raise ParameterError(f"facets must be an integer from 3 to {MAX_FACETS} for a pyramid, got {facets!r}")
    rows, h, socs, labels, units, cone_units = [], [], [], [], [], []

    def row(coef_on_lambda, sl, const, label, unit=1.0):
        r = np.zeros(n_f)
        r[sl] = -np.asarray(coef_on_lambda)  # lambda = -f
        rows.append(r)
        h.append(const)
        labels.append(label)
        units.append(unit)

    def friction_unit(mu):  # a friction margin in units of mu (at most 1; a frictionless one in 1)
        return min(1.0, mu) if mu > 0 else 1.0

    k = 0
    for c in contacts:
        c.check()
        n, T = unit(c.normal), tangents(c.normal)
        force = slice(k, k + 3)
        moment = slice(k + 3, k + 6)
        name = c.label
        row(n, force, -c.f_min, f"{name}: normal >= f_min")
        if c.f_max is not None:
            row(-n, force, c.f_max, f"{name}: normal <= f_max")
        if cone == "exact":
            c0 = np.zeros(n_f)
            c0[force] = -c.mu * n
            Tf = np.zeros((2, n_f))
            Tf[:, force] = -T
            socs.append((c0, 0.0, Tf))
            cone_units.append(friction_unit(c.mu))
        else:
            mu_k = c.mu * (np.cos(np.pi / facets) if cone == "inner" else 1.0)
            for j, d in enumerate(_facets(facets)):
                row(mu_k * n - d @ T, force, 0.0, f"{name}: friction facet {j}", friction_unit(mu_k))
        if c.model.moments == "normal":  # |moment about n| <= torsion * lambda_n
            for sign in (1.0, -1.0):
                r = np.zeros(n_f)
                r[force] = -c.torsion * n
                r[k + 3] = sign
                rows.append(r)
                h.append(0.0)
                labels.append(f"{name}: torsion {'+' if sign > 0 else '-'}")
                units.append(1.0)
        if c.model.moments == "full":
            m_rows = []
            if c.torsion is not None:
                m_rows += [(c.torsion, -n, "torsion +"), (c.torsion, n, "torsion -")]
            if c.half_size is not None:
                a, b = c.half_size
                # |moment about t2| <= a lambda_n and |moment about t1| <= b lambda_n
                m_rows += [(a, -T[1], "CoP t1 +"), (a, T[1], "CoP t1 -"),
                           (b, -T[0], "CoP t2 +"), (b, T[0], "CoP t2 -")]
            for scale, m_dir, what in m_rows:
                r = np.zeros(n_f)
                r[force] = -scale * n
                r[moment] = -m_dir
                rows.append(r)
                h.append(0.0)
                labels.append(f"{name}: {what}")
                units.append(1.0)
        k += c.dim
    if k != n_f:
        raise ModelError(f"the contacts have {k} force components but f has {n_f}")
    labels += [f"{c.label}: friction cone" for c in contacts] if cone == "exact" else []
    return Constraints(np.array(rows).reshape(-1, n_f), np.array(h), socs, labels, np.array(units + cone_units))
