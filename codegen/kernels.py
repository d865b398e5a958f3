"""The ``kernel`` code shape: the matrix graph of the ``mx`` shape with its block operations as
loop kernels of fixed sizes that a compiler vectorizes.

Why: the ``mx`` shape calls CasADi's generic helpers (a dense product whose inner loop strides
through memory, a sparse QR for large blocks, solves flattened into scalar code) and ran at the
scalar flop bound while numpy's BLAS used the vector units (benchmarks/evaluate.py). Here each
product, factorization and solve is a C function written for its sizes: restrict pointers,
compile-time trip counts, unit-stride inner loops over a column (column-major, as CasADi lays
out every matrix). Plain C99: gcc and clang vectorize it at -O3 on a host, a microcontroller's
compiler runs the same loops one lane wide. No library is carried in the folder: BLASFEO (the
small-matrix library that would do this by hand-written assembly) is on neither PyPI nor
Debian, and loops the compiler vectorizes kept the folder one portable C file (measured by
benchmarks/evaluate.py: at Allegro's sizes times 4 the kernel shape ran 94 us with the loader's
flags and 65 us with -march=native, against 505 us for mx and 321 us for numpy on the closed forms).

How: the lowering (``graph.Lowering`` with shape ``kernel``) factors a block by calling a CasADi
function named ``kernel_<what>_<sizes>`` that stands for the kernel: its CasADi body is a
placeholder (it returns NaN: the shape's CasADi function is a device to write C, not to be
evaluated by CasADi), and ``rewrite`` replaces that body in CasADi's C by a call of the kernel,
then the calls of CasADi's dense product by calls of fixed-size ones. CasADi keeps what it does
well: the graph, the work vector, copies and sparse bookkeeping.

The factorizations: a Cholesky where the block is proved SPD, else an LU with partial pivoting
of the column-scaled block B = X C^-1 (C the column 1-norms of X): half the flops of the
Householder QR the other shapes use, and the factors are those the condition estimate solves
with (the estimator ``plu``: no second factorization for the estimate). Each factor is one
vector F, which the solves read whole:

* Cholesky (n): L by columns (n^2), L^T by columns (n^2, so that the solve with L^T runs down
  columns too), the pivots (n: X_jj less the squares of L_j's row, before the square root),
  then the estimate's data: diag(X) (n, or ones unscaled) and ||S^-1 X S^-1||_1 (1);
* LU (n): L (unit, below the diagonal) and U by columns, LAPACK's layout (n^2), the row swaps
  (n, as doubles), the pivots |U_kk| (n), the column scaling C (n).
"""

from __future__ import annotations

import re

import casadi as ca

PREFIX = "kernel_"  # of the CasADi functions that stand for kernels (their names carry the sizes)


def factor_size(method: str, n: int) -> int:
    """Doubles of a factor vector F (see the module's docstring)."""
    return 2 * n * n + 2 * n + 1 if method == "cholesky" else n * n + 3 * n


def _placeholder(name: str, inputs: list, rows: int, cols: int, scratch: int = 0) -> ca.Function:
    """A CasADi function of the given input shapes named ``name``, whose C body ``rewrite``
    replaces; evaluated by CasADi it returns NaN (never taken for a result)."""
    args = [ca.MX.sym(f"i{k}", r, c) for k, (r, c) in enumerate(inputs)]
    f = ca.Function(name, args, [ca.MX.nan(rows, cols)])
    # CasADi hands a function sz_w doubles of work: the kernel's scratch (solve_scratch) lives there
    assert f.sz_w() >= scratch, (name, f.sz_w(), scratch)
    return f


