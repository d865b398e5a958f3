"""Model builders: each returns a BlockSystem."""

from .grasp import LEVELS, NAMED_STACKS, grasp
from .humanoid import humanoid

__all__ = ["grasp", "humanoid", "LEVELS", "NAMED_STACKS"]
