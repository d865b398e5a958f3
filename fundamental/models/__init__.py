"""Model builders: each returns a BlockSystem."""

from .grasp import LEVELS, NAMED_STACKS, grasp

__all__ = ["grasp", "LEVELS", "NAMED_STACKS"]
