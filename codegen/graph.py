"""Lowering a canonical form to a CasADi graph: products, sums, transposes, identities, and
solves with factorizations computed once, never an explicit inverse.

The maps are lowered from the factored trees of the formula IR (``fundamental.forms.tree``),
the forms a paper shows, evaluated right to left so that every intermediate has as many
columns as the input it is applied to. A named intermediate ``C := X^{-1}`` becomes one
factorization of ``X`` (Cholesky where ``X`` is proved SPD, Householder QR otherwise) and a
triangular solve wherever ``C`` multiplies something. Factorizations and solves are small SX
functions: inlined into flattened scalar code (shape ``sx``), or called as kernels from a
matrix graph (shape ``mx``; large ones there become CasADi linear solvers). Each factorization
reports its pivots (or its solves their residuals), so that the C wrapper can return an error
code for a singular block instead of NaNs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import sympy as sp

from fundamental import forms
from fundamental.core.algebra import BlockEvaluator
from fundamental.core.expr import Atom
from fundamental.core.sizes import size_values
from fundamental.errors import ModelError, ParameterError
from fundamental.forms import Prod, Sum

from . import estimate, kernels

STRUCTURES = ("dense", "diagonal", "symmetric", "zero")
# The core's outputs after the maps: the kernels' pivots, the linear solvers' residuals, and every
# factorization's data for its condition estimate (ESTIMATORS)
HEALTH = ("pivots", "residuals", "conditioning")
# How the C estimates kappa_1 of each factorization's scaled block, from what the core writes:
# cholesky: L (n x n, column-major), diag(X), ||S^-1 X S^-1||_1 (S = diag(X)^(1/2));
# qr: the reflectors and R (n x 2n), beta (n), the column 1-norms of X (n);
# lu: X itself (n x n) for a linear-solver factor, whose factors stay inside CasADi's solver;
# plu: the LU with partial pivoting of X C^-1 (n x n) and its row swaps (n), from a kernel (kernels.py).
# ratio: a diagonal stiffness's max(d) / min(d), its condition number (no factorization).
ESTIMATORS = ("cholesky", "qr", "lu", "plu", "ratio")
SHAPES = ("sx", "mx", "kernel", "auto")
#: the code shapes in words, for the stages of a generation
SHAPE_WORDS = {"sx": "flattened scalar code", "mx": "kernel calls", "kernel": "loop kernels"}


@dataclass(frozen=True)
class InputSpec:
    """An input of the generated evaluator: its shape, declared structure and meaning; a pose's
    ``quaternion`` (start, stop): the entries that must not vanish (normalized where used)."""
    name: str
    rows: int
    cols: int
    structure: str
    meaning: str
    quaternion: tuple | None = None

    @property
    def sparsity(self) -> ca.Sparsity:
        """The CasADi sparsity pattern of the declared structure."""
        if self.structure == "diagonal":
            return ca.Sparsity.diag(self.rows)
        if self.structure == "symmetric":
            return ca.Sparsity.lower(self.rows)
        return ca.Sparsity.dense(self.rows, self.cols)

    @property
    def nnz(self) -> int:
        """How many values the C entry point reads for this input."""
        return self.sparsity.nnz()

    @property
    def layout(self) -> str:
        """How those values are laid out, in words (for the header)."""
        return {"dense": f"{self.rows} x {self.cols}, column-major",
                "diagonal": f"the {self.rows} diagonal entries of a {self.rows} x {self.rows} diagonal matrix",
                "symmetric": f"the lower triangle of a symmetric {self.rows} x {self.rows} matrix, "
                             f"column by column ({self.nnz} values)"}[self.structure]


@dataclass(frozen=True)
class OutputSpec:
    """An output: its C name, the map it holds, shape, physical name and formula."""
    name: str  # C identifier
    out: str
    inp: str
    rows: int
    cols: int
    physical: str
    formula: str


@dataclass(frozen=True)
class FactorSpec:
    """A factorization the evaluator computes: its block, size, method and pivots' offset."""
    name: str
    n: int
    method: str  # cholesky | qr
    formula: str
    offset: int  # of its pivots in the pivots output; -1 for a linear-solver factor
    estimator: str = "cholesky"  # how the C estimates its condition number: ESTIMATORS
    data: int = 0  # where its data for the estimate starts in the conditioning output

    @property
    def unrolled(self) -> bool:
        """Whether the C's estimate for it is written out for its order (estimate.unrolled)."""
        return estimate.unrolled(self)

    @property
    def data_size(self) -> int:
        """Doubles of the conditioning output this factorization fills (ESTIMATORS)."""
        n = self.n
        return {"cholesky": n * n + n + 1, "qr": 2 * n * n + 2 * n, "lu": n * n, "plu": n * n + n,
                "ratio": 1}[self.estimator]


