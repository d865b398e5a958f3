"""The condition estimate of one small factorization as straight-line C.

The template's generic estimator (``NAME_inverse_norm1``) loops over a factor of any order. On the
small factors of a hand (orders up to 16) its short inner loops, each of another length, cost more
in mispredicted exits than in arithmetic: the same steps written out with the order fixed, the
vectors in registers, take half the time (benchmarks/accuracy_cost.py). This module writes those
steps out, the same operations in the same order as the generic one, so both give one estimate.

The factor data f are laid out as the template's ``apply`` reads them: a Cholesky's L by columns
(L(i, k) = f[k n + i]); a QR's reflectors V by columns, then R by columns, then the betas. ``inv``
holds the reciprocals of the triangular factor's diagonal and ``s`` the scaling (see the template).
"""

from __future__ import annotations

UNROLL_MAX = 16  # the largest order written out: beyond it the loops are long, their exits predicted
KINDS = ("cholesky", "qr")  # an LU is factored by the C itself, in scratch: it keeps the loops


def unrolled(factor) -> bool:
    """Whether the factorization's estimate is written out (its kind and order allow it)."""
    return factor.estimator in KINDS and factor.n <= UNROLL_MAX


def _lower(n: int, a: str, rs: int, cs: int, v: str) -> list[str]:
    """Statements for v := T^-1 v, T lower triangular, T(i, k) = a[i rs + k cs], its diagonal's reciprocals in inv."""
    out = []
    for k in range(n):
        out.append(f"{v}{k} *= inv[{k}];")
        out += [f"{v}{i} -= {a}[{i * rs + k * cs}] * {v}{k};" for i in range(k + 1, n)]
    return out


def _upper(n: int, a: str, rs: int, cs: int, v: str) -> list[str]:
    """Statements for v := T^-1 v, T upper triangular (as _lower)."""
    out = []
    for i in range(n - 1, -1, -1):
        out.append(f"{v}{i} *= inv[{i}];")
        out += [f"{v}{k} -= {a}[{k * rs + i * cs}] * {v}{i};" for k in range(i)]
    return out


def _scale(n: int, v: str) -> list[str]:
    return [f"{v}{i} *= s[{i}];" for i in range(n)]


def _reflect(n: int, v: str, order) -> list[str]:
    """Statements for v := H_k v for k in order, H_k = I - beta_k v_k v_k^T; the dot product in two partial sums."""
    out = []
    for k in order:
        even = " + ".join(f"q[{k * n + i}] * {v}{i}" for i in range(k, n, 2))
        odd = " + ".join(f"q[{k * n + i}] * {v}{i}" for i in range(k + 1, n, 2)) or "0.0"
        out.append(f"t{v} = beta[{k}] * (({even}) + ({odd}));")
        out += [f"{v}{i} -= t{v} * q[{k * n + i}];" for i in range(k, n)]
    return out


def _apply(kind: str, n: int, v: str, transpose: bool) -> list[str]:
    """Statements for v := B^-1 v (B^-T v if transpose) with the factors, as the template's apply."""
    if kind == "cholesky":  # B^-1 = S L^-T L^-1 S, symmetric
        return _scale(n, v) + _lower(n, "f", 1, n, v) + _upper(n, "f", n, 1, v) + _scale(n, v)
    if not transpose:  # B^-1 = C R^-1 Q^T
        return _reflect(n, v, range(n)) + _upper(n, "r", 1, n, v) + _scale(n, v)
    return _scale(n, v) + _lower(n, "r", n, 1, v) + _reflect(n, v, range(n - 1, -1, -1))


def _norm1(n: int, v: str) -> str:
    return "0.0 + " + " + ".join(f"fabs({v}{i})" for i in range(n))


def _body(kind: str, n: int, steps: str) -> list[str]:
    """The steps of the generic inverse_norm1 (see the template) for a factor of order n."""
    out = ["double " + ", ".join(f"x{i}" for i in range(n)) + ";"]
    if n > 1:
        out += ["double " + ", ".join(f"y{i}" for i in range(n)) + ";",
                f"double sign[{n}], w[{n}], est, alt, previous;", "int i, j, step, same, last = 0;"]
    if kind == "qr":
        out += [f"const double *q = f, *r = f + {n * n}, *beta = f + {2 * n * n};", "double tx, ty;",
                "(void)r; (void)ty; /* (unread at order 1) */"]
    out.append("(void)f; /* (an order-1 Cholesky reads only inv and s) */")
    if n == 1:  # exact
        return out + ["x0 = 1.0;", *_apply(kind, n, "x", False), "return fabs(x0);"]
    # the first vector and the last trial one, solved together (two chains the processor overlaps)
    out += [f"x{i} = 1.0 / {n}; y{i} = {'-' if i % 2 else ''}1.0 * (1.0 + (double){i} / {n - 1});" for i in range(n)]
    for a, b in zip(_apply(kind, n, "x", False), _apply(kind, n, "y", False), strict=True):
        out += [a, b]
    out += [f"alt = 2.0 * ({_norm1(n, 'y')}) / (3.0 * {n});", f"est = {_norm1(n, 'x')};"]
    out += [f"sign[{i}] = x{i} >= 0.0 ? 1.0 : -1.0;" for i in range(n)]
    loop = ["previous = est;", *[f"x{i} = sign[{i}];" for i in range(n)], *_apply(kind, n, "x", True),
            " ".join(f"w[{i}] = x{i};" for i in range(n)),
            "j = 0;", f"for (i = 1; i < {n}; ++i) if (fabs(w[i]) > fabs(w[j])) j = i;",
            "if (step > 1 && !(fabs(w[j]) > fabs(w[last]))) break; /* no steeper direction */",
            "last = j;", *[f"x{i} = j == {i} ? 1.0 : 0.0;" for i in range(n)], *_apply(kind, n, "x", False),
            f"est = {_norm1(n, 'x')};", "if (!(est > previous)) { est = previous; break; }",
            " ".join(f"w[{i}] = x{i};" for i in range(n)), "same = 1;",
            f"for (i = 0; i < {n}; ++i) {{ double g = w[i] >= 0.0 ? 1.0 : -1.0; if (g != sign[i]) same = 0; sign[i] = g; }}",
            "if (same) break;"]
    out += [f"for (step = 1; step < {steps}; ++step) {{", *["  " + s for s in loop], "}"]
    return out + ["return alt > est ? alt : est;"]


def function(name: str, index: int, factor, steps: str) -> str:
    """The C of ``static double NAME_inverse_norm1_INDEX(f, inv, s)``: the generic estimate of
    ||B^-1||_1 for this factorization (see the template), written out for its order."""
    head = (f"/* ||B^-1||_1 from below for {factor.name} ({factor.estimator}, order {factor.n}): the steps of "
            f"{name}_inverse_norm1 written out. */\n"
            f"static double {name}_inverse_norm1_{index}(const double *f, const double *inv, const double *s) {{\n")
    return head + "".join(f"  {line}\n" for line in _body(factor.estimator, factor.n, steps)) + "}\n"
