"""BlockSystem: a linear homogeneous system Phi x = 0 with named block rows and columns.

A BlockSystem is data. Builders (``fundamental.models``) produce it; GEROME-B, the printers,
the numeric solvers and codegen consume it without knowing which builder made it.
Blocks are SymPy matrix expressions over the declared parameters; absent blocks are zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .. import checks
from ..checks import arguments
from ..errors import ModelError
from .expr import Sym, from_sympy
from .sizes import MAX_SIZE, same_size

KINDS = ("force", "displacement", "wrench")


def _check_size(value, what: str):
    """A size is a positive integer or a SymPy expression; text would be evaluated by SymPy, so
    it is refused (``core.sizes.size`` turns a name into a symbol)."""
    if isinstance(value, bool) or not isinstance(value, (int, sp.Expr)) or (isinstance(value, int)
                                                                             and not 0 < value <= MAX_SIZE):
        raise ModelError(f"{what}: a size must be a positive integer up to {MAX_SIZE} or a SymPy expression "
                         f"(sympy.Symbol('n_c', integer=True, positive=True)), got {value!r}")
STRUCTURES = ("spd", "general", "deficient")  # deficient: square, but never invertible (a load's derivative)


@arguments()
@dataclass(frozen=True)
class Variable:
    """A block column: one physical variable (a small variation around the equilibrium)."""

    name: str
    size: object
    kind: str
    meaning: str = ""

    def __post_init__(self):
        _check_size(self.size, f"size of variable {self.name}")

    def tex(self) -> str:
        """The variable's name in LaTeX."""
        return sp.latex(sp.Symbol(self.name))


ROLES = ("constitutive", "equilibrium", "congruence", "")


@arguments()
@dataclass(frozen=True)
class Equation:
    """A block row. ``role`` (constitutive, equilibrium, congruence) guides the pivot policies
    named after the structural-analysis methods (see ``gerome``); it never changes a result."""

    name: str
    size: object
    meaning: str = ""
    role: str = ""

    def __post_init__(self):
        _check_size(self.size, f"size of equation {self.name}")


@arguments()
@dataclass(frozen=True)
class Parameter:
    """A coefficient matrix symbol. ``spd`` ones are declared symmetric positive definite;
    ``preload`` ones are preload (geometric-stiffness) terms: small against the stiffnesses in a
    random instance, and the first to be left out of a model without preload. ``deficient`` ones
    are square but rank deficient by nature (W = d(w_0)/du has no translation columns): their
    random instances have half rank, so that no pivot rests on one alone."""

    name: str
    rows: object
    cols: object
    structure: str = "general"
    meaning: str = ""
    preload: bool = False

    def __post_init__(self):
        _check_size(self.rows, f"rows of parameter {self.name}")
        _check_size(self.cols, f"cols of parameter {self.name}")
        checks.choice(self.structure, f"structure of parameter {self.name}", STRUCTURES)

    def sym(self) -> Sym:
        """The symbol the elimination's normal form uses for this parameter."""
        spd = self.structure == "spd"
        return Sym(self.name, self.rows, self.cols, symmetric=spd, invertible=spd, spd=spd)

    def sympy(self) -> sp.MatrixSymbol:
        """The SymPy matrix symbol builders write blocks with."""
        return sp.MatrixSymbol(self.name, self.rows, self.cols)


