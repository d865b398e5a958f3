"""Canonical forms: x_D = M x_I with M[a, b] = d a / d b (MATH.md 2).

``canonical_form`` derives M symbolically with GEROME-B; ``CanonicalForm.evaluate`` puts numbers
into the derived expressions; ``numeric_canonical_form`` is the independent reference, a dense
solve of the whole numeric coefficient matrix. Both numeric results are ``NumericForm``s with
the same ``map`` / ``named`` methods.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from . import gerome, printing
from .algebra import equilibrate, Evaluator, numeric_rank
from .errors import InadmissibleInputs, ModelError, ParameterError, SingularPivot
from .expr import Poly, to_sympy
from .params import bind


def _named_pair(system, inputs, outputs, name):
    if name not in system.named_blocks:
        raise ModelError(f"unknown named block {name!r}; {system.title} names {sorted(system.named_blocks)}")
    out, inp = system.named_blocks[name]
    if inp not in inputs or out not in outputs:
        raise InadmissibleInputs(f"{name} is M[{out}, {inp}], which needs {inp} among the inputs; "
                                 f"this canonical form has inputs ({', '.join(inputs)})")
    return out, inp


class _Maps:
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
        return self.map(*_named_pair(self.system, self.inputs, self.outputs, name))


class CanonicalForm(_Maps):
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
        """d out / d inp as a SymPy matrix expression.

        With ``expand`` the named intermediates are replaced by their definitions, so the
        expression is over the model's parameters only; without, it uses the names of
        ``definitions`` (as printed).
        """
        return to_sympy(self.poly(out, inp), self.expansions() if expand else None)

    def named(self, name: str, expand: bool = True):
        return self.map(*_named_pair(self.system, self.inputs, self.outputs, name), expand=expand)

    def named_poly(self, name: str) -> Poly:
        """A named block in the elimination's normal form."""
        return self.poly(*_named_pair(self.system, self.inputs, self.outputs, name))

    def expansions(self) -> dict:
        """Named intermediate -> SymPy expression over the parameters (definitions expanded)."""
        if self._expand is None:
            table = {}
            for d in self.definitions:
                table[d.sym] = sp.Inverse(to_sympy(d.block, table))
            self._expand = table
        return self._expand

    def trace(self) -> str:
        """The pivot plan, one line per step: column, row, pivot kind and block."""
        head = f"GEROME-B on {self.system.title}, inputs ({', '.join(self.inputs)}), policy {self.policy}"
        return "\n".join([head] + [str(s) for s in self.steps])

    def evaluate(self, params: dict) -> "NumericForm":
        """Put numbers into the derived expressions (definitions first, then the maps)."""
        sizes, arrays = bind(self.system, params)
        ev = Evaluator(arrays, sizes)
        for d in self.definitions:
            block = ev(d.block)
            r = numeric_rank(block)
            if r < block.shape[0]:
                raise SingularPivot(
                    f"pivot block {d.sym.name} := ({printing.text(d.block)})^-1 (row {d.row}, column "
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
        from .algebra import ExplicitEvaluator

        unknown, missing = set(matrices) - set(self.system.parameters), set(self.system.parameters) - set(matrices)
        if unknown or missing:
            raise ParameterError(f"explicit parameters: unknown {sorted(unknown)}, missing {sorted(missing)}")
        sizes = {}
        for name, m in matrices.items():
            p = self.system.parameters[name]
            for dim, got in zip((p.rows, p.cols), sp.Matrix(m).shape):
                dim = sp.sympify(dim)
                if (dim.is_Integer and int(dim) != got) or sizes.setdefault(dim, got) != got:
                    raise ParameterError(f"{name}: shape {sp.Matrix(m).shape} does not fit ({p.rows}, {p.cols})")
        ev = ExplicitEvaluator({k: sp.Matrix(v) for k, v in matrices.items()}, simplify)
        dim = Evaluator({}, sizes).dim
        for d in self.definitions:
            block = ev(d.block, dim(d.block.rows), dim(d.block.cols))
            ev.matrices[d.sym.name] = sp.simplify(block.inv()) if simplify else block.inv()
        pairs = [self.system.named_blocks[n] for n in self.names] if pairs is None else pairs
        maps = {key: ev(p, dim(p.rows), dim(p.cols)) for key, p in self._maps.items() if key in pairs}
        return NumericForm(self.system, self.inputs, self.outputs, maps, sizes)

    # -- printing -----------------------------------------------------------------------
    def text(self) -> str:
        return printing.document(self, "text")

    def latex(self) -> str:
        return printing.document(self, "latex")

    def markdown(self) -> str:
        return printing.document(self, "markdown")

    def _repr_latex_(self):
        return printing.notebook_latex(self)

    def __str__(self):
        return self.text()


class NumericForm(_Maps):
    """A canonical form on numbers: ``map(out, inp)`` is an array."""

    def __init__(self, system, inputs, outputs, maps: dict, sizes: dict):
        self.system, self.inputs, self.outputs = system, tuple(inputs), tuple(outputs)
        self._maps, self.sizes = maps, sizes

    def _dim(self, name):
        return int(sp.sympify(self.system.variable(name).size).subs(self.sizes))

    def map(self, out: str, inp: str) -> np.ndarray:
        self._check_pair(out, inp)
        if (out, inp) in self._maps:
            return self._maps[out, inp]
        return np.zeros((self._dim(out), self._dim(inp)))

    def pairs(self):
        return [(o, i) for o in self.outputs for i in self.inputs]


def canonical_form(system, inputs=None, generic_sizes=None, policies=None) -> CanonicalForm:
    """GEROME-B on ``system`` with the given inputs (default: the model's, MATH.md 2).

    ``generic_sizes`` (size name -> integer) sets where generic invertibility is checked;
    ``policies`` restricts the pivot policies tried (all by default; the most compact wins).
    """
    if generic_sizes is not None:
        by_name = {str(s): s for s in system.size_symbols()}
        generic_sizes = {by_name.get(str(k), k): v for k, v in generic_sizes.items()}
    result, algebra = gerome.plan(system, inputs, generic_sizes, policies)
    return CanonicalForm(system, result, algebra)


def numeric_canonical_form(system, params: dict, inputs=None) -> NumericForm:
    """The reference: M = -Phi_D^{-1} Phi_I from a dense solve of the whole numeric matrix."""
    inputs = gerome.check_inputs(system, inputs)
    sizes, arrays = bind(system, params)
    ev = Evaluator(arrays, sizes)
    phi = gerome.dense(system, ev)
    cols = gerome.column_slices(system, sizes)
    deps = [v.name for v in system.variables if v.name not in inputs]
    phi_d = np.hstack([phi[:, cols[n]] for n in deps])
    phi_i = np.hstack([phi[:, cols[n]] for n in inputs])
    r = numeric_rank(equilibrate(phi_d))
    if phi_d.shape[0] != phi_d.shape[1] or r < phi_d.shape[1]:
        raise SingularPivot(f"Phi_D ({phi_d.shape[0]} x {phi_d.shape[1]}) for inputs ({', '.join(inputs)}) "
                            f"is singular on these numbers: numeric rank {r}", block="Phi_D", rank=r,
                            size=phi_d.shape[1])
    m = -np.linalg.solve(phi_d, phi_i)
    maps, at = {}, 0
    for out in deps:
        n = cols[out].stop - cols[out].start
        col_at = 0
        for inp in inputs:
            k = cols[inp].stop - cols[inp].start
            maps[out, inp] = m[at:at + n, col_at:col_at + k]
            col_at += k
        at += n
    return NumericForm(system, inputs, deps, maps, sizes)
