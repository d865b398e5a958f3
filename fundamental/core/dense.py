"""The dense reference: the whole coefficient matrix Phi on numbers, and the canonical form from
one dense solve of it, M = -Phi_D^{-1} Phi_I. Independent of GEROME-B's pivots, it is what the
derived forms are checked against.
"""

from __future__ import annotations

import numpy as np

from ..errors import SingularPivot
from .algebra import BlockEvaluator
from .maps import NumericForm
from .params import bind
from .sizes import dim
from .tolerance import equilibrate, numeric_rank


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
    """The whole coefficient matrix Phi as one numeric array."""
    rs, cs = row_slices(system, ev.sizes), column_slices(system, ev.sizes)
    n_r = max(s.stop for s in rs.values())
    n_c = max(s.stop for s in cs.values())
    phi = np.zeros((n_r, n_c))
    for (i, j), p in system.poly_blocks().items():
        phi[rs[system.equations[i].name], cs[system.variables[j].name]] = ev(p)
    return phi



def numeric_canonical_form(system, params: dict, inputs=None) -> NumericForm:
    """The reference: M = -Phi_D^{-1} Phi_I from a dense solve of the whole numeric matrix.

    Args:
        system: the BlockSystem.
        params: parameter name -> 2-D array (validated by ``core.params.bind``).
        inputs: the independent variables (default: the model's).

    Returns:
        A NumericForm with every map.

    Raises:
        ParameterError: bad parameters.
        InadmissibleInputs: a bad input choice.
        SingularPivot: Phi_D is singular on these numbers (after row and column equilibration).
    """
    from .gerome import check_inputs  # GEROME-B's own input check (gerome builds on this module)

    inputs = check_inputs(system, inputs)
    sizes, arrays = bind(system, params)
    phi = dense(system, BlockEvaluator(arrays, sizes))
    cols = column_slices(system, sizes)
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