@dataclass
class Spec:
    """What the generated evaluator takes and returns (the typed spec the templates read)."""

    name: str
    shape: str
    title: str
    inputs_of_map: tuple
    sizes: dict
    inputs: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    factors: list = field(default_factory=list)
    n_residuals: int = 0

    @property
    def n_conditioning(self) -> int:
        """Doubles of the conditioning output (every factorization's data for its estimate)."""
        return sum(f.data_size for f in self.factors)

    @property
    def solved_factors(self) -> list:
        """The factorizations whose inverse's norm the C estimates (all but the ratios)."""
        return [f for f in self.factors if f.estimator != "ratio"]

    @property
    def largest_factor(self) -> int:
        """The order of the largest factorization (0 if none): the estimator's scratch."""
        return max((f.n for f in self.solved_factors), default=0)

    @property
    def looped_factors(self) -> list:
        """The solved factorizations the C estimates with its loops (those not written out,
        estimate.unrolled): the generic helpers are emitted for them alone."""
        return [f for f in self.solved_factors if not estimate.unrolled(f)]

    @property
    def looped_cholesky(self) -> bool:
        """Whether a looped factorization solves with a Cholesky factor (two vectors at once)."""
        return any(f.estimator == "cholesky" for f in self.looped_factors)

    @property
    def lu_factor(self) -> int:
        """The order of the largest block the C factors itself (LU) for its estimate, or 0."""
        return max((f.n for f in self.factors if f.estimator == "lu"), default=0)

    @property
    def kernel_factors(self) -> list:
        """The factorizations flattened into kernels (those that report pivots)."""
        return [f for f in self.factors if f.offset >= 0]

    @property
    def n_pivots(self) -> int:
        """How many pivots the flattened factorizations report."""
        return sum(f.n for f in self.kernel_factors)


# -- argument checks --------------------------------------------------------------------
def resolve_structure(system, structure) -> dict:
    """{parameter: structure}; every parameter not named is dense."""
    structure = dict(structure or {})
    for name, kind in structure.items():
        if name not in system.parameters:
            raise ParameterError(f"structure names unknown parameter {name!r}; {system.title} has "
                                 f"{sorted(system.parameters)}")
        if kind not in STRUCTURES:
            raise ParameterError(f"structure {name}={kind!r}: unknown structure; choose from {STRUCTURES}")
        p = system.parameters[name]
        if kind in ("diagonal", "symmetric") and sp.sympify(p.rows) != sp.sympify(p.cols):
            raise ParameterError(f"structure {name}={kind}: {name} is not square ({p.rows} x {p.cols})")
        if kind == "zero" and p.structure == "spd":
            raise ParameterError(f"structure {name}=zero: {name} is a stiffness and must be invertible")
    return {name: structure.get(name, "dense") for name in system.parameters}


def resolve_outputs(cf, outputs) -> list:
    """'named', 'all', or pairs (out, inp) / strings 'out:inp' -> list of (out, inp)."""
    if outputs in (None, "named"):
        pairs = [cf.system.named_blocks[n] for n in cf.names]
        if not pairs:
            raise ParameterError(f"no named block has its input among ({', '.join(cf.inputs)}); "
                                 f"pass outputs='all' or a list of 'out:inp' pairs")
        return pairs
    if outputs == "all":
        return [(o, i) for o in cf.outputs for i in cf.inputs]
    if isinstance(outputs, str):
        outputs = [o.strip() for o in outputs.split(",")]
        if not all(outputs):  # an empty item is refused, never dropped
            raise ParameterError(f"outputs {','.join(outputs)!r}: an empty item; separate the 'out:inp' pairs by one ','")
    if isinstance(outputs, (str, bytes)) or not hasattr(outputs, "__iter__"):
        raise ParameterError(f"outputs: 'named', 'all', or a list of 'out:inp' pairs, got {outputs!r}")
    outputs = list(outputs)
    if not outputs:
        raise ParameterError("outputs: no map chosen (an empty list); pass 'named', 'all' or 'out:inp' pairs")
    pairs = []
    for item in outputs:
        if not isinstance(item, str) and not (isinstance(item, (tuple, list)) and len(item) == 2):
            raise ParameterError(f"outputs: {item!r} is not an 'out:inp' pair")
        o, sep, i = item.partition(":") if isinstance(item, str) else (item[0], ":", item[1])
        if not sep:
            raise ParameterError(f"output {item!r}: write it as out:inp (e.g. f:sigma_r)")
        if o not in cf.outputs or i not in cf.inputs:
            raise ParameterError(f"output {o}:{i} is not a map of this canonical form: outputs are "
                                 f"{cf.outputs}, inputs {cf.inputs}")
        pairs.append((o, i))
    if len(set(pairs)) != len(pairs):
        raise ParameterError(f"outputs {outputs} name a map twice")
    return pairs


