"""A derivation: the canonical form GEROME-B derived, as Polys over the parameters and the named
intermediates (the inverses of its composite pivots), with the two ways to put values in:
numbers (``evaluate``) and explicit SymPy matrices of scalar symbols (``explicit``).

``fundamental.canonical.CanonicalForm`` adds printing on top; ``numeric_canonical_form``
(``core.dense``) is the independent reference.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..errors import ParameterError, SingularPivot
from .algebra import BlockEvaluator, ExplicitBlockEvaluator
from .expr import Poly, to_sympy, to_text
from .maps import Maps, NumericForm, named_pair
from .params import bind
from .tolerance import numeric_rank


class Derivation(Maps):
    """The symbolic canonical form: maps as Polys over the parameters and named intermediates."""

    def __init__(self, system, result, algebra):
        self.system = system
        self.inputs = result.inputs
        self.outputs = result.dependents
        self.steps = result.steps
        self.policy = result.policy
        self.definitions = algebra.definitions
        self._maps = result.maps
        self._expand = None

    def poly(self, out: str, inp: str) -> Poly:
        """M[out, inp] in the elimination's normal form (zero Poly where the map vanishes)."""
        self._check_pair(out, inp)
        if (out, inp) in self._maps:
            return self._maps[out, inp]
        return Poly.zero(self.system.variable(out).size, self.system.variable(inp).size)

    def map(self, out: str, inp: str, expand: bool = True):
        """D out / d inp as a SymPy matrix expression.

        With ``expand`` the named intermediates are replaced by their definitions, so the
        expression is over the model's parameters only; without, it uses the names of
        ``definitions`` (as printed).
        """
        return to_sympy(self.poly(out, inp), self.expansions() if expand else None)

    def named(self, name: str, expand: bool = True):
        """A named block as a SymPy matrix expression (see ``map`` for ``expand``)."""
        return self.map(*named_pair(self.system, self.inputs, self.outputs, name), expand=expand)

    def named_poly(self, name: str) -> Poly:
        """A named block in the elimination's normal form."""
        return self.poly(*named_pair(self.system, self.inputs, self.outputs, name))

    def expansions(self) -> dict:
        """Named intermediate -> SymPy expression over the parameters (definitions expanded)."""
        if self._expand is None:
            table = {}
            for d in self.definitions:
                table[d.sym] = sp.Inverse(to_sympy(d.block, table))
            self._expand = table
        return self._expand

    def evaluate(self, params: dict) -> "NumericForm":
        """Put numbers into the derived expressions (definitions first, then the maps)."""
        sizes, arrays = bind(self.system, params)
        ev = BlockEvaluator(arrays, sizes)
        for d in self.definitions:
            block = ev(d.block)
            r = numeric_rank(block)
            if r < block.shape[0]:
                raise SingularPivot(
                    f"pivot block {d.sym.name} := ({to_text(d.block)})^-1 (row {d.row}, column "
                    f"{d.column}) is singular on these numbers: numeric rank {r} of {block.shape[0]}",
                    block=d.sym.name, rank=r, size=block.shape[0])
            ev.arrays[d.sym.name] = np.linalg.inv(block)
        maps = {key: ev(p) for key, p in self._maps.items()}
        return NumericForm(self.system, self.inputs, self.outputs, maps, sizes)

    def explicit(self, matrices: dict, simplify: bool = True, pairs=None) -> "NumericForm":
        """The maps as explicit SymPy matrices, given explicit (scalar-symbolic) parameters:
        ``matrices`` maps parameter names to ``sympy.Matrix``. Named intermediates are
        inverted and simplified once each; ``pairs`` restricts the maps computed (default: the
        named blocks available, the costly part being SymPy's simplification).
        Returns the same ``map``/``named`` interface."""
        unknown, missing = set(matrices) - set(self.system.parameters), set(self.system.parameters) - set(matrices)
        if unknown or missing:
            raise ParameterError(f"explicit parameters: unknown {sorted(unknown)}, missing {sorted(missing)}")
        sizes = {}
        for name, m in matrices.items():
            p = self.system.parameters[name]
            for dim, got in zip((p.rows, p.cols), sp.Matrix(m).shape, strict=True):
                dim = sp.sympify(dim)
                if (dim.is_Integer and int(dim) != got) or sizes.setdefault(dim, got) != got:
                    raise ParameterError(f"{name}: shape {sp.Matrix(m).shape} does not fit ({p.rows}, {p.cols})")
        ev = ExplicitBlockEvaluator({k: sp.Matrix(v) for k, v in matrices.items()}, simplify)
        dim = BlockEvaluator({}, sizes).dim
        for d in self.definitions:
            block = ev(d.block, dim(d.block.rows), dim(d.block.cols))
            ev.matrices[d.sym.name] = sp.simplify(block.inv()) if simplify else block.inv()
        pairs = [self.system.named_blocks[n] for n in self.names] if pairs is None else pairs
        maps = {key: ev(p, dim(p.rows), dim(p.cols)) for key, p in self._maps.items() if key in pairs}
        return NumericForm(self.system, self.inputs, self.outputs, maps, sizes)
