"""A small, independent reader of the printed formulas (LaTeX and plain text), for checking
that what the printers write evaluates to the derived numbers. It knows the grammar the
printers emit (sums, products, parentheses, ^T, ^-1, integer and fraction coefficients) and
nothing else of the toolkit."""

import re

import numpy as np

ATOM_TEX = r"(?:\\[A-Za-z]+|[A-Za-z])(?:_\{(?:[^{}]|\{[^{}]*\})*\})?"
TOKENS_TEX = re.compile(r"\s*(\\left\(|\\right\)|\\bigl\(|\\bigr\)|\^\{-T\}|\^\{-1\}|\^\{T\}|\\frac\{\d+\}\{\d+\}|\d+|[+-]|"
                        + ATOM_TEX + r")")
TOKENS_TEXT = re.compile(r"\s*(\(|\)|\^-T|\^-1|\^T|\d+\*|[+-]|[A-Za-z][A-Za-z0-9_]*)")
OPEN, CLOSE = {"\\left(", "\\bigl(", "("}, {"\\right)", "\\bigr)", ")"}


class ScaledIdentity:
    """c * I of a size fixed by whatever it is added to or multiplied with."""

    def __init__(self, c):
        self.c = c


def tokens(s, fmt):
    pat = TOKENS_TEX if fmt == "latex" else TOKENS_TEXT
    out, pos = [], 0
    s = s.strip()
    while pos < len(s):
        m = pat.match(s, pos)
        if not m:
            raise ValueError(f"cannot read {s[pos:pos + 20]!r}")
        out.append(m.group(1))
        pos = m.end()
    return out


def _add(a, b):
    if isinstance(a, ScaledIdentity) and isinstance(b, ScaledIdentity):
        return ScaledIdentity(a.c + b.c)
    if isinstance(a, ScaledIdentity):
        return a.c * np.eye(b.shape[0]) + b
    if isinstance(b, ScaledIdentity):
        return a + b.c * np.eye(a.shape[0])
    return a + b


def _mul(a, b):
    if isinstance(a, ScaledIdentity):
        return ScaledIdentity(a.c * b.c) if isinstance(b, ScaledIdentity) else a.c * b
    if isinstance(b, ScaledIdentity):
        return a * b.c
    return a @ b


def _scale(c, a):
    return ScaledIdentity(c * a.c) if isinstance(a, ScaledIdentity) else c * a


class Reader:
    def __init__(self, toks, values):
        self.t, self.i, self.values = toks, 0, values

    def peek(self):
        return self.t[self.i] if self.i < len(self.t) else None

    def take(self):
        self.i += 1
        return self.t[self.i - 1]

    def expr(self):
        sign = 1
        if self.peek() in ("+", "-"):
            sign = -1 if self.take() == "-" else 1
        acc = _scale(sign, self.term())
        while self.peek() in ("+", "-"):
            sign = -1 if self.take() == "-" else 1
            acc = _add(acc, _scale(sign, self.term()))
        return acc

    def term(self):
        c = 1.0
        tok = self.peek()
        if tok and (tok[0].isdigit() or tok.startswith("\\frac")):
            self.take()
            nums = [int(x) for x in re.findall(r"\d+", tok)]
            c = nums[0] / nums[1] if len(nums) == 2 else float(nums[0])
        acc = None
        while self.peek() is not None and self.peek() not in ("+", "-") and self.peek() not in CLOSE:
            f = self.factor()
            acc = f if acc is None else _mul(acc, f)
        return _scale(c, acc)

    def factor(self):
        tok = self.take()
        if tok in OPEN:
            v = self.expr()
            assert self.take() in CLOSE
        elif tok == "I":
            v = ScaledIdentity(1.0)
        else:
            v = self.values[tok]
        while self.peek() in ("^{T}", "^{-1}", "^{-T}", "^T", "^-1", "^-T"):
            sup = self.take()
            if "T" in sup:
                v = v.T
            if "-" in sup:
                v = np.linalg.inv(v)
        return v


def evaluate(s, values, fmt="latex"):
    r = Reader(tokens(s, fmt), values)
    v = r.expr()
    assert r.i == len(r.t), f"unread tokens {r.t[r.i:]}"
    return v
