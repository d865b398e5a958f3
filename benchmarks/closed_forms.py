"""Entry-level closed forms: the exact rational-function path of ``CanonicalForm.explicit``
(core.rational) against SymPy matrices simplified by ``sympy.simplify``, side by side.

For the precision grasp in L, R, theta, k_c, k_q (and with two synergies, adding k_sigma) it
prints the median time of each path to the four named blocks in closed form, and the ratio.
The SymPy path is what ``explicit`` did before: products and inverses of SymPy matrices, every
named intermediate and every map simplified; it is timed once per case (about a minute).

    python benchmarks/closed_forms.py [--repeat 5] [--no-sympy]
"""

from __future__ import annotations

import argparse

import sympy as sp
from timing import median_time as timed

import fundamental as F
from fundamental.core.algebra import BlockEvaluator
from fundamental.studies import examples

CASES = {"precision grasp": {}, "precision grasp, 2 synergies": {"synergies": [[1, 0], [1, 0], [0, 1], [0, 1]]}}


def sympy_path(cf, params):
    """The maps of the named blocks with SymPy matrices and ``simplify``."""
    sizes = {}
    for name, m in params.items():
        p = cf.system.parameters[name]
        for d, got in zip((p.rows, p.cols), m.shape, strict=True):
            sizes[sp.sympify(d)] = got
    dim = BlockEvaluator({}, sizes).dim
    mats = dict(params)

    def value(poly, rows, cols):
        out = sp.zeros(rows, cols)
        for w, c in poly.terms.items():
            acc = sp.eye(rows)
            for a in w:
                x = mats[a.sym.name].inv() if a.inv else mats[a.sym.name]
                acc = acc * (x.T if a.T else x)
            out += c * acc
        return sp.simplify(out)
    for d in cf.definitions:
        mats[d.sym.name] = sp.simplify(value(d.block, dim(d.block.rows), dim(d.block.cols)).inv())
    return {n: value(cf.poly(*cf.system.named_blocks[n]), *(dim(x) for x in _shape(cf, n))) for n in cf.names}


def _shape(cf, name):
    p = cf.poly(*cf.system.named_blocks[name])
    return p.rows, p.cols


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-sympy", action="store_true", help="skip the (minute-long) SymPy path")
    args = ap.parse_args(argv)
    print(f"{'case':32} {'exact (s)':>10} {'sympy (s)':>10} {'ratio':>8}")
    for label, kwargs in CASES.items():
        system, params, _ = examples.precision_grasp_symbolic(**kwargs)
        cf = F.canonical_form(system)
        exact = timed(lambda: cf.explicit(params).text(), args.repeat)  # noqa: B023
        slow = float("nan") if args.no_sympy else timed(lambda: sympy_path(cf, params), 1)  # noqa: B023
        print(f"{label:32} {exact:10.2f} {slow:10.1f} {slow / exact:7.0f}x")


if __name__ == "__main__":
    main()
