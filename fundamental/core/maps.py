"""Canonical forms as maps: x_D = M x_I with M[a, b] = d a / d b (docs/theory/canonical-forms.md).

What every canonical form shares, symbolic or numeric: its system, inputs and outputs, and the
lookup of a map by its variable pair or by its physical name (``grasp_compliance``, ...).
``NumericForm`` is a canonical form on numbers.
"""

from __future__ import annotations

import numpy as np

from ..errors import InadmissibleInputs, ModelError
from .sizes import dim


def named_pair(system, inputs, outputs, name):
    """The (output, input) pair of a named block, checked against a form's inputs and outputs."""
    if name not in system.named_blocks:
        raise ModelError(f"unknown named block {name!r}; {system.title} names {sorted(system.named_blocks)}")
    out, inp = system.named_blocks[name]
    if inp not in inputs or out not in outputs:
        raise InadmissibleInputs(f"{name} is M[{out}, {inp}], which needs {inp} among the inputs; "
                                 f"this canonical form has inputs ({', '.join(inputs)})")
    return out, inp


class Maps:
    """What symbolic and numeric canonical forms share: names, inputs, outputs, lookup."""

    def _check_pair(self, out, inp):
        if inp not in self.inputs:
            raise ModelError(f"{inp!r} is not an input of this canonical form; inputs are {self.inputs}")
        if out not in self.outputs:
            raise ModelError(f"{out!r} is not an output of this canonical form; outputs are {self.outputs}")

    @property
    def names(self) -> list:
        """The physical names available with these inputs."""
        return [n for n, (o, i) in self.system.named_blocks.items() if i in self.inputs and o in self.outputs]

    def named(self, name: str):
        """A map by its physical name (``grasp_compliance``, ``controllable_internal_forces``...).

        Raises:
            ModelError: the system names no such block.
            InadmissibleInputs: the block's input is not among this form's inputs.
        """
        return self.map(*named_pair(self.system, self.inputs, self.outputs, name))


class NumericForm(Maps):
    """A canonical form on numbers: ``map(out, inp)`` is an array; ``accuracy`` (where known)
    estimates how far the maps may be from the exact ones (``core.linalg.Accuracy``)."""

    def __init__(self, system, inputs, outputs, maps: dict, sizes: dict, accuracy=None):
        self.system, self.inputs, self.outputs = system, tuple(inputs), tuple(outputs)
        self._maps, self.sizes = maps, sizes
        self.accuracy = accuracy  # core.linalg.Accuracy, where the path that made it estimates one

    def _dim(self, name):
        return dim(self.system.variable(name).size, self.sizes)

    def map(self, out: str, inp: str) -> np.ndarray:
        """D out / d inp as an array (zeros where the map vanishes)."""
        self._check_pair(out, inp)
        if (out, inp) in self._maps:
            return self._maps[out, inp]
        return np.zeros((self._dim(out), self._dim(inp)))

    def pairs(self):
        """Every (output, input) pair of this form."""
        return [(o, i) for o in self.outputs for i in self.inputs]
