"""Independent references for the tests: docs/theory/canonical-forms.md closed forms and small helpers.

Nothing here calls the toolkit's elimination: these are the formulas as docs/theory writes them,
in plain numpy.
"""

from functools import lru_cache

import numpy as np

import fundamental as F

inv = np.linalg.inv
STACKS = ["rigid", "elastic", "hard_synergy", "soft_synergy", "soft_synergy_elastic"]


@lru_cache(maxsize=None)
def system(stack, preload, n_w=6):
    return F.models.grasp(stack, preload=preload, n_w=n_w)


@lru_cache(maxsize=None)
def canonical(stack, preload, n_w=6, inputs=None):
    return F.canonical_form(system(stack, preload, n_w), inputs)


def sizes_for(sys, n_c, n_q, n_s, n_w):
    used = {str(s) for s in sys.size_symbols()}
    return {k: v for k, v in dict(n_c=n_c, n_q=n_q, n_s=n_s, n_w=n_w).items() if k in used}


def closed_forms_no_preload(stack, p):
    """C_g, T_f, R_f, R_u of docs/theory/canonical-forms.md (no preload) for each named stack."""
    G, J, K_c = p["G"], p["J"], p["K_c"]
    n_q = J.shape[1]
    S = p.get("S", np.eye(n_q))
    if stack in ("rigid", "hard_synergy"):
        K = K_c
    elif stack in ("elastic", "soft_synergy"):
        K = inv(inv(K_c) + J @ inv(p["K_q"]) @ J.T)
    else:
        K = inv(inv(K_c) + J @ inv(p["K_q"]) @ J.T + J @ S @ inv(p["K_sigma"]) @ S.T @ J.T)
    C_g = inv(G @ K @ G.T)
    T_f = -K @ G.T @ C_g
    R_f = (np.eye(K.shape[0]) - K @ G.T @ C_g @ G) @ K @ J @ S
    R_u = C_g @ G @ K @ J @ S
    return C_g, T_f, R_f, R_u


def closed_forms_full_preload(p):
    """The preload grouping of docs/theory/canonical-forms.md for the full FGE."""
    G, J, K_c, K_q, S = p["G"], p["J"], p["K_c"], p["K_q"], p["S"]
    K_S = S.T @ K_q @ S + p["Sigma"] + p["K_sigma"]
    P = J.T @ K_c @ J + p["Q"] + K_q - K_q @ S @ inv(K_S) @ S.T @ K_q
    H = p["U"] - J.T @ K_c @ G.T
    V = inv(P) @ K_q @ S @ inv(K_S) @ p["K_sigma"]
    D = K_c @ (G.T + J @ inv(P) @ H)
    C_g = inv(G @ D)
    T_f = -D @ C_g
    R_f = (np.eye(K_c.shape[0]) - D @ C_g @ G) @ K_c @ J @ V
    R_u = C_g @ G @ K_c @ J @ V
    return C_g, T_f, R_f, R_u


NAMES = ["grasp_compliance", "force_transmission", "controllable_internal_forces",
         "controllable_object_displacements"]


def tolerance(sys, params, inputs=None):
    """A tolerance from the conditioning of Phi_D: round-off grows with cond(Phi_D)."""
    from fundamental.core import dense, gerome
    from fundamental.core.algebra import BlockEvaluator as Evaluator
    from fundamental.core.params import bind

    inputs = gerome.check_inputs(sys, inputs)
    sizes, arrays = bind(sys, params)
    phi = dense.dense(sys, Evaluator(arrays, sizes))
    cols = dense.column_slices(sys, sizes)
    phi_d = np.hstack([phi[:, cols[v.name]] for v in sys.variables if v.name not in inputs])
    return 1e-13 * np.linalg.cond(phi_d) + 1e-12


def rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


def assert_blocks_close(triples, tol):
    """(label, value, reference) triples: per block relative error, except that blocks that
    are numerically zero (below 1e-6 of the largest reference) are measured against the
    largest reference norm: an exact cancellation leaves round-off of the problem's scale."""
    scale = max(np.linalg.norm(b) for _, _, b in triples)
    for label, a, b in triples:
        nb = np.linalg.norm(b)
        err = np.linalg.norm(a - b) / (nb if nb >= 1e-6 * scale else scale)
        assert err < tol, (label, err, tol)


def positive_params(sys, sizes, structure, rng):
    """Random parameters in which a block the structure calls "diagonal" has a positive diagonal."""
    p = F.random_params(sys, sizes, rng)
    for name, kind in structure.items():
        if kind == "diagonal":
            p[name] = np.diag(np.abs(np.diag(p[name])) + 0.5)
    return p


def generated_evaluator(case, out_dir, **options):
    """Generate and load the named blocks of case = (stack, preload, (n_c, n_q, n_s), structure)."""
    import codegen  # only the tests that generate C pay for importing the code generator

    stack, preload, (n_c, n_q, n_s), structure = case
    sys = system(stack, preload)
    sizes = sizes_for(sys, n_c, n_q, n_s, 6)
    codegen.generate(canonical(stack, preload), sizes=sizes, structure=structure, outputs="named", name="ev",
                     out_dir=out_dir, **options)
    return codegen.load(out_dir), sys, sizes, structure


def host_sizeof(folder, header: str, type_name: str, scratch) -> int:
    """sizeof(type_name) on this host, for a type of a generated folder's header (a probe
    program compiled in ``scratch``)."""
    import subprocess
    from pathlib import Path

    from codegen.toolchain import compiler

    probe = Path(scratch) / "sizeof_probe.c"
    probe.write_text(f'#include <stdio.h>\n#include "{header}"\n'
                     f'int main(void) {{ printf("%lu", (unsigned long)sizeof({type_name})); return 0; }}\n')
    subprocess.run([compiler(), f"-I{folder}", "-o", str(probe.with_suffix("")), str(probe)], check=True)
    return int(subprocess.run([str(probe.with_suffix(""))], capture_output=True, text=True, check=True).stdout)
