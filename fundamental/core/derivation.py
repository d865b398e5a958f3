"""A derivation: the canonical form GEROME-B derived, as Polys over the parameters and the named
intermediates (the inverses of its composite pivots), with the two ways to put values in:
numbers (``evaluate``) and explicit SymPy matrices of scalar symbols (``explicit``).

``fundamental.canonical.CanonicalForm`` adds printing on top; ``numeric_canonical_form``
(``core.dense``) is the independent reference.
"""

from __future__ import annotations

import sympy as sp
from sympy.polys.matrices.exceptions import DMError
from sympy.polys.polyerrors import CoercionFailed, PolificationFailed

from .. import checks
from ..errors import ParameterError, SingularPivot
from .algebra import BlockEvaluator
from .dense import assess_form, warn_if_inaccurate
from .exact import exact_matrix
from .expr import Poly, to_sympy, to_text
from .linalg import Factorization
from .maps import Maps, NumericForm, named_pair
from .params import bind
from .rational import ExplicitBlockEvaluator

#: what SymPy's exact arithmetic raises on a singular block (a non-invertible matrix, a zero
#: divisor): reported as a singular pivot, not as SymPy's own error
_EXACT_FAILURES = (ZeroDivisionError, DMError, PolificationFailed, CoercionFailed)

def _check_exact_spd(name: str, m: sp.Matrix):
    """A stiffness given exactly: square and symmetric; positive definite by Sylvester's
    criterion when its entries are numbers; with symbols, no diagonal entry the symbols'
    assumptions make negative or zero (-k with k positive: a positive definite matrix has a
    positive diagonal), the rest left to those assumptions."""
    if m.rows != m.cols or (m - m.T).applyfunc(sp.simplify) != sp.zeros(m.rows, m.cols):
        raise ParameterError(f"{name}: a stiffness must be symmetric (SPD), got a non-symmetric {m.shape} matrix")
    for i in range(m.rows):
        if m[i, i].is_positive is False:
            raise ParameterError(f"{name}: a stiffness must be positive definite (SPD); its diagonal entry [{i}, {i}] "
                                 f"= {m[i, i]} is not positive")
    if not m.free_symbols and not all(m[:k, :k].det() > 0 for k in range(1, m.rows + 1)):
        raise ParameterError(f"{name}: a stiffness must be positive definite (SPD); a leading minor is not positive")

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

    def evaluate(self, params: dict, accuracy: bool = True) -> "NumericForm":
        """Put numbers into the derived expressions: definitions first, each a factorization of
        its block (never an inverse), then the maps, evaluated with solves.

        With ``accuracy`` (the default) the result carries its ``Accuracy`` (the maps' backward
        error in the whole system and the condition of Phi_D) and warns (``AccuracyWarning``)
        when the estimated error exceeds ``ACCURACY_RTOL``.

        Raises:
            ParameterError: bad parameters (``core.params.bind``); ``accuracy`` not a bool.
            SingularPivot: a pivot block is singular to working precision (named, with its formula).
        """
        accuracy = checks.flag(accuracy, "accuracy")
        sizes, arrays = bind(self.system, params)
        ev = BlockEvaluator(arrays, sizes)
        for d in self.definitions:
            label = f"pivot block {d.sym.name} := ({to_text(d.block)})^-1 (row {d.row}, column {d.column})"
            ev.define(d.sym.name, Factorization(ev(d.block), label, d.sym.name))
        maps = {key: ev(p) for key, p in self._maps.items()}
        form = NumericForm(self.system, self.inputs, self.outputs, maps, sizes)
        if accuracy:
            form.accuracy = assess_form(form, ev)
            warn_if_inaccurate(form, "the closed forms")
        return form

    def explicit(self, matrices: dict, simplify: bool = True, pairs=None) -> "NumericForm":
        """The maps as explicit SymPy matrices, given explicit (scalar-symbolic) parameters.

        Every product, sum and inverse is exact over the rational functions of the symbols, the
        sines and cosines of an angle bound by sin^2 + cos^2 = 1 (``core.rational``): each entry
        comes out in lowest terms, in a form that is unique, in well under a second for a hand.

        Args:
            matrices: parameter name -> ``sympy.Matrix`` of exact expressions (every parameter).
            simplify: factor every entry (else expanded numerator over denominator).
            pairs: the (output, input) maps to compute (default: the named blocks available).

        Returns:
            A NumericForm whose maps are SymPy matrices (the same ``map``/``named`` interface).

        Raises:
            ParameterError: a parameter is missing, unknown, not exact (text is refused, never
                evaluated; a boolean such as ``sympy.true`` is not a number), or of a shape that
                does not fit the model; a stiffness that is not symmetric or is provably not
                positive definite (``_check_exact_spd``).
        """
        if not isinstance(matrices, dict):
            raise ParameterError(f"explicit parameters must be a dict from names to matrices, got {type(matrices).__name__}")
        unknown, missing = set(matrices) - set(self.system.parameters), set(self.system.parameters) - set(matrices)
        if unknown or missing:
            raise ParameterError(f"explicit parameters: unknown {sorted(unknown)}, missing {sorted(missing)}")
        matrices = {k: exact_matrix(v, k) for k, v in matrices.items()}  # text is refused, never evaluated
        simplify = checks.flag(simplify, "simplify")
        for name, m in matrices.items():  # a stiffness is symmetric, and positive definite when it is all numbers
            if self.system.parameters[name].structure == "spd":
                _check_exact_spd(name, m)
        sizes = {}
        for name, m in matrices.items():
            p = self.system.parameters[name]
            for dim, got in zip((p.rows, p.cols), m.shape, strict=True):
                dim = sp.sympify(dim)
                if (dim.is_Integer and int(dim) != got) or sizes.setdefault(dim, got) != got:
                    raise ParameterError(f"{name}: shape {m.shape} does not fit ({p.rows}, {p.cols})")
        ev = ExplicitBlockEvaluator(matrices, factor=simplify)
        dim = BlockEvaluator({}, sizes).dim
        try:
            for d in self.definitions:
                ev.define(d.sym.name, ev(d.block, dim(d.block.rows), dim(d.block.cols)))
        except _EXACT_FAILURES as e:
            raise SingularPivot(f"matrices: a pivot block is singular on these explicit parameters "
                                f"({type(e).__name__}: {' '.join(str(e).split())[:120]})") from None
        pairs = [self.system.named_blocks[n] for n in self.names] if pairs is None else list(pairs)
        unknown = [p for p in pairs if p not in self._maps]
        if unknown:
            raise ParameterError(f"pairs: {unknown[:3]} are not maps of this canonical form; it has {sorted(self._maps)[:6]} ...")
        try:
            maps = {key: ev.sympy(ev(p, dim(p.rows), dim(p.cols))) for key, p in self._maps.items() if key in pairs}
        except _EXACT_FAILURES as e:
            raise SingularPivot(f"matrices: a pivot block is singular on these explicit parameters "
                                f"({type(e).__name__}: {' '.join(str(e).split())[:120]})") from None
        return NumericForm(self.system, self.inputs, self.outputs, maps, sizes)