class KernelFactor:
    """One factorization of a block X in the ``kernel`` shape, and solves with it (the interface
    of ``graph.Factor``): ``pivots`` and ``conditioning`` are slices of the factor vector."""

    linsol, residuals = False, []

    def __init__(self, lowering, X, method: str, scaled: bool = True):
        n = X.shape[0]
        self.lowering, self.n, self.X, self.estimate_only = lowering, n, X, False
        self.method = "cholesky" if method == "cholesky" else "lu"
        self.estimator = "cholesky" if self.method == "cholesky" else "plu"
        self.scaled = scaled
        tag = f"{self.method}_{n}{'' if scaled or self.method != 'cholesky' else '_unscaled'}"
        size = factor_size(self.method, n)
        make = lowering.kernel(("kernel", tag), lambda: _placeholder(f"{PREFIX}{tag}", [(n, n)], size, 1))
        self.F = make(ca.densify(X))
        if self.method == "cholesky":
            self.pivots = self.F[2 * n * n:2 * n * n + n]
            self.conditioning = ca.vertcat(self.F[:n * n], self.F[2 * n * n + n:])
        else:
            self.pivots = self.F[n * n + n:n * n + 2 * n]
            self.conditioning = self.F[:n * n + n]

    def solve(self, B, transpose: bool = False):
        """X^{-1} B (or X^{-T} B): one call of the solve kernel for all of B's columns."""
        n, m = self.n, B.shape[1]
        transpose = transpose and self.method != "cholesky"  # X symmetric: X^T = X
        tag = f"{self.method}_solve_{n}_{m}{'_t' if transpose else ''}"
        size = factor_size(self.method, n)
        make = self.lowering.kernel(("kernel", tag),
                                    lambda: _placeholder(f"{PREFIX}{tag}", [(size, 1), (n, m)], n, m,
                                                         0 if transpose else solve_scratch(n, m)))
        return make(self.F, ca.densify(B))


# -- the C ---------------------------------------------------------------------------------
HEADER = """/* -- Kernels (codegen/kernels.py) ---------------------------------------------------------
   The block operations for their sizes: restrict pointers, fixed trip counts and unit-stride
   inner loops down the columns (column-major), which a compiler vectorizes (-O3); plain C99.
   IVDEP: the loops that update one column of an array from another of the same array, which
   the compiler cannot prove apart, are declared independent (gcc; elsewhere they stay scalar). */
#if defined(__GNUC__) && !defined(__clang__)
#define {P}IVDEP _Pragma("GCC ivdep")
#else
#define {P}IVDEP
#endif
/* CasADi hands a called function a scalar's address through the caller's argument array; gcc 12
   at -O3 (inlining the call) warns that it outlives the scalar, though nothing reads it after. */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdangling-pointer"
#define {P}DIAGNOSTIC_POP
#endif
"""
FOOTER = """#ifdef {P}DIAGNOSTIC_POP
#pragma GCC diagnostic pop
#endif
"""


def _by_fours(count: int, var: str, indent: str, make) -> list:
    """C loops over ``count`` items four at a time (``make(4, var)``, ``var`` stepping by 4), then
    the remainder as one block (``make(count % 4, first)``): the trip counts fixed at generation."""
    full, rest = count - count % 4, count % 4
    parts = [f"{indent}for ({var} = 0; {var} < {full}; {var} += 4) {{\n{make(4, var)}\n{indent}}}"] if full else []
    return parts + ([f"{indent}{{\n{make(rest, str(full))}\n{indent}}}"] if rest else [])


def _gemm(p: str, m: int, k: int, n: int) -> str:
    """The product z += x y, x m x k, y k x n, z m x n (CasADi's casadi_mtimes_dense, tr = 0): down z's
    columns, four columns of z and four of x at a time (each x and z value loaded once for 16
    products), each z entry accumulated in the order of CasADi's helper (the same bits)."""

    def block(width: int, depth: int, j: str, l: str) -> str:
        lines = [f"      const double *restrict x{d} = x + ({l} + {d}) * {m};" for d in range(depth)]
        lines += [f"      const double t{c}{d} = y[{l} + {d} + ({j} + {c}) * {k}];" for c in range(width) for d in range(depth)]
        lines.append(f"      for (i = 0; i < {m}; ++i) {{")
        for c in range(width):
            terms = " ".join(f"s += x{d}[i] * t{c}{d};" for d in range(depth))
            lines.append(f"        {{ double s = z{c}[i]; {terms} z{c}[i] = s; }}")
        lines.append("      }")
        return "\n".join(lines)

    def columns(width: int, j: str) -> str:
        head = [f"    double *restrict z{c} = z + ({j} + {c}) * {m};" for c in range(width)]
        return "\n".join(head + _by_fours(k, "l", "    ", lambda depth, l: block(width, depth, j, l)))

    parts = _by_fours(n, "j", "  ", columns)
    used = "  (void)j;\n" if n < 4 else ""
    used += "  (void)l;\n" if k < 4 else ""
    return f"""
/* z += x y for x {m} x {k}, y {k} x {n}. */
static void {p}gemm_{m}_{k}_{n}(const double *restrict x, const double *restrict y, double *restrict z) {{
  int i, j, l;
{used}{chr(10).join(parts)}
}}
"""


