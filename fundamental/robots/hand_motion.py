"""Actuation choices on a hand of screws: blocking joints, moving along the synergies.

``block_joints(grasp, joints)`` freezes joints at their reference angles: they leave the hand's
joint vector, the chains keep their shape (every screw after a blocked joint is carried by
that joint's motion, Ad_{exp(xi_b theta_b)} xi_k), and the contacts, synergy rows and
stiffnesses of the other joints stay. The FGE of the blocked grasp is the limit of the
original one as the blocked joints' stiffness grows without bound.

``synergy_posture(grasp, sigma)`` is the posture q_ref + S sigma; ``move_along_synergies`` the
hand there (the chains at that reference).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import checks
from ..checks import arguments
from ..errors import ModelError, ParameterError
from . import kinematics as K
from .hands import PALM, ChainSet, Grasp, Joint


def _carried(joint: Joint, g: np.ndarray, planar: bool) -> Joint:
    """The joint's screw (at q = 0) carried by the rigid motion g."""
    xi = K.adjoint(g) @ joint.screw(planar)
    w, v = xi[3:], xi[:3]
    if joint.kind == "prismatic":
        return Joint("prismatic", tuple(v))
    point = np.cross(w, v) / (w @ w)  # a point on the axis: v = -w x p
    return Joint("revolute", tuple(w), tuple(point[:2]) if planar else tuple(point))


@arguments()
def block_joints(grasp: Grasp, joints) -> Grasp:
    """The grasp with ``joints`` (indices into the hand's joint vector) frozen at their reference
    angles (``ModelError`` for a URDF hand, an index out of range, or a contact left on a chain
    with no joint before it that the palm could not carry; ``ParameterError`` for indices that are
    not integers: 1.5 or True are not joints)."""
    if not isinstance(grasp, Grasp):
        raise ParameterError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    if not isinstance(grasp.hand, ChainSet):
        raise ModelError(f"{grasp.name}: blocking joints needs a hand of screws (a URDF hand fixes its joints in "
                         f"its file)")
    given = list(joints) if isinstance(joints, (list, tuple, np.ndarray)) else [joints]
    if not given:
        raise ParameterError("joints: expected at least one joint index to block, got none")
    for j in given:
        if isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer)):
            raise ParameterError(f"joints: expected integer joint indices, got {type(j).__name__} {j!r}")
    blocked = sorted({int(j) for j in given})
    if any(not 0 <= j < grasp.n_q for j in blocked):
        raise ModelError(f"{grasp.name}: joints to block must lie in 0..{grasp.n_q - 1}, got {blocked}")
    chains, link_map = [], {}
    for chain in grasp.chains:
        if chain.parent is not None:
            raise ModelError(f"{grasp.name}: blocking joints of a tree of chains is not supported ({chain.name})")
        o = grasp.hand.offset[chain.name]
        kept, g, new_joints, points, moved = [], np.eye(4), [], [], {}
        for k, joint in enumerate(chain.joints):
            if o + k in blocked:
                g = g @ K.exp_twist(_carried(joint, g, grasp.planar).screw(grasp.planar), chain.q_ref[k])
                continue
            moved[k] = len(new_joints)
            new_joints.append(_carried(joint, g, grasp.planar))
            kept.append(k)
            if chain.points is not None:
                points.append(tuple((g @ np.append(chain.points[k], 1.0))[:3]))
        if chain.points is not None:
            points.append(tuple((g @ np.append(chain.points[-1], 1.0))[:3]))
        link_map[chain.name] = {k: max((moved[j] for j in kept if j <= k), default=None) for k in range(len(chain.joints))}
        chains.append(dataclasses.replace(chain, joints=new_joints, q_ref=chain.q_ref[kept],
                                          points=tuple(points) if chain.points is not None else None))
    contacts = [_relinked(grasp, ct, link_map) for ct in grasp.contacts]
    keep = [j for j in range(grasp.n_q) if j not in blocked]
    return dataclasses.replace(grasp, chains=chains, contacts=contacts, hand=None,
                               joint_stiffness=_rows(grasp.joint_stiffness, keep, grasp.n_q, True),
                               synergies=None if grasp.synergies is None else np.asarray(grasp.synergies)[keep],
                               synergy_derivative=None if grasp.synergy_derivative is None
                               else np.asarray(grasp.synergy_derivative)[:, keep],
                               variable_stiffness=_vsa_rows(grasp.variable_stiffness, keep),
                               name=f"{grasp.name} (joints {blocked} blocked)")


def _relinked(grasp, ct, link_map):
    if ct.chain == PALM:
        return ct
    link = link_map[ct.chain][ct.link]
    if link is None:  # every joint up to the contact's link is blocked: the palm carries it
        return dataclasses.replace(ct, chain=PALM, link=None)
    return dataclasses.replace(ct, link=link)


def _rows(value, keep, n, square):
    if value is None:
        return None
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return float(a)
    if a.ndim == 1:
        return a[keep]
    return a[np.ix_(keep, keep)] if square else a[keep]


def _vsa_rows(vsa, keep):
    if vsa is None:
        return None
    return dataclasses.replace(vsa, joints=None if vsa.joints is None else vsa.joints[keep])


@arguments()
def synergy_posture(grasp: Grasp, sigma) -> np.ndarray:
    """q_ref + S sigma (ParameterError without synergies or for a sigma of the wrong size)."""
    if not isinstance(grasp, Grasp):
        raise ParameterError(f"grasp: expected a Grasp, got {type(grasp).__name__}")
    if grasp.synergies is None:
        raise ParameterError(f"{grasp.name}: no synergy matrix to move along")
    S = np.asarray(grasp.synergies, dtype=float)
    s = checks.real_array(sigma, "sigma", shape=(S.shape[1],))  # one value per synergy
    if np.abs(s).max(initial=0.0) > checks.MAX_LENGTH:
        raise ParameterError(f"sigma: values of at most {checks.MAX_LENGTH:g} in magnitude")
    return grasp.q_ref + S @ s


@arguments()
def move_along_synergies(grasp: Grasp, sigma):
    """The hand at the posture q_ref + S sigma (its chains with that reference)."""
    return grasp.hand.at(synergy_posture(grasp, sigma))
