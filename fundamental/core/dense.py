"""The dense reference: the whole coefficient matrix Phi on numbers, and the canonical form from
one dense solve of it, M = -Phi_D^{-1} Phi_I. Independent of GEROME-B's pivots, it is what the
derived forms are checked against.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import AccuracyWarning, SingularPivot
from .algebra import BlockEvaluator
from .linalg import EPS, Factorization, assess
from .maps import NumericForm
from .params import bind
from .sizes import dim
from .tolerance import ACCURACY_RTOL


def _slices(items, sizes) -> dict:
    out, at = {}, 0
    for item in items:
        n = dim(item.size, sizes)
        out[item.name] = slice(at, at + n)
        at += n
    return out


def column_slices(system, sizes) -> dict:
    """Where each variable's block column sits in the dense matrix."""
    return _slices(system.variables, sizes)


def row_slices(system, sizes) -> dict:
    """Where each equation's block row sits in the dense matrix."""
    return _slices(system.equations, sizes)


def dense(system, ev: BlockEvaluator) -> np.ndarray:
    """The whole coefficient matrix Phi as one numeric array.

    An entry below ``EPS`` times the largest of its own block is the round-off of how the block
    was computed (1e-19 in a geometric stiffness of 300, from products of rotations) and is
    stored as zero: a change within the block's own precision, which keeps such entries from
    posing as a scale of their own when Phi_D is equilibrated (``tolerance.scales``). The test
    is relative to the block, so a block in other units (a stiffness times 1e-30) is untouched.
    """
    rs, cs = row_slices(system, ev.sizes), column_slices(system, ev.sizes)
    n_r = max(s.stop for s in rs.values())
    n_c = max(s.stop for s in cs.values())
    phi = np.zeros((n_r, n_c))
    for (i, j), p in system.poly_blocks().items():
        block = np.array(ev(p), dtype=float)
        top = np.abs(block).max(initial=0.0)
        block[np.abs(block) <= EPS * top] = 0.0
        phi[rs[system.equations[i].name], cs[system.variables[j].name]] = block
    return phi


def partition(system, ev: BlockEvaluator, inputs) -> tuple:
    """(Phi_D, Phi_I, dependents, column slices): the dense matrix split by the input choice."""
    phi = dense(system, ev)
    cols = column_slices(system, ev.sizes)
    deps = [v.name for v in system.variables if v.name not in inputs]
    phi_d = np.hstack([phi[:, cols[n]] for n in deps])
    phi_i = np.hstack([phi[:, cols[n]] for n in inputs])
    return phi_d, phi_i, deps, cols


def _split(m: np.ndarray, deps, inputs, cols) -> dict:
    """The maps M[out, inp] of the stacked matrix M (dependents by inputs)."""
    width = {v: cols[v].stop - cols[v].start for v in (*deps, *inputs)}
    rows = np.cumsum([0] + [width[v] for v in deps])
    at = np.cumsum([0] + [width[v] for v in inputs])
    return {(o, i): m[rows[a]:rows[a + 1], at[b]:at[b + 1]] for a, o in enumerate(deps) for b, i in enumerate(inputs)}


def stacked(form: NumericForm) -> np.ndarray:
    """The maps of a numeric form stacked into one matrix M (dependents by inputs)."""
    return np.vstack([np.hstack([form.map(o, i) for i in form.inputs]) for o in form.outputs])


def assess_form(form: NumericForm, ev: BlockEvaluator):
    """The ``Accuracy`` of a numeric form's maps as a solution of the whole system."""
    phi_d, phi_i, _, _ = partition(form.system, ev, form.inputs)
    return assess(phi_d, phi_i, stacked(form))


def warn_if_inaccurate(form: NumericForm, what: str):
    """An ``AccuracyWarning`` when the form's estimated error exceeds ``ACCURACY_RTOL``."""
    acc = form.accuracy
    if acc is not None and not acc.error_estimate <= ACCURACY_RTOL:
        warnings.warn(f"{form.system.title}: {what} may be inaccurate on these numbers: {acc}",
                      AccuracyWarning, stacklevel=3)


def numeric_canonical_form(system, params: dict, inputs=None) -> NumericForm:
    """The reference: M = -Phi_D^{-1} Phi_I from one dense solve of the whole numeric matrix.

    Phi_D is equilibrated (row and column scales), LU-factored and solved with one step of
    refinement in extended precision; the result carries its ``Accuracy`` and warns
    (``AccuracyWarning``) when the estimated error exceeds ``ACCURACY_RTOL``.

    Args:
        system: the BlockSystem.
        params: parameter name -> 2-D array (validated by ``core.params.bind``).
        inputs: the independent variables (default: the model's).

    Returns:
        A NumericForm with every map.

    Raises:
        ParameterError: bad parameters.
        InadmissibleInputs: a bad input choice.
        SingularPivot: Phi_D is singular to working precision (after row and column scaling).
    """
    from .gerome import check_inputs  # GEROME-B's own input check (gerome builds on this module)

    inputs = check_inputs(system, inputs)
    sizes, arrays = bind(system, params)
    phi_d, phi_i, deps, cols = partition(system, BlockEvaluator(arrays, sizes), inputs)
    label = f"Phi_D ({phi_d.shape[0]} x {phi_d.shape[1]}) for inputs ({', '.join(inputs)})"
    if phi_d.shape[0] != phi_d.shape[1]:
        raise SingularPivot(f"{label} is not square", block="Phi_D", size=phi_d.shape[1])
    factor = Factorization(phi_d, label, "Phi_D")
    m = factor.solve(-phi_i)
    form = NumericForm(system, inputs, deps, _split(m, deps, inputs, cols), sizes)
    form.accuracy = assess(phi_d, phi_i, m, factor)
    warn_if_inaccurate(form, "the dense solve")
    return form