def _diagonal(p: str, n: int, m: int, left: bool) -> str:
    """The diagonal product z += D y (left: D n x n diagonal, its n values d; y, z n x m) or z += y D (D m x m): CasADi's
    sparse product of a diagonal block, one product per entry as CasADi adds it."""
    if left:
        what, loop = f"D y for D {n} x {n} diagonal (its values d), y {n} x {m}", "d[i] * y[i + j * {n}]"
    else:
        what, loop = f"y D for y {n} x {m}, D {m} x {m} diagonal (its values d)", "y[i + j * {n}] * d[j]"
    loop = loop.format(n=n)
    return f"""
/* z += {what}. */
static void {p}{'diag_left' if left else 'diag_right'}_{n}_{m}(const double *restrict d, const double *restrict y, double *restrict z) {{
  int i, j;
  for (j = 0; j < {m}; ++j)
    for (i = 0; i < {n}; ++i) z[i + j * {n}] += {loop};
}}
"""


def _lu(p: str, n: int) -> str:
    nn = n * n
    return f"""
/* F := the LU with partial pivoting of B = X C^-1, C the column 1-norms of X (a zero column is
   not scaled: its pivot is zero); the layout of F in codegen/kernels.py. */
static void {p}lu_{n}(const double *restrict x, double *restrict f) {{
  double *restrict a = f, *restrict swap = f + {nn}, *restrict pivot = f + {nn + n}, *restrict c = f + {nn + 2 * n};
  int i, j, k;
  for (j = 0; j < {n}; ++j) {{
    double s = 0.0;
    for (i = 0; i < {n}; ++i) s += fabs(x[i + j * {n}]);
    c[j] = s > 0.0 ? s : 1.0;
    for (i = 0; i < {n}; ++i) a[i + j * {n}] = x[i + j * {n}] / c[j];
  }}
  for (k = 0; k < {n}; ++k) {{
    double *restrict ak = a + k * {n};
    double largest = fabs(ak[k]), r;
    int q = k;
    for (i = k + 1; i < {n}; ++i)
      if (fabs(ak[i]) > largest) {{ largest = fabs(ak[i]); q = i; }}
    swap[k] = (double)q;
    if (q != k)
      for (j = 0; j < {n}; ++j) {{
        double t = a[k + j * {n}];
        a[k + j * {n}] = a[q + j * {n}];
        a[q + j * {n}] = t;
      }}
    pivot[k] = fabs(ak[k]);
    r = 1.0 / ak[k];
    for (i = k + 1; i < {n}; ++i) ak[i] *= r;
    for (j = k + 1; j + 4 <= {n}; j += 4) {{ /* four columns at a time: each ak[i] loaded once */
      double *restrict a0 = a + j * {n}, *restrict a1 = a0 + {n}, *restrict a2 = a1 + {n}, *restrict a3 = a2 + {n};
      const double t0 = a0[k], t1 = a1[k], t2 = a2[k], t3 = a3[k];
      {p.upper()}IVDEP
      for (i = k + 1; i < {n}; ++i) {{
        const double v = ak[i];
        a0[i] -= v * t0; a1[i] -= v * t1; a2[i] -= v * t2; a3[i] -= v * t3;
      }}
    }}
    for (; j < {n}; ++j) {{
      double *restrict aj = a + j * {n};
      const double t = aj[k];
      {p.upper()}IVDEP
      for (i = k + 1; i < {n}; ++i) aj[i] -= ak[i] * t;
    }}
  }}
}}
"""