# -- factorizations as SX kernels ---------------------------------------------------------
def _cholesky(n: int, scaled: bool = True) -> ca.Function:
    """X = L L^T, its pivots, and what the condition estimate needs (see below)."""
    X = ca.SX.sym("X", n, n)
    L = ca.SX.zeros(n, n)
    d = ca.SX.zeros(n, 1)
    for j in range(n):
        s = X[j, j] - sum((L[j, k] ** 2 for k in range(j)), ca.SX(0))
        d[j] = s
        L[j, j] = ca.sqrt(s)
        for i in range(j + 1, n):
            L[i, j] = (X[i, j] - sum((L[i, k] * L[j, k] for k in range(j)), ca.SX(0))) / L[j, j]
    # what the condition estimate needs beside L: the diagonal of X (the symmetric scaling
    # S = diag(X)^(1/2)) and ||S^-1 X S^-1||_1 of the scaled block (unit diagonal), in the lower
    # triangle the factorization reads; unscaled (a stiffness): S = I and ||X||_1
    r = [1 / ca.sqrt(X[j, j]) if scaled else ca.SX(1) for j in range(n)]
    columns = [r[j] * sum((ca.fabs(X[max(i, j), min(i, j)]) * r[i] for i in range(n)), ca.SX(0)) for j in range(n)]
    diag = [X[j, j] if scaled else ca.SX(1) for j in range(n)]
    aux = ca.vertcat(*diag, ca.mmax(ca.vertcat(*columns)))
    return ca.Function(f"cholesky_{n}{'' if scaled else '_unscaled'}", [X], [L, d, aux], ["X"], ["L", "pivots", "aux"])


def _householder(n: int) -> ca.Function:
    """X = Q R; packs the reflectors v_k (below and on the diagonal) with beta_k and R."""
    X = ca.SX.sym("X", n, n)
    A = ca.SX(X)
    V = ca.SX.zeros(n, n)
    beta = ca.SX.zeros(n, 1)
    piv = ca.SX.zeros(n, 1)
    for k in range(n):
        x = A[k:, k]
        norm = ca.sqrt(ca.sumsqr(x))
        alpha = -ca.if_else(x[0] >= 0, 1, -1) * norm
        v = ca.vertcat(x[0] - alpha, x[1:]) if n - k > 1 else x - alpha
        vtv = ca.sumsqr(v)
        b = ca.if_else(vtv > 0, 2 / vtv, 0)
        A[k:, k:] = A[k:, k:] - b * ca.mtimes(v, ca.mtimes(v.T, A[k:, k:]))
        A[k, k] = alpha
        V[k:, k] = v
        beta[k] = b
        piv[k] = ca.fabs(alpha)
    R = ca.triu(A)
    # what the condition estimate needs beside the factors: the column 1-norms c_j of X (the
    # column scaling X diag(c)^-1 has unit 1-norm)
    aux = ca.vertcat(*[ca.sum1(ca.fabs(X[:, j])) for j in range(n)])
    return ca.Function(f"householder_{n}", [X], [ca.horzcat(V, R), beta, piv, aux], ["X"],
                       ["VR", "beta", "pivots", "aux"])


def _lower_solve(L, B):
    n = L.shape[0]
    Y = [None] * n
    for i in range(n):
        acc = B[i, :]
        for k in range(i):
            acc = acc - L[i, k] * Y[k]
        Y[i] = acc / L[i, i]
    return ca.vertcat(*Y)


def _upper_solve(U, B):
    n = U.shape[0]
    Y = [None] * n
    for i in reversed(range(n)):
        acc = B[i, :]
        for k in range(i + 1, n):
            acc = acc - U[i, k] * Y[k]
        Y[i] = acc / U[i, i]
    return ca.vertcat(*Y)


def _cholesky_solve(n: int, m: int) -> ca.Function:
    L, B = ca.SX.sym("L", n, n), ca.SX.sym("B", n, m)
    x = _upper_solve(L.T, _lower_solve(L, B))
    return ca.Function(f"cholesky_solve_{n}_{m}", [L, B], [x])