@dataclass
class BlockSystem:
    """Ordered variables and equations, parameters, and a sparse table of blocks.

    ``blocks`` maps (equation name, variable name) to a SymPy matrix expression.
    ``default_inputs`` are the independent variables of the model's canonical form;
    ``named_blocks`` maps a physical name to the (output, input) pair of its map;
    ``pivot_names`` suggests names for the intermediates GEROME-B introduces per column;
    ``generic_sizes`` gives integer values of the size symbols at which "generically
    invertible" is checked numerically; ``fixed_sizes`` names the sizes the model fixed to
    integers (``n_w = 6`` for a spatial grasp); ``block_symbols`` gives the symbol a paper
    writes for a named block (``grasp_compliance`` -> ``C_g``), which printers and generated C
    use; ``bodies`` lists the (displacement, external wrench) variable pair of every floating
    body, in model order.
    """

    title: str
    variables: tuple
    equations: tuple
    parameters: dict
    blocks: dict
    default_inputs: tuple
    named_blocks: dict = field(default_factory=dict)
    pivot_names: dict = field(default_factory=dict)
    generic_sizes: dict = field(default_factory=dict)
    fixed_sizes: dict = field(default_factory=dict)
    block_symbols: dict = field(default_factory=dict)
    bodies: tuple = ()

    def __post_init__(self):
        self.title = checks.text(self.title, "title")
        for what, items, kind in (("variables", self.variables, Variable), ("equations", self.equations, Equation),
                                  ("default_inputs", self.default_inputs, str)):
            if isinstance(items, (str, bytes)) or not isinstance(items, (list, tuple)) \
                    or not all(isinstance(x, kind) for x in items):
                raise ModelError(f"{what}: expected a sequence of {kind.__name__}s, got {type(items).__name__} "
                                 f"{items!r:.60}")
        if not isinstance(self.parameters, dict) or not all(isinstance(x, Parameter) for x in self.parameters.values()):
            raise ModelError(f"parameters: expected a dict of Parameters, got {type(self.parameters).__name__} "
                             f"{self.parameters!r:.60}")
        if isinstance(self.bodies, (str, bytes)) or not isinstance(self.bodies, (list, tuple)) or not all(
                isinstance(b, (list, tuple)) and len(b) == 2 and all(isinstance(v, str) for v in b) for b in self.bodies):
            raise ModelError(f"bodies: expected (displacement, wrench) pairs of variable names, got "
                             f"{type(self.bodies).__name__} {self.bodies!r:.60}")
        if not isinstance(self.blocks, dict):
            raise ModelError(f"blocks: expected a dict (equation, variable) -> block, got {type(self.blocks).__name__}")
        self.variables = tuple(self.variables)
        self.equations = tuple(self.equations)
        self._check()
        used = self.size_symbols()
        self.generic_sizes = {s: v for s, v in self.generic_sizes.items() if s in used}

    # -- validation ---------------------------------------------------------------------
    def _check(self):
        for item in (*self.variables, *self.equations):
            _check_size(item.size, f"{type(item).__name__.lower()} {item.name}")
        for p in self.parameters.values():
            _check_size(p.rows, f"parameter {p.name} (rows)")
            _check_size(p.cols, f"parameter {p.name} (columns)")
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ModelError(f"duplicate variable names in {names}")
        for v in self.variables:
            if v.kind not in KINDS:
                raise ModelError(f"variable {v.name}: kind {v.kind!r} is not one of {KINDS}")
        for e in self.equations:
            if e.role not in ROLES:
                raise ModelError(f"equation {e.name}: role {e.role!r} is not one of {ROLES}")
        for p in self.parameters.values():
            if p.structure not in STRUCTURES:
                raise ModelError(f"parameter {p.name}: structure {p.structure!r} is not one of {STRUCTURES}")
            if p.structure == "spd" and not same_size(p.rows, p.cols):
                raise ModelError(f"parameter {p.name} is declared SPD but has shape ({p.rows}, {p.cols})")
        for (e, v), block in self.blocks.items():
            eq, var = self.equation(e), self.variable(v)
            if not (same_size(block.rows, eq.size) and same_size(block.cols, var.size)):
                raise ModelError(
                    f"block ({e}, {v}) has shape ({block.rows}, {block.cols}); "
                    f"row {e} has size {eq.size} and column {v} has size {var.size}")
            unknown = {s.name for s in block.free_symbols if isinstance(s, sp.MatrixSymbol)} - set(self.parameters)
            if unknown:
                raise ModelError(f"block ({e}, {v}) uses undeclared symbols {sorted(unknown)}")
        for i in self.default_inputs:
            self.variable(i)
        for out, inp in self.named_blocks.values():
            self.variable(out)
            self.variable(inp)
        for name in self.block_symbols:
            if name not in self.named_blocks:
                raise ModelError(f"block symbol for {name!r}, which is not a named block of {self.title}")
        for pair in self.bodies:
            for v in pair:
                self.variable(v)

    # -- lookup -------------------------------------------------------------------------
    def variable(self, name: str) -> Variable:
        """The variable (block column) of that name; ModelError naming the variables otherwise."""
        for v in self.variables:
            if v.name == name:
                return v
        raise ModelError(f"unknown variable {name!r}; this system has {[v.name for v in self.variables]}")

    def equation(self, name: str) -> Equation:
        """The equation (block row) of that name; ModelError naming the equations otherwise."""
        for e in self.equations:
            if e.name == name:
                return e
        raise ModelError(f"unknown equation {name!r}; this system has {[e.name for e in self.equations]}")

    def block(self, eq: str, var: str):
        """The SymPy block of row ``eq`` and column ``var`` (ZeroMatrix where absent)."""
        e, v = self.equation(eq), self.variable(var)
        return self.blocks.get((eq, var), sp.ZeroMatrix(e.size, v.size))

    @property
    def variable_names(self) -> tuple:
        """The variables' names, in column order."""
        return tuple(v.name for v in self.variables)

    @property
    def n_rows(self):
        """The total number of scalar rows (a size expression)."""
        return sp.expand(sum(e.size for e in self.equations))

    @property
    def n_cols(self):
        """The total number of scalar columns (a size expression)."""
        return sp.expand(sum(v.size for v in self.variables))

    @property
    def n_inputs(self):
        """Dimension of the solution space when the system has full row rank."""
        return sp.expand(self.n_cols - self.n_rows)

    def syms(self) -> dict:
        """Parameter name -> its symbol in the elimination's normal form."""
        return {name: p.sym() for name, p in self.parameters.items()}

    def poly_blocks(self) -> dict:
        """Blocks in the elimination's normal form, keyed by (row index, column index)."""
        syms = self.syms()
        row = {e.name: i for i, e in enumerate(self.equations)}
        col = {v.name: j for j, v in enumerate(self.variables)}
        out = {}
        for (e, v), block in self.blocks.items():
            p = from_sympy(block, syms)
            if not p.is_zero():
                out[row[e], col[v]] = p
        return out

    def size_symbols(self) -> set:
        """Every size symbol (n_c, n_q, ...) the variables and equations use."""
        sizes = [v.size for v in self.variables] + [e.size for e in self.equations]
        return set().union(*(sp.sympify(s).free_symbols for s in sizes))

    # -- display ------------------------------------------------------------------------
    def matrix(self) -> sp.BlockMatrix:
        """The coefficient matrix as a SymPy BlockMatrix (rows and columns in model order)."""
        return sp.BlockMatrix([[self.block(e.name, v.name) for v in self.variables]
                               for e in self.equations])

    def describe(self) -> str:
        """Variables, equations (as sums of blocks) and parameters, as plain text."""
        lines = [self.title, "", "variables:"]
        for v in self.variables:
            lines.append(f"  {v.name:8s} {str(v.size):6s} {v.kind:12s} {v.meaning}")
        lines += ["", "equations:"]
        for e in self.equations:
            terms = []
            for v in self.variables:
                if (e.name, v.name) in self.blocks:
                    b = self.blocks[e.name, v.name]
                    terms.append(f"({sp.sstr(b)}) {v.name}")
            lines.append(f"  {e.name:22s} {' + '.join(terms)} = 0")
        lines += ["", "parameters:"]
        for p in self.parameters.values():
            lines.append(f"  {p.name:8s} ({p.rows} x {p.cols}) {p.structure:8s} {p.meaning}")
        lines += ["", f"default inputs: {', '.join(self.default_inputs)}"]
        return "\n".join(lines)

    def __str__(self):
        return self.describe()

    def latex(self) -> str:
        """The block matrix Phi and the variable vector, as in docs/theory/fge.md."""
        cols = " & ".join(v.tex() for v in self.variables)
        body = []
        for e in self.equations:
            cells = []
            for v in self.variables:
                b = self.blocks.get((e.name, v.name))
                cells.append(sp.latex(b) if b is not None else "0")
            body.append(" & ".join(cells))
        matrix = "\\begin{bmatrix}" + " \\\\ ".join(body) + "\\end{bmatrix}"
        return f"\\Phi = {matrix}, \\quad x = \\begin{{bmatrix}}{cols}\\end{{bmatrix}}^T"

    def _repr_latex_(self):
        return f"$\\displaystyle {self.latex()}$"