def _sweep_columns(p: str, n: int, width: int, mat: str, lower: bool, unit: bool) -> str:
    """y_c := T^-1 y_c for ``width`` columns y_0.. at once, T = ``mat`` (n x n by columns) lower or
    upper triangular: down T's columns, each T value loaded once for all the columns."""
    cs = range(width)
    if lower:
        k_loop, i_loop = f"for (k = 0; k < {n}; ++k)", f"for (i = k + 1; i < {n}; ++i)"
    else:
        k_loop, i_loop = f"for (k = {n - 1}; k >= 0; --k)", "for (i = 0; i < k; ++i)"
    pivot = "; ".join(f"const double t{c} = y{c}[k]" if unit else f"const double t{c} = y{c}[k] / m[k]" for c in cs)
    store = "" if unit else " ".join(f"y{c}[k] = t{c};" for c in cs)
    update = " ".join(f"y{c}[i] -= v * t{c};" for c in cs)
    return f"""    {k_loop} {{
      const double *restrict m = {mat} + k * {n};
      {pivot};
      {store}
      {p.upper()}IVDEP
      {i_loop} {{ const double v = m[i]; {update} }}
    }}
"""


def _sweep_rows(p: str, n: int, m: int, mat: str, lower: bool, unit: bool) -> str:
    """The same on t, the right-hand sides by rows (t[j + i m]: row i of all m of them): each
    step a row operation of m values, the vector dimension when the block is small."""
    if lower:
        k_loop, i_loop = f"for (k = 0; k < {n}; ++k)", f"for (i = k + 1; i < {n}; ++i)"
    else:
        k_loop, i_loop = f"for (k = {n - 1}; k >= 0; --k)", "for (i = 0; i < k; ++i)"
    scale = "" if unit else f"      for (j = 0; j < {m}; ++j) tk[j] /= {mat}[k + k * {n}];\n"
    return f"""  {k_loop} {{
    double *restrict tk = t + k * {m};
{scale}    {i_loop} {{
      double *restrict ti = t + i * {m};
      const double v = {mat}[i + k * {n}];
      {p.upper()}IVDEP
      for (j = 0; j < {m}; ++j) ti[j] -= v * tk[j];
    }}
  }}
"""


def by_rows(n: int, m: int) -> bool:
    """Whether a solve of order n with m right-hand sides runs by rows (``_sweep_rows``): when the
    right-hand sides are at least as many as the order (the columns would be short loops)."""
    return m >= n


def solve_scratch(n: int, m: int) -> int:
    """Doubles of CasADi's work vector a solve kernel uses (the right-hand sides by rows)."""
    return n * m if by_rows(n, m) else 0