def _householder_solve(n: int, m: int, transpose: bool) -> ca.Function:
    VR, beta, B = ca.SX.sym("VR", n, 2 * n), ca.SX.sym("beta", n, 1), ca.SX.sym("B", n, m)
    V, R = VR[:, :n], VR[:, n:]

    def reflect(Y, k):
        v = V[k:, k]
        return ca.vertcat(Y[:k, :], Y[k:, :] - beta[k] * ca.mtimes(v, ca.mtimes(v.T, Y[k:, :])))

    Y = B
    if not transpose:  # X x = B: x = R^{-1} Q^T B
        for k in range(n):
            Y = reflect(Y, k)
        x = _upper_solve(R, Y)
    else:  # X^T x = B: x = Q R^{-T} B
        Y = _lower_solve(R.T, Y)
        for k in reversed(range(n)):
            Y = reflect(Y, k)
        x = Y
    return ca.Function(f"householder_solve_{n}_{m}{'_t' if transpose else ''}", [VR, beta, B], [x])


# In matrix graphs (shape mx) a factorization costing more flops than this is no flattened
# kernel but a CasADi linear solver (loops in C): a flattened 48 x 48 QR alone is ~300k lines.
FLAT_KERNEL_FLOPS = 25_000
FACTOR_FLOPS = {"cholesky": lambda n: 2 * n**3 / 3, "qr": lambda n: 8 * n**3 / 3}


class Factor:
    """One factorization of a named intermediate's block X, and solves with it.

    Flattened kernels factor X once and report its pivots. Linear-solver factors (large X in
    a matrix graph) are refactored per solve and checked a posteriori: the relative residual
    ||X x - B|| / (||X|| ||x|| + ||B||) of each solve is reported instead.
    """

    def __init__(self, lowering, X, method: str, scaled: bool = True):
        self.lowering, self.method, self.n, self.X = lowering, method, X.shape[0], X
        self.linsol = not lowering.inline and FACTOR_FLOPS[method](self.n) > FLAT_KERNEL_FLOPS
        self.pivots, self.residuals, self.estimate_only = None, [], False
        if self.linsol:  # the C estimates the condition from its own LU of X (ESTIMATORS)
            self.conditioning = ca.vec(ca.densify(X))
            return
        if method == "cholesky":
            make = lowering.kernel(("chol", self.n, scaled), lambda: _cholesky(self.n, scaled))
            self.L, self.pivots, aux = make(X)
            self.conditioning = ca.vertcat(ca.vec(self.L), aux)
        else:
            self.VR, self.beta, self.pivots, aux = lowering.kernel(("qr", self.n), lambda: _householder(self.n))(X)
            self.conditioning = ca.vertcat(ca.vec(self.VR), self.beta, aux)

    @property
    def estimator(self) -> str:
        """How the C estimates its condition number (ESTIMATORS)."""
        return "lu" if self.linsol else self.method

    def solve(self, B, transpose: bool = False):
        """X^{-1} B (or X^{-T} B) with this factorization."""
        n, m = self.n, B.shape[1]
        if self.linsol:  # a placeholder now; solves are merged per factor in ``resolve``
            x = ca.MX.sym(f"{PLACEHOLDER}{len(self.lowering.pending)}", n, m)
            self.lowering.pending.append((x, self, B, transpose and self.method != "cholesky"))
            return x
        if self.method == "cholesky":  # X symmetric: X^T = X
            return self.lowering.kernel(("chols", n, m), lambda: _cholesky_solve(n, m))(self.L, B)
        f = self.lowering.kernel(("qrs", n, m, transpose), lambda: _householder_solve(n, m, transpose))
        return f(self.VR, self.beta, B)


class Ratio:
    """A diagonal stiffness in the accuracy estimate: no factorization, its condition number
    max(d) / min(d) computed in the core (the estimator ``ratio``)."""

    method, estimator, linsol, estimate_only, pivots, residuals = "ratio", "ratio", False, True, None, []

    def __init__(self, K):
        d = ca.diag(K)
        self.n, self.conditioning = K.shape[0], ca.mmax(d) / ca.mmin(d)


PLACEHOLDER = "_solve_"


