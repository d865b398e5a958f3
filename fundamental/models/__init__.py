"""Model builders: each returns a BlockSystem. ``wholebody`` is the one builder (docs/theory/flme.md);
``grasp`` (docs/theory/fge.md) and ``humanoid`` (docs/theory/flme.md) are presets of it."""

from .actuation import LEVELS, NAMED_STACKS
from .grasp import grasp
from .humanoid import humanoid
from .wholebody import Body, Chains, Contacts, humanoid_with_box, wholebody

__all__ = ["grasp", "humanoid", "humanoid_with_box", "wholebody", "Body", "Chains", "Contacts", "LEVELS",
           "NAMED_STACKS"]