def _solve(p: str, kind: str, n: int, m: int) -> str:
    """The solve x := X^-1 b from X's factor f, its m right-hand sides at once: LU (X = P^T L U C: y = P b,
    L w = y, U v = w, x = C^-1 v) or Cholesky (L w = b, L^T x = w)."""
    nn = n * n
    lu = kind == "lu"
    steps = [("a", True, True), ("a", False, False)] if lu else [("l", True, False), ("lt", False, False)]
    head = (f"  const double *restrict a = f, *restrict swap = f + {nn}, *restrict c = f + {nn + 2 * n};\n" if lu else
            f"  const double *restrict l = f, *restrict lt = f + {nn};\n")
    if by_rows(n, m):
        swaps = f"""  for (k = 0; k < {n}; ++k) {{ /* the row swaps, on whole rows */
    int q = (int)swap[k];
    if (q != k)
      for (j = 0; j < {m}; ++j) {{
        double s = t[j + k * {m}];
        t[j + k * {m}] = t[j + q * {m}];
        t[j + q * {m}] = s;
      }}
  }}
""" if lu else ""
        out = f"x[i + j * {n}] = t[j + i * {m}] / c[i]" if lu else f"x[i + j * {n}] = t[j + i * {m}]"
        body = (f"""  for (j = 0; j < {m}; ++j)
    for (i = 0; i < {n}; ++i) t[j + i * {m}] = b[i + j * {n}];
{swaps}""" + "".join(_sweep_rows(p, n, m, *step) for step in steps) + f"""  for (j = 0; j < {m}; ++j)
    for (i = 0; i < {n}; ++i) {out};
""")
        args, where = "double *restrict t", f"; t: {n * m} doubles of scratch"
    else:
        def block(width: int, j: str) -> str:
            lines = [f"    double *restrict y{c} = x + ({j} + {c}) * {n};" for c in range(width)]
            lines.append(f"    for (i = 0; i < {n}; ++i) {{ " + " ".join(
                f"y{c}[i] = b[i + ({j} + {c}) * {n}];" for c in range(width)) + " }")
            if lu:
                lines.append(f"    for (k = 0; k < {n}; ++k) {{ /* the row swaps */\n      int q = (int)swap[k];\n      double s;\n"
                             + "".join(f"      s = y{c}[k]; y{c}[k] = y{c}[q]; y{c}[q] = s;\n" for c in range(width)) + "    }")
            body = "\n".join(lines) + "\n" + "".join(_sweep_columns(p, n, width, *step) for step in steps)
            if lu:
                body += f"    for (i = 0; i < {n}; ++i) {{ " + " ".join(f"y{c}[i] /= c[i];" for c in range(width)) + " }\n"
            return body
        body = "" if m >= 4 else "  (void)j;\n"
        body += "\n".join(_by_fours(m, "j", "  ", lambda width, j: block(width, j).rstrip("\n"))) + "\n"
        args, where = "", ""
    name = f"{p}{kind}_solve_{n}_{m}"
    return f"""
/* x := X^-1 b for the {m} columns of b, from X's factor f ({p}{kind}_{n}){where}. */
static void {name}(const double *restrict f, const double *restrict b, double *restrict x{', ' + args if args else ''}) {{
{head}  int i, j, k;
{body}}}
"""


def _lu_solve_t(p: str, n: int, m: int) -> str:
    """The transposed solve x := X^-T b (X^T = C U^T L^T P: U^T w = C^-1 b, L^T v = w, x = P^T v), one column at a
    time by dot products down U's and L's columns."""
    nn = n * n
    return f"""
/* x := X^-T b for the {m} columns of b, from X's factor f ({p}lu_{n}). */
static void {p}lu_solve_{n}_{m}_t(const double *restrict f, const double *restrict b, double *restrict x) {{
  const double *restrict a = f, *restrict swap = f + {nn}, *restrict c = f + {nn + 2 * n};
  int i, j, k;
  for (j = 0; j < {m}; ++j) {{
    double *restrict y = x + j * {n};
    for (i = 0; i < {n}; ++i) y[i] = b[i + j * {n}] / c[i];
    for (k = 0; k < {n}; ++k) {{
      const double *restrict u = a + k * {n};
      double t = y[k];
      for (i = 0; i < k; ++i) t -= u[i] * y[i];
      y[k] = t / u[k];
    }}
    for (k = {n - 1}; k >= 0; --k) {{
      const double *restrict l = a + k * {n};
      double t = y[k];
      for (i = k + 1; i < {n}; ++i) t -= l[i] * y[i];
      y[k] = t;
    }}
    for (k = {n - 1}; k >= 0; --k) {{
      int q = (int)swap[k];
      double t = y[k];
      y[k] = y[q];
      y[q] = t;
    }}
  }}
}}
"""


