"""The ``kernel`` code shape (codegen/kernels.py): its maps equal the mx shape's and a numpy dense
solve of the whole FGM, its test program passes (singular instance included), it cross-compiles
for a Cortex-M7 with strict warnings, it regenerates byte for byte, and each kernel (products,
LU and Cholesky factors, solves by columns, by rows and transposed) matches numpy."""

import ctypes
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
from oracles import assert_blocks_close, canonical, sizes_for, system

import codegen
import fundamental as F
from codegen import emit, graph, kernels
from codegen.toolchain import compiler

DIAGONAL = {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"}
ALLEGRO = (12, 16, 2)
CASES = [  # stack, preload, (n_c, n_q, n_s), structure, outputs
    ("soft_synergy_elastic", True, ALLEGRO, DIAGONAL, "named"),  # Allegro's sizes (benchmarks/evaluate.py)
    ("soft_synergy_elastic", True, tuple(2 * v for v in ALLEGRO), DIAGONAL, "named"),  # twice them
    ("soft_synergy_elastic", True, (9, 8, 2), None, "all"),  # dense stiffness: Cholesky kernels
    ("soft_synergy_elastic", True, (7, 5, 1), {"K_q": "symmetric", "Sigma": "zero"}, "all"),
    ("elastic", True, (6, 7, 1), {"K_c": "symmetric"}, "all"),
    ("adaptive_synergy", True, (8, 6, 2), None, "named"),
]
SLOW = [("soft_synergy_elastic", True, tuple(4 * v for v in ALLEGRO), DIAGONAL, "named")]  # four times


def structured(sys, sizes, structure, seed):
    p = F.random_params(sys, sizes, np.random.default_rng(seed))
    for name, kind in (structure or {}).items():
        if kind == "diagonal":
            p[name] = np.diag(np.abs(np.diag(p[name])) + 0.5)
        elif kind == "zero":
            p[name] = np.zeros_like(p[name])
    return p


def check_case(tmp_path, stack, preload, dims, structure, outputs):
    sys = system(stack, preload)
    sizes = sizes_for(sys, *dims, 6)
    evs = {}
    for shape in ("kernel", "mx"):
        out = codegen.generate(canonical(stack, preload), sizes=sizes, structure=structure, outputs=outputs,
                               name=f"k{shape}", out_dir=tmp_path / shape, shape=shape)
        evs[shape] = codegen.load(out)
    r = subprocess.run(["make", "-s", "check"], cwd=tmp_path / "kernel", capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr  # -std=c99 -Wall -Wextra -Werror -pedantic
    assert "PASS: 0 failure(s)" in r.stdout and "singular instance: return code 1 (expected 1)" in r.stdout
    for seed in (1, 2):
        p = structured(sys, sizes, structure, seed)
        got, mx, dense = evs["kernel"](p), evs["mx"](p), F.numeric_canonical_form(sys, p)
        assert_blocks_close([(pq, got.map(*pq), mx.map(*pq)) for pq in got.pairs()], 1e-12)
        assert_blocks_close([(pq, got.map(*pq), dense.map(*pq)) for pq in got.pairs()], 1e-12)


# the diagonal cases at Allegro's sizes and twice them are in the slow tier, beside four times them
# (the kernels' structures, dense, symmetric, zero and adaptive, stay in the default run)
@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c[3] is DIAGONAL else c for c in CASES],
                         ids=[f"{c[0]}-{'x'.join(map(str, c[2]))}" for c in CASES])
def test_kernel_maps_equal_the_mx_shape_and_a_dense_solve(tmp_path, case):
    check_case(tmp_path, *case)


@pytest.mark.slow
@pytest.mark.parametrize("case", SLOW, ids=["allegro-x4"])
def test_kernel_maps_at_four_times_allegro(tmp_path, case):
    check_case(tmp_path, *case)


def _allegro(tmp_path, name="k"):
    return codegen.generate(canonical("soft_synergy_elastic", True), sizes={"n_c": 12, "n_q": 16, "n_s": 2},
                            structure=DIAGONAL, name=name, out_dir=tmp_path, shape="kernel")


