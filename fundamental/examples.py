"""The thesis grasp examples, as editable ``Grasp`` descriptions (``load(name)``)."""

from __future__ import annotations

import numpy as np

from .errors import ModelError
from .hand import Chain, Contact, Grasp, revolute


def precision_grasp(L=1.0, R=1.0, theta=np.pi / 3, k_q=10.0, k_c=10.0, k_sigma=10.0,
                    synergies=None, preload=((1.0, 1.0), (-1.0, 1.0))) -> Grasp:
    """Thesis 2.10.1 (IJRR 2013, 9.1): a planar two-fingered hand, each finger two links of
    length L, holding a circle of radius R with the fingertips (planar hard fingers).

    Finger 1 has joints at (0, 0) and (0, L), finger 2 at (n, 0) and (n, L), with
    n = 2 (R + L cos theta); at the reference q = 0 the second links point at angle theta
    towards the object. The object frame is at the circle centre, axes parallel to the palm;
    contact frames are aligned with the palm. ``synergies`` None: fully actuated (elastic
    joints, inputs q_r); otherwise an n_q x n_s synergy matrix with synergy stiffness k_sigma.
    """
    n = 2 * (R + L * np.cos(theta))
    tip_y = L + L * np.sin(theta)
    chains = [Chain("finger1", [revolute((0.0, 0.0)), revolute((0.0, L))]),
              Chain("finger2", [revolute((n, 0.0)), revolute((n, L))])]
    contacts = [Contact("finger1", 1, (L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c, preload[0] if preload else None),
                Contact("finger2", 1, (n - L * np.cos(theta), tip_y), 0.0, "hard_finger", k_c,
                        preload[1] if preload else None)]
    g = Grasp(chains, contacts, object_position=(n / 2, tip_y), planar=True, joint_stiffness=k_q,
              synergies=synergies, synergy_stiffness=k_sigma if synergies is not None else None,
              name="precision-grasp")
    g.object_shape = ("circle", R)
    return g


# Two symmetric postural synergies for the two-finger hand: the proximal joints close
# together (q1 = sigma_1, q3 = -sigma_1), the distal ones likewise (our choice; the thesis
# excerpt does not give S).
TWO_SYNERGIES = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])

EXAMPLES = {"precision-grasp": precision_grasp}
VARIANTS = {"precision-grasp": {"fully actuated": {}, "two synergies": {"synergies": TWO_SYNERGIES}}}


def load(name: str, **kwargs) -> Grasp:
    """An example grasp by name (keyword arguments change its parameters)."""
    if name not in EXAMPLES:
        raise ModelError(f"unknown example {name!r}; examples are {sorted(EXAMPLES)}")
    return EXAMPLES[name](**kwargs)