def resolve(pending: list, exprs: list) -> list:
    """Replace the placeholders of linear-solver solves by real solves, one per factor and
    dependency level: all right-hand sides of one factorization that do not depend on each
    other's results share one call (a linear solver refactors at every call)."""
    index = {x.name(): k for k, (x, *_rest) in enumerate(pending)}
    deps = [{index[v.name()] for v in ca.symvar(ca.vertcat(ca.vec(f.X), ca.vec(B))) if v.name() in index}
            for _, f, B, _ in pending]
    level = [None] * len(pending)

    def depth(k):
        if level[k] is None:
            level[k] = 1 + max((depth(j) for j in deps[k]), default=-1)
        return level[k]
    for k in range(len(pending)):
        depth(k)
    names, values = [], []
    for lv in sorted(set(level)):
        groups = {}
        for k in (k for k in range(len(pending)) if level[k] == lv):
            _, f, _, transpose = pending[k]
            groups.setdefault((id(f), transpose), []).append(k)
        for ks in groups.values():
            f, transpose = pending[ks[0]][1], pending[ks[0]][3]
            A, Bs = f.X.T if transpose else f.X, [pending[k][2] for k in ks]
            if names:
                A, *Bs = ca.graph_substitute([A, *Bs], names, values)
            B = ca.horzcat(*Bs)
            x = ca.solve(A, B, "ldl" if f.method == "cholesky" else "qr")
            scale = ca.norm_fro(A) * ca.norm_fro(x) + ca.norm_fro(B)
            f.residuals.append(ca.norm_fro(ca.mtimes(A, x) - B) / scale)
            at = 0
            for k, Bk in zip(ks, Bs, strict=True):
                names.append(pending[k][0])
                values.append(x[:, at:at + Bk.shape[1]])
                at += Bk.shape[1]
    return ca.graph_substitute(exprs, names, values) if names else exprs


# -- the size of the generated code, before any work ----------------------------------------
#: The most elements (matrix entries of the inputs, the named intermediates and the outputs) an
#: evaluator is generated for. Every element is in the generated C: the test program writes each
#: input and output value as a decimal literal, and the evaluator holds CasADi's sparsity pattern
#: of each dense block (an index per entry) and works on each entry. Measured on
#: soft_synergy_elastic at n_c = 1000, n_q = 200 (1.3e6 elements): 38 MB of C, 51 s and 1.8 GB of
#: memory to generate, then 12 s and 0.5 GB for gcc -O2; all grow linearly, so past 4e6 elements
#: the generation alone needs more memory than a workstation has and the compiler minutes (and
#: past 2^31, CasADi's int indices overflow: the raw std::bad_alloc at n_c = 10^9).
MAX_ELEMENTS = 4 * 10**6