def test_kernel_folder_cross_compiles_for_a_cortex_m7(tmp_path):
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    out = _allegro(tmp_path)
    r = subprocess.run([cc, "-mcpu=cortex-m7", "-mfloat-abi=hard", "-mfpu=fpv5-d16", "-O2", "-std=c99", "-Wall",
                        "-Wextra", "-Werror", "-pedantic", "-c", "-o", str(tmp_path / "k.o"), str(out / "k.c")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_kernel_generation_is_byte_identical(tmp_path):
    a, b = _allegro(tmp_path / "a"), _allegro(tmp_path / "b")
    assert {p.name: p.read_bytes() for p in a.iterdir()} == {p.name: p.read_bytes() for p in b.iterdir()}


def test_kernel_source_calls_no_generic_product_and_no_placeholder(tmp_path):
    src = (_allegro(tmp_path) / "k.c").read_text()
    assert "casadi_mtimes_dense(" not in src and "casadi_mtimes(" not in src  # all fixed-size kernels here
    assert "casadi_qr" not in src and "casadi_nan" not in src and "casadi_fill" not in src  # no solver, no NaN body
    assert "k_lu_16(" in src and "k_gemm_16_12_16(" in src


# -- each kernel against numpy -------------------------------------------------------------
class _Kernels:
    """The ``kernel`` method graph.Lowering offers: one CasADi function per key."""

    def __init__(self):
        self.made = {}

    def kernel(self, key, make):
        if key not in self.made:
            self.made[key] = make()
        return self.made[key]


def _compiled(tmp_path, fn):
    """``fn`` through emit.core_source (the kernel shape's C) in a shared library: a callable."""
    core, top = emit.core_source(fn, "t_", "kernel")
    src = ("#include <math.h>\n#define CASADI_CODEGEN_PREFIX\n#define CODEGEN_PREFIX t_\n" + core +
           f"int entry(const double **arg, double **res, double *w) {{ return casadi_f{top}(arg, res, 0, w, 0); }}\n")
    (tmp_path / "t.c").write_text(src)
    lib = tmp_path / "t.so"
    subprocess.run([compiler(), "-std=c99", "-O3", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC", "-shared",
                    "-o", str(lib), str(tmp_path / "t.c"), "-lm"], check=True)
    entry = ctypes.CDLL(str(lib)).entry

    def call(*inputs):
        ins = [np.asfortranarray(x, dtype=float) for x in inputs]
        outs = [np.zeros((fn.size1_out(k), fn.size2_out(k)), order="F") for k in range(fn.n_out())]
        arg = (ctypes.c_void_p * max(fn.sz_arg(), 1))(*[x.ctypes.data for x in ins])
        res = (ctypes.c_void_p * max(fn.sz_res(), 1))(*[o.ctypes.data for o in outs])
        w = np.zeros(fn.sz_w() + 1)
        assert entry(arg, res, ctypes.c_void_p(w.ctypes.data)) == 0
        return outs
    return call


@pytest.mark.parametrize("n, m", [(5, 3), (9, 6), (5, 9), (7, 7), (9, 1)])  # by columns (with a remainder), by rows
def test_each_kernel_matches_numpy(tmp_path, n, m):
    rng = np.random.default_rng(n * 10 + m)
    low = _Kernels()
    X, S, B, Y = ca.MX.sym("X", n, n), ca.MX.sym("S", n, n), ca.MX.sym("B", n, m), ca.MX.sym("Y", n, m)
    lu = kernels.KernelFactor(low, X, "qr")
    chol = kernels.KernelFactor(low, S, "cholesky")
    unscaled = kernels.KernelFactor(low, S, "cholesky", scaled=False)
    D = ca.MX.sym("D", ca.Sparsity.diag(n))
    outs = [lu.solve(B), lu.solve(B, transpose=True), chol.solve(B), unscaled.solve(Y), ca.mtimes(X, B),
            ca.mtimes(D, B), lu.pivots, chol.pivots, lu.conditioning, chol.conditioning, unscaled.conditioning]
    fn = ca.Function("t", [X, S, B, Y, D], outs)
    x = rng.standard_normal((n, n)) + n * np.eye(n)
    a = rng.standard_normal((n, n))
    s = a @ a.T + n * np.eye(n)
    b, y, d = rng.standard_normal((n, m)), rng.standard_normal((n, m)), rng.standard_normal(n)
    got = _compiled(tmp_path, fn)(x, s, b, y, d)
    for value, expected in zip(got[:6], [np.linalg.solve(x, b), np.linalg.solve(x.T, b), np.linalg.solve(s, b),
                                         np.linalg.solve(s, y), x @ b, np.diag(d) @ b], strict=True):
        assert np.linalg.norm(value - expected) <= 1e-12 * np.linalg.norm(expected)
    c = np.abs(x).sum(axis=0)
    piv_lu, piv_chol = got[6].ravel(), got[7].ravel()
    assert np.isclose(np.prod(piv_lu), abs(np.linalg.det(x / c)), rtol=1e-10)  # |det| = the product of |U_kk|
    L = np.linalg.cholesky(s)
    assert np.allclose(piv_chol, np.diag(L) ** 2, rtol=1e-12)  # the pivots before the square root
    f = got[8].ravel()  # the estimator plu reads LAPACK's layout: L and U in place, the row swaps
    lu_f, swaps = f[:n * n].reshape(n, n, order="F"), f[n * n:].astype(int)
    perm = np.arange(n)
    for k, q in enumerate(swaps):
        perm[[k, q]] = perm[[q, k]]
    lower, upper = np.tril(lu_f, -1) + np.eye(n), np.triu(lu_f)
    assert np.allclose(lower @ upper, (x / c)[perm], rtol=0, atol=1e-13 * np.abs(x / c).max())
    for data, scaled in ((got[9].ravel(), True), (got[10].ravel(), False)):  # the layout graph.Factor writes
        assert np.allclose(data[:n * n].reshape(n, n, order="F"), L, atol=1e-12 * np.abs(L).max())
        diag = np.diag(s) if scaled else np.ones(n)
        r = 1 / np.sqrt(diag)
        assert np.allclose(data[n * n:n * n + n], diag)
        assert np.isclose(data[-1], np.abs(r[:, None] * s * r[None, :]).sum(axis=0).max())


def test_a_kernel_shape_factor_is_named_in_the_spec():
    cf = canonical("soft_synergy_elastic", True)
    _, spec = graph.build(cf, {"n_c": 12, "n_q": 16, "n_s": 2}, DIAGONAL, "named", "kernel")
    assert {f.estimator for f in spec.factors} == {"plu", "ratio"} and spec.n_residuals == 0
    assert all(f.data_size == f.n * f.n + f.n for f in spec.factors if f.estimator == "plu")