def _cholesky(p: str, n: int, scaled: bool) -> str:
    nn = n * n
    name = f"{p}cholesky_{n}{'' if scaled else '_unscaled'}"
    if scaled:
        aux = f"""  for (j = 0; j < {n}; ++j) {{
    dg[j] = x[j + j * {n}];
    r[j] = 1.0 / sqrt(dg[j]);
  }}
  for (j = 0; j < {n}; ++j) {{
    double s = 0.0;
    for (i = 0; i < {n}; ++i) s += fabs(x[i > j ? i + j * {n} : j + i * {n}]) * r[i];
    s *= r[j];
    if (j == 0 || s > norm) norm = s;
  }}
"""
    else:
        aux = f"""  for (j = 0; j < {n}; ++j) {{
    double s = 0.0;
    dg[j] = 1.0;
    for (i = 0; i < {n}; ++i) s += fabs(x[i > j ? i + j * {n} : j + i * {n}]);
    if (j == 0 || s > norm) norm = s;
  }}
"""
    return f"""
/* F := X = L L^T (X's lower triangle read), L^T, the pivots and the estimate's data: the layout
   in codegen/kernels.py{'' if scaled else ' (unscaled: S = I)'}. */
static void {name}(const double *restrict x, double *restrict f) {{
  double *restrict l = f, *restrict lt = f + {nn}, *restrict pivot = f + {2 * nn}, *restrict dg = f + {2 * nn + n};
  double norm = 0.0;
{f'  double r[{n}];{chr(10)}' if scaled else ''}  int i, j, k;
{aux}  f[{2 * nn + 2 * n}] = norm;
  for (j = 0; j < {n}; ++j)
    for (i = 0; i < {n}; ++i) l[i + j * {n}] = i >= j ? x[i + j * {n}] : 0.0;
  for (j = 0; j < {n}; ++j) {{
    double *restrict lj = l + j * {n};
    double d;
    pivot[j] = lj[j];
    lj[j] = sqrt(lj[j]);
    d = 1.0 / lj[j];
    for (i = j + 1; i < {n}; ++i) lj[i] *= d;
    for (k = j + 1; k < {n}; ++k) {{
      double *restrict lk = l + k * {n};
      const double t = lj[k];
      {p.upper()}IVDEP
      for (i = k; i < {n}; ++i) lk[i] -= lj[i] * t;
    }}
  }}
  for (j = 0; j < {n}; ++j)
    for (i = 0; i < {n}; ++i) lt[i + j * {n}] = l[j + i * {n}];
}}
"""


def _definition(p: str, tag: str) -> tuple[str, str]:
    """The C of the kernel a placeholder stands for, and the statement that calls it (the
    placeholder's body: arguments arg[0], arg[1], result res[0])."""
    parts = tag.split("_")
    kind = parts[0]
    if "solve" in parts:
        n, m, transpose = int(parts[2]), int(parts[3]), parts[-1] == "t"
        code = _lu_solve_t(p, n, m) if transpose else _solve(p, kind, n, m)
        args = "arg[0], arg[1], res[0]" + (", w" if solve_scratch(n, m) and not transpose else "")
        return code, _call(p, tag, args, "arg[1]", n * m)
    n = int(parts[1])
    code = _cholesky(p, n, parts[-1] != "unscaled") if kind == "cholesky" else _lu(p, n)
    return code, _call(p, tag, "arg[0], res[0]", "arg[0]", factor_size(kind, n))


def _call(p: str, tag: str, args: str, needed: str, size: int) -> str:
    """A placeholder's body: the kernel's call; an unused result is not computed, and an argument
    CasADi passes as NULL (structurally zero) is zeros (a zero block's pivots say singular)."""
    return (f"  if (!res[0]) return 0;\n  if (!{needed}) {{\n    int i;\n    for (i = 0; i < {size}; ++i) res[0][i] = 0.0;\n"
            f"  }} else {{\n    {p}{tag}({args});\n  }}\n")


_FUNCTION = re.compile(rf"/\* ({PREFIX}\w+):\(.*?\*/\n(static int casadi_f\d+\(const casadi_real\*\* arg, "
                       r"casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\) \{\n).*?^\}\n", re.S | re.M)
_GEMM = re.compile(r"casadi_mtimes_dense\(([^,()]+), (\d+), (\d+), ([^,()]+), (\d+), ([^,()]+), 0\);")


