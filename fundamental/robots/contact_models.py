"""Contact models: which components of the contact wrench a contact transmits (one table for
hands and humanoids).

In the contact frame, whose z axis is the contact normal (a planar grasp's normal is its y
axis), a wrench is (f_x, f_y, f_z, m_x, m_y, m_z). A model transmits::

    | model          | also called | spatial components            | planar components  |
    |----------------|-------------|-------------------------------|--------------------|
    | frictionless   |             | f_z (1)                       | f_y (1)            |
    | hard_finger    | point       | f_x, f_y, f_z (3)             | f_x, f_y (2)       |
    | soft_finger    |             | f_x, f_y, f_z, m_z (4)        | (none in a plane)  |
    | complete       | surface     | all six (6)                   | f_x, f_y, m_z (3)  |

Grasps (``robots.hands``) express the components in the contact frame; humanoids
(``robots.humanoid``) in world axes at the contact point, the soft finger's moment being the one
about the surface normal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import checks
from ..errors import ModelError


@dataclass(frozen=True)
class ContactModel:
    """A row of the table: the components transmitted, spatial and planar (None: not planar)."""

    name: str
    spatial: tuple
    planar: tuple | None
    alias: str = ""

    @property
    def forces(self) -> int:
        """How many force components it transmits (spatial)."""
        return sum(1 for i in self.spatial if i < 3)

    @property
    def moments(self) -> str:
        """``none``, ``normal`` (the moment about the normal) or ``full``."""
        n = len(self.spatial) - self.forces
        return "none" if n == 0 else "normal" if n == 1 else "full"


MODELS = {m.name: m for m in (
    ContactModel("frictionless", (2,), (1,)),
    ContactModel("hard_finger", (0, 1, 2), (0, 1), alias="point"),
    ContactModel("soft_finger", (0, 1, 2, 5), None),
    ContactModel("complete", (0, 1, 2, 3, 4, 5), (0, 1, 5), alias="surface"),
)}
ALIASES = {m.alias: m.name for m in MODELS.values() if m.alias}


def contact_model(name: str, planar: bool = False) -> ContactModel:
    """The model of that name (or alias); refused with the list of names when unknown or not
    available in the plane."""
    model = MODELS.get(ALIASES.get(name, name)) if isinstance(name, str) else None
    choices = sorted(n for n, m in MODELS.items() if m.planar is not None or not planar)
    if model is None or (planar and model.planar is None):
        aliases = ", ".join(f"{a} = {n}" for a, n in ALIASES.items())
        raise ModelError(f"contact model {name!r} is not one of {choices} ({aliases}) "
                         f"({'planar' if planar else 'spatial'})")
    return model


def selection(name: str, planar: bool) -> np.ndarray:
    """B_i (6 x c_i): the wrench components a contact transmits, in its contact frame (columns of
    the identity on twist/wrench coordinates)."""
    m = contact_model(name, checks.flag(planar, "planar"))
    return np.eye(6)[:, list(m.planar if planar else m.spatial)]


class ModelFields:
    """What a contact with a model name in ``kind`` derives from it (HumanoidContact,
    embedded.GraspForceContact): its row of the table and how many components it transmits."""

    @property
    def model(self):
        """The row of the contact-model table (``robots.contact_models``)."""
        return contact_model(self.kind)

    @property
    def dim(self) -> int:
        """Force components transmitted."""
        return len(self.model.spatial)