def _entries(p, sizes: dict, structure: str = "dense") -> int:
    rows, cols = shape_at(p, sizes)
    return {"zero": 0, "diagonal": rows, "symmetric": rows * (rows + 1) // 2}.get(structure, rows * cols)


def element_count(system, sizes: dict, cf=None, structure=None, outputs=None) -> dict:
    """The elements an evaluator of ``system`` holds at ``sizes`` (integers, no graph built):
    ``inputs`` (every parameter, by its declared structure), and with the canonical form ``cf``
    ``intermediates`` (the named blocks, dense) and ``outputs`` (the chosen maps, dense)."""
    values = size_values(system, sizes)
    by_name = {**system.fixed_sizes, **{str(k): v for k, v in values.items()}}
    kinds = resolve_structure(system, structure)
    count = {"inputs": sum(_entries(p, by_name, kinds[n]) for n, p in system.parameters.items())}
    if cf is not None:
        count["intermediates"] = sum(_entries(d.block, by_name) for d in cf.definitions)
        count["outputs"] = sum(_entries(cf.poly(o, i), by_name) for o, i in resolve_outputs(cf, outputs))
    return count


def check_elements(system, sizes: dict, name: str = "sizes", cf=None, structure=None, outputs=None) -> int:
    """The evaluator's element count (``element_count``), refused above ``MAX_ELEMENTS``.

    Raises:
        ParameterError: starting with ``name`` and the sizes, with the count, before any work.
    """
    count = element_count(system, sizes, cf, structure, outputs)
    total = sum(count.values())
    if total > MAX_ELEMENTS:
        given = ", ".join(f"{k}={v}" for k, v in sizes.items())
        parts = ", ".join(f"{k} {v:.3g}" for k, v in count.items())
        raise ParameterError(f"{name} {given}: the evaluator would hold {total:.3g} elements ({parts}), more than "
                             f"the {MAX_ELEMENTS:.0e} whose generated C can be built (codegen.graph.MAX_ELEMENTS); "
                             "choose smaller sizes")
    return total


# -- the lowering ------------------------------------------------------------------------
class _Shapes:
    """Columns of the nodes of a factored tree (needs ``self.dim``): what the lowering and the
    flop estimate both ask."""

    def width(self, fs: tuple) -> int:
        """Columns of a product of factors."""
        for f in reversed(fs):
            c = self.cols(f)
            if c is not None:
                return c
        return None

    def cols(self, node):
        """Columns of an Atom, a Prod or a Sum (None for a sum of identities)."""
        if isinstance(node, Atom):
            return self.dim(node.shape[1])
        if isinstance(node, Prod):
            return self.width(node.factors)
        for t in node.terms:
            if t.factors:
                return self.cols(t.factors[-1])
        return None


class Lowering(_Shapes):
    """Evaluates factored trees on CasADi symbols, memoizing every product suffix."""

    def __init__(self, cf, sizes: dict, structure: dict, shape: str):
        self.cf, self.sizes, self.structure = cf, sizes, structure
        self.X = ca.SX if shape == "sx" else ca.MX
        self.inline, self.shape = shape == "sx", shape
        self.kernels, self.memo, self.pending = {}, {}, []
        self.dim = BlockEvaluator({}, sizes).dim  # sizes as integers, cached
        self.symbols, self.values, self.factors = {}, {}, {}
        for name, p in cf.system.parameters.items():
            r, c = self.dim(p.rows), self.dim(p.cols)
            kind = structure[name]
            if kind == "zero":
                self.values[name] = self.X(r, c)
                continue
            spec = InputSpec(name, r, c, kind, p.meaning)
            sym = self.X.sym(name, spec.sparsity)
            self.symbols[name] = (spec, sym)
            self.values[name] = ca.tril2symm(sym) if kind == "symmetric" else sym



    def factorize(self, X, method: str, scaled: bool = True):
        """A factorization of X: loop kernels in the ``kernel`` shape (kernels.KernelFactor), else
        flattened SX kernels or a linear solver (Factor)."""
        if self.shape == "kernel":
            return kernels.KernelFactor(self, X, method, scaled)
        return Factor(self, X, method, scaled)

    def kernel(self, key, make):
        """A callable of the SX function built once per ``key`` (inlined in sx, a call in mx)."""
        if key not in self.kernels:
            self.kernels[key] = make()
        f = self.kernels[key]
        if self.inline:
            return lambda *args: _as_tuple(f.call(list(args)))
        return lambda *args: _as_tuple(f(*args))

    # sizes of tree nodes
    def define(self, d):
        """Lower a named intermediate C := X^{-1}: one factorization of X."""
        X = self.value_of(forms.tree(d.block), self.dim(d.block.rows))
        method = "cholesky" if d.sym.spd else "qr"
        self.factors[d.sym.name] = self.factorize(X, method)

    def value_of(self, node, n: int):
        """The matrix of a tree (Sum or Prod) with ``n`` rows."""
        if isinstance(node, Sum):
            return sum((self.apply_term(t, (), n) for t in node.terms[1:]), self.apply_term(node.terms[0], (), n))
        return self.apply_term(node, (), n)

    def apply_term(self, t: Prod, rest: tuple, n: int):
        """The coefficient times (the term's factors, then ``rest``) with ``n`` rows."""
        return float(t.coeff) * self.apply(t.factors + rest, n)

    def apply(self, fs: tuple, n: int):
        """The product of the factors ``fs`` (a tuple of Atoms and Sums); ``n`` its rows."""
        key = (fs, n)  # the empty product is an identity of n rows
        if key in self.memo:
            return self.memo[key]
        if not fs:
            value = self.X(ca.DM.eye(n))
        else:
            head, rest = fs[0], fs[1:]
            if isinstance(head, Sum):
                width = self.cols(head)
                if rest and self.width(rest) < width:
                    # distribute over a thin right-hand side: every term stays thin
                    value = sum((self.apply_term(t, rest, n) for t in head.terms[1:]),
                                self.apply_term(head.terms[0], rest, n))
                else:  # the sum's matrix once (shared by every product it starts), then the rest
                    value = self.apply((head,), n) if rest else sum(
                        (self.apply_term(t, (), n) for t in head.terms[1:]), self.apply_term(head.terms[0], (), n))
                    if rest:
                        value = ca.mtimes(value, self.apply(rest, width))
            elif head.sym.name in self.factors:
                if head.inv:  # C^{-1} would be X itself; the printer never writes it
                    raise ModelError(f"the inverse of the named intermediate {head.sym.name} appears in a map")
                right = self.apply(rest, self.dim(head.shape[1]))
                value = self.factors[head.sym.name].solve(right, transpose=head.T)
            elif head.inv:  # K^{-1} of a declared stiffness: a solve, not an inverse
                right = self.apply(rest, self.dim(head.shape[1]))
                value = self.parameter_solve(head.sym.name, right)
            else:
                value = self.atom(head)
                if rest:
                    value = ca.mtimes(value, self.apply(rest, self.cols(head)))
        self.memo[key] = value
        return value

    def atom(self, a: Atom):
        """The symbol (or its transpose) of a parameter."""
        v = self.values[a.sym.name]
        return v.T if a.T else v

    def condition_stiffnesses(self):
        """A Cholesky of every full stiffness the maps multiply by but never solve with, for the
        accuracy estimate only: a product K v amplifies the error of v by up to the condition of K
        that no diagonal scaling removes (a diagonal K amplifies nothing; it needs none)."""
        for name, p in self.cf.system.parameters.items():
            key = ("parameter", name)
            if p.structure != "spd" or key in self.factors or self.structure[name] == "zero":
                continue
            if self.structure[name] == "diagonal":
                self.factors[key] = Ratio(self.values[name])
            else:
                self.factors[key] = self.factorize(ca.densify(self.values[name]), "cholesky", scaled=False)
                self.factors[key].estimate_only = True

    def parameter_solve(self, name: str, right):
        """K^{-1} B for a stiffness K: reciprocals if diagonal, else one Cholesky factor."""
        v = self.values[name]
        if self.structure[name] == "diagonal":
            return ca.mtimes(ca.diag(1 / ca.diag(v)), right)
        key = ("parameter", name)
        if key not in self.factors:
            self.factors[key] = self.factorize(ca.densify(v), "cholesky", scaled=False)
        return self.factors[key].solve(right)


def _as_tuple(r):
    if isinstance(r, (list, tuple)):
        return r[0] if len(r) == 1 else tuple(r)
    return r


def shape_at(p, sizes: dict) -> tuple:
    """A parameter's integer shape at sizes keyed by name (``Spec.sizes``)."""
    import sympy as sp

    subs = {sp.Symbol(k, integer=True, positive=True): v for k, v in sizes.items()}
    return tuple(int(sp.sympify(d).subs(subs)) for d in (p.rows, p.cols))


def c_name(system, out: str, inp: str, physical: str) -> str:
    """The C identifier of an output: the named block's symbol (``C_g``), else ``M_out_inp``."""
    return system.block_symbols.get(physical, "") or f"M_{out}_{inp}"


def build(cf, sizes: dict, structure=None, outputs=None, shape="sx", name="evaluator"):
    """The CasADi function of the chosen maps and its Spec (before any C is written)."""
    system = cf.system
    sizes = size_values(system, sizes)
    structure = resolve_structure(system, structure)
    pairs = resolve_outputs(cf, outputs)
    if shape not in ("sx", "mx", "kernel"):
        raise ParameterError(f"shape must be sx, mx or kernel here, got {shape!r}")
    low = Lowering(cf, sizes, structure, shape)
    for d in cf.definitions:
        low.define(d)
    named = {v: k for k, v in system.named_blocks.items()}
    spec = Spec(name, shape, system.title, cf.inputs,
                {**system.fixed_sizes, **{str(k): v for k, v in sizes.items()}})
    outs = []
    for o, i in pairs:
        poly = cf.poly(o, i)
        r, c = low.dim(poly.rows), low.dim(poly.cols)
        value = low.X(r, c) if poly.is_zero() else low.value_of(forms.tree(poly), r)
        outs.append(ca.densify(value))
        physical = named.get((o, i), "")
        spec.outputs.append(OutputSpec(c_name(system, o, i, physical), o, i, r, c, physical, forms.text(poly)))
    low.condition_stiffnesses()
    # the kernels' pivots and every factor's data for the condition estimate may depend on
    # linear-solver results too: resolve them with the outputs
    # (an estimate-only factor's pivots decide nothing: a stiffness past the pivot test is inaccurate, code 5)
    kernel_pivots = [f.pivots for f in low.factors.values() if f.pivots is not None and not f.estimate_only]
    conditioning = [f.conditioning for f in low.factors.values()]
    if low.pending:
        resolved = resolve(low.pending, outs + kernel_pivots + conditioning)
        outs, rest = resolved[:len(outs)], resolved[len(outs):]
        kernel_pivots, conditioning = rest[:len(kernel_pivots)], rest[len(kernel_pivots):]
    kernel_pivots = iter(kernel_pivots)
    offset, data, pivots, residuals = 0, 0, [], []
    formulas = {d.sym.name: forms.text(d.block) for d in cf.definitions}
    for key, f in low.factors.items():
        # a named intermediate C := X^{-1} factors X; a stiffness K^{-1} factors K
        label, formula = (key, formulas[key]) if isinstance(key, str) else (key[1], key[1])
        method = f"{'ldl' if f.method == 'cholesky' else 'qr'} linear solver" if f.linsol else f.method
        if f.method == "ratio":
            method = "diagonal: its condition max(d) / min(d), for the accuracy estimate"
        elif f.method == "lu":
            method = "lu with partial pivoting of the column-scaled block"
        elif f.estimate_only:
            method += " (for the accuracy estimate: the maps multiply by it)"
        estimator = f.estimator
        has_pivots = f.pivots is not None and not f.estimate_only
        spec.factors.append(FactorSpec(label, f.n, method, formula, offset if has_pivots else -1, estimator, data))
        data += spec.factors[-1].data_size
        residuals += f.residuals
        if has_pivots:
            pivots.append(next(kernel_pivots))
            offset += f.n
    spec.n_residuals = len(residuals)
    spec.inputs = [s for s, _ in low.symbols.values()]
    ins = [sym for _, sym in low.symbols.values()]
    health = [ca.vertcat(*pivots) if pivots else low.X(0, 1), ca.vertcat(*residuals) if residuals else low.X(0, 1),
              ca.densify(ca.vertcat(*conditioning)) if conditioning else low.X(0, 1)]
    fn = ca.Function(f"{name}_core", ins, outs + health,
                     [s.name for s in spec.inputs], [s.name for s in spec.outputs] + list(HEALTH))
    return fn, spec


def reference_values(cf, spec: Spec, params: dict) -> dict:
    """Expected outputs for ``params`` by the symbolic path (cf.evaluate), for the test program."""
    num = cf.evaluate(params)
    return {o.name: np.asarray(num.map(o.out, o.inp), dtype=float) for o in spec.outputs}


# -- the size of the scalar graph, estimated without building it ---------------------------------
class _Estimate(_Shapes):
    """Floating-point operations of the lowering of ``Lowering.apply``, counted on the trees with
    the same memo (a shared suffix is counted once) and the same order of evaluation."""

    def __init__(self, cf, sizes: dict, structure: dict):
        self.dim = BlockEvaluator({}, sizes).dim
        self.structure, self.memo = structure, set()
        self.named = {d.sym.name for d in cf.definitions}

    def value(self, node, n) -> float:
        terms = node.terms if isinstance(node, Sum) else (node,)
        return sum(self.apply(t.factors, n) for t in terms) + n * (self.cols(node) or n) * (len(terms) - 1)

    def apply(self, fs, n) -> float:
        key = (fs, n)
        if not fs or key in self.memo:
            return 0.0
        self.memo.add(key)
        head, rest = fs[0], fs[1:]
        m = self.width(rest) or n if rest else (self.cols(head) or n)
        if isinstance(head, Sum):
            k = self.cols(head) or n
            return self.value(head, n) + (2.0 * n * k * m if rest else 0.0) + self.apply(rest, k)
        k = self.dim(head.shape[1])
        if head.sym.name in self.named or head.inv:
            diagonal = head.inv and self.structure.get(head.sym.name) == "diagonal"
            own = k * m if diagonal else 4.0 * k * k * m  # two triangular solves (or QR's reflections)
        else:
            own = (n * m if self.structure.get(head.sym.name) == "diagonal" else 2.0 * n * k * m) if rest else 0.0
        return own + self.apply(rest, k)


def estimated_flops(cf, sizes: dict, structure=None, outputs=None) -> float:
    """The floating-point operations of the scalar (sx) lowering of the chosen maps, from the
    factored trees alone: factorizations n^3 (Cholesky) or 4 n^3 / 3 (QR), products 2 n k m,
    solves 4 k^2 m. Cheap at any size; ``emit`` uses it to choose the shape without building a
    graph that may not fit in memory."""
    system = cf.system
    sizes = size_values(system, sizes)
    structure = resolve_structure(system, structure)
    est = _Estimate(cf, sizes, structure)
    flops = 0.0
    for d in cf.definitions:
        n = est.dim(d.block.rows)
        flops += est.value(forms.tree(d.block), n) + (n ** 3 / 3 if d.sym.spd else 4 * n ** 3 / 3)
    for o, i in resolve_outputs(cf, outputs):
        poly = cf.poly(o, i)
        if not poly.is_zero():
            flops += est.value(forms.tree(poly), est.dim(poly.rows))
    return flops