_SPARSE = re.compile(r"casadi_mtimes\(([^,()]+), (casadi_s\d+), ([^,()]+), (casadi_s\d+), ([^,()]+), (casadi_s\d+), w, 0\);")
_DENSE_SPARSE = re.compile(r"casadi_mtimes_dense_sparse\(([^,()]+), (\d+), ([^,()]+), (casadi_s\d+), ([^,()]+)\);")
_PATTERN = re.compile(r"^static const casadi_int (casadi_s\d+)\[\d+\] =\s*\{([^}]*)\};", re.M)


def _patterns(src: str) -> dict:
    """CasADi's sparsity patterns in the source: name -> (rows, cols, colind..., row...)."""
    return {m.group(1): tuple(int(v) for v in m.group(2).replace("\n", " ").split(",")) for m in _PATTERN.finditer(src)}


def _is_diagonal(pattern) -> bool:
    rows, cols = pattern[:2]
    return rows == cols and pattern[2:] == tuple(range(cols + 1)) + tuple(range(rows))


def _is_dense(pattern) -> bool:
    if pattern is None:
        return False
    rows, cols = pattern[:2]
    return pattern[2:] == tuple(range(0, rows * cols + 1, rows)) + tuple(range(rows)) * cols


def rewrite(src: str, prefix: str) -> str:
    """CasADi's C of a ``kernel``-shape function with each placeholder's body a call of its kernel,
    each dense product of distinct operands a call of a fixed-size kernel, and the kernels'
    definitions before the first function (each once, in the order first called)."""
    definitions = {}

    def body(m):
        tag = m.group(1)[len(PREFIX):]
        code, call = _definition(prefix, tag)
        definitions.setdefault(tag, code)
        return f"{m.group(2)}  (void)iw; (void)w; (void)mem;\n{call}  return 0;\n}}\n"

    src = _FUNCTION.sub(body, src)

    def product(m):
        x, rows, inner, y, cols, z = m.groups()
        if z.strip() in (x.strip(), y.strip()):  # written in place: restrict would not hold
            return m.group(0)
        tag = f"gemm_{rows}_{inner}_{cols}"
        definitions.setdefault(tag, _gemm(prefix, int(rows), int(inner), int(cols)))
        return f"{prefix}{tag}({x}, {y}, {z});"

    src = _GEMM.sub(product, src)
    patterns = _patterns(src)

    def diagonal(m, left: bool):
        if left:
            d, sd, y, sy, z, sz = m.groups()
        else:
            y, rows, d, sd, z = m.groups()
            sy = sz = None
        if z.strip() in (d.strip(), y.strip()):
            return m.group(0)
        pattern = patterns.get(sd)
        if pattern is None or not _is_diagonal(pattern):
            return m.group(0)
        n = pattern[0]
        if left:
            if not (_is_dense(patterns.get(sy)) and patterns.get(sz) == patterns.get(sy) and patterns[sy][0] == n):
                return m.group(0)
            tag = f"diag_left_{n}_{patterns[sy][1]}"
            definitions.setdefault(tag, _diagonal(prefix, n, patterns[sy][1], True))
        else:
            tag = f"diag_right_{rows}_{n}"
            definitions.setdefault(tag, _diagonal(prefix, int(rows), n, False))
        return f"{prefix}{tag}({d}, {y}, {z});"

    src = _SPARSE.sub(lambda m: diagonal(m, True), src)
    src = _DENSE_SPARSE.sub(lambda m: diagonal(m, False), src)
    if not definitions:
        return src
    # CasADi's NaN macro served the placeholders' bodies alone
    src = re.sub(r"#ifndef casadi_nan\n  #define casadi_nan NAN\n#endif\n", "", src) if src.count("casadi_nan") == 2 else src
    first = re.search(r"^(?:/\*.*\*/\n)?static int casadi_f\d+\(", src, flags=re.M)
    code = HEADER.replace("{P}", prefix.upper()) + "".join(definitions.values())
    return src[:first.start()] + code + "\n" + src[first.start():].rstrip() + "\n" + FOOTER.replace("{P}", prefix.upper())
