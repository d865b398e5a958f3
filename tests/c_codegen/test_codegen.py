"""Generated C evaluators: compiled, run, and checked against the symbolic maps and the dense
numeric solve; strict compilation, valgrind, no mutable globals, determinism, error codes."""

import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from oracles import assert_blocks_close, canonical, sizes_for, system, tolerance

import codegen
import fundamental as F
from codegen import emit, folder
from fundamental.cli import main

CASES = [
    # stack, preload, (n_c, n_q, n_s), structure, outputs, shape
    ("soft_synergy_elastic", False, (12, 16, 2), {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"},
     "named", "sx"),
    ("soft_synergy_elastic", True, (9, 8, 2), None, "all", "mx"),
    ("soft_synergy_elastic", True, (7, 5, 1), {"K_q": "symmetric", "Sigma": "zero"}, "f:sigma_r,u:w_e", "sx"),
    ("elastic", False, (6, 7, 1), {"K_c": "symmetric"}, "all", "mx"),
    ("rigid", True, (8, 4, 1), None, "named", "sx"),
    ("hard_synergy", False, (9, 6, 3), {"K_c": "diagonal"}, "named", "mx"),
    ("soft_synergy", True, (10, 6, 2), None, "named", "sx"),
]


def structured(sys, sizes, structure, seed):
    p = F.random_params(sys, sizes, np.random.default_rng(seed))
    for name, kind in (structure or {}).items():
        if kind == "diagonal":
            p[name] = np.diag(np.diag(p[name]))
        elif kind == "zero":
            p[name] = np.zeros_like(p[name])
    return p


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = {}
    for k, (stack, preload, (n_c, n_q, n_s), structure, outputs, shape) in enumerate(CASES):
        sys = system(stack, preload)
        sizes = sizes_for(sys, n_c, n_q, n_s, 6)
        d = tmp_path_factory.mktemp(f"case{k}")
        codegen.generate(canonical(stack, preload), sizes=sizes, structure=structure, outputs=outputs,
                         name=f"ev{k}", out_dir=d, shape=shape)
        out[k] = (d, sys, sizes, structure)
    return out


@pytest.mark.parametrize("k", range(len(CASES)))
def test_generated_test_program_passes(generated, k):
    d = generated[k][0]
    r = subprocess.run(["make", "-s", "check"], cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr  # -std=c99 -Wall -Wextra -Werror -pedantic
    assert "PASS: 0 failure(s)" in r.stdout
    assert "singular instance: return code 1 (expected 1)" in r.stdout


@pytest.mark.parametrize("k", range(len(CASES)))
def test_compiled_maps_equal_symbolic_and_dense(generated, k):
    d, sys, sizes, structure = generated[k]
    stack, preload = CASES[k][:2]
    ev = codegen.load(d)
    for seed in (1, 2):
        p = structured(sys, sizes, structure, seed)
        got, sym, ref = ev(p), canonical(stack, preload).evaluate(p), F.numeric_canonical_form(sys, p)
        tol = tolerance(sys, p)
        assert_blocks_close([(pq, got.map(*pq), ref.map(*pq)) for pq in got.pairs()], tol)
        assert_blocks_close([(pq, got.map(*pq), sym.map(*pq)) for pq in got.pairs()], tol)


def test_batch_form_and_error_status(generated):
    d, sys, sizes, structure = generated[1]
    ev = codegen.load(d)
    ps = [structured(sys, sizes, structure, s) for s in (3, 4, 5)]
    ps[1]["G"] = np.zeros_like(ps[1]["G"])  # singular: the object is held by nothing
    batch = ev.batch({k: np.stack([p[k] for p in ps]) for k in ps[0]})
    assert list(batch.status) == [0, 1, 0]
    for n in (0, 2):
        single = ev(ps[n])
        for pq in single.pairs():
            assert np.array_equal(batch.map(*pq)[n], single.map(*pq))
    with pytest.raises(F.SingularPivot, match="a pivot block is singular"):
        ev(ps[1])


def test_no_mutable_globals_no_io_four_entry_points(generated):
    for k, (d, *_rest) in generated.items():
        src = (d / f"ev{k}.c").read_text()
        assert "#include <stdio.h>" not in src and not re.search(r"\b(printf|malloc|calloc|free|fopen)\s*\(", src)
        obj = d / "check.o"
        subprocess.run(["cc", "-std=c99", "-O2", "-c", str(d / f"ev{k}.c"), "-o", str(obj)], check=True)
        syms = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
        kinds = {line.split()[-1]: line.split()[-2] for line in syms if len(line.split()) >= 2}
        assert not [n for n, t in kinds.items() if t in "DdBbCGgSs"], syms  # data, bss, common
        exported = sorted(n for n, t in kinds.items() if t == "T")
        assert exported == [f"ev{k}_eval", f"ev{k}_eval_batch", f"ev{k}_eval_batch_raw", f"ev{k}_eval_raw"]


@pytest.mark.parametrize("k", [0, 1])
def test_test_program_runs_clean_under_valgrind(generated, k):
    d = generated[k][0]
    subprocess.run(["make", "-s", f"test_ev{k}"], cwd=d, check=True)
    r = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full", "-q", f"./test_ev{k}"],
                       cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.skipif(shutil.which("clang") is None, reason="clang is not installed on this machine")
def test_compiles_with_clang(generated):
    d = generated[0][0]
    r = subprocess.run(["make", "-s", "check", "CC=clang"], cwd=d, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_cmake_build_and_ctest(generated, tmp_path):
    d = generated[4][0]
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(d), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    r = subprocess.run(["ctest", "--test-dir", str(build), "--output-on-failure"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout


def test_generation_is_deterministic(tmp_path):
    cf = canonical("soft_synergy_elastic", True)
    for d in ("a", "b"):
        codegen.generate(cf, sizes={"n_c": 7, "n_q": 5, "n_s": 2}, outputs="all", name="det", out_dir=tmp_path / d)
    a = {p.name: p.read_bytes() for p in (tmp_path / "a").iterdir()}
    b = {p.name: p.read_bytes() for p in (tmp_path / "b").iterdir()}
    assert a == b and len(a) == 9  # the 8 written files (bench_NAME.c, stack.awk among them) and the manifest


def test_generation_is_deterministic_across_processes(tmp_path):
    """Different hash seeds (set and dict orders of strings) give the same bytes."""
    import os
    import sys

    script = ("import sys, fundamental as F, codegen; "
              "cf = F.canonical_form(F.models.grasp('soft_synergy_elastic', preload=True)); "
              "codegen.generate(cf, sizes={'n_c': 7, 'n_q': 5, 'n_s': 2}, outputs='named', name='det', "
              "out_dir=sys.argv[1], shape='mx')")
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-c", script, str(tmp_path / seed)], env=env, check=True)
    for f in (tmp_path / "1").iterdir():
        assert f.read_bytes() == (tmp_path / "2" / f.name).read_bytes(), f.name


def test_every_file_has_the_do_not_edit_banner(generated):
    d = generated[0][0]
    meta = json.loads((d / folder.MANIFEST).read_text())
    for name in meta["files"]:
        assert "do not edit" in (d / name).read_text()[:300], name


def test_auto_shape_switches_to_kernels_above_the_limit(tmp_path, monkeypatch):
    cf = canonical("elastic", False)
    codegen.generate(cf, sizes={"n_c": 6, "n_q": 4}, name="small", out_dir=tmp_path / "s")
    assert json.loads((tmp_path / "s" / folder.MANIFEST).read_text())["shape"] == "sx"
    monkeypatch.setattr(emit, "AUTO_SX_LIMIT", 10)
    codegen.generate(cf, sizes={"n_c": 6, "n_q": 4}, name="small", out_dir=tmp_path / "m")
    assert json.loads((tmp_path / "m" / folder.MANIFEST).read_text())["shape"] == "kernel"


def test_diagonal_structure_shrinks_the_code(tmp_path):
    cf = canonical("soft_synergy_elastic", False)
    sizes = {"n_c": 12, "n_q": 16, "n_s": 2}
    dense, _ = codegen.graph.build(cf, sizes, None, "named", "sx", "d")
    diag, _ = codegen.graph.build(cf, sizes, {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"},
                                  "named", "sx", "g")
    assert diag.n_instructions() < 0.8 * dense.n_instructions()
    assert diag.nnz_in() < dense.nnz_in()


def test_spd_blocks_get_cholesky_and_preload_blocks_qr():
    _, spec = codegen.graph.build(canonical("soft_synergy_elastic", False), {"n_c": 7, "n_q": 5, "n_s": 2},
                                  None, "named", "sx", "a")
    assert {f.name: f.method for f in spec.factors} == {"K": "cholesky", "C_u": "cholesky", "K_q": "cholesky",
                                                         "K_sigma": "cholesky", "K_c": "cholesky"}
    _, spec = codegen.graph.build(canonical("soft_synergy_elastic", True), {"n_c": 7, "n_q": 5, "n_s": 2},
                                  None, "named", "sx", "a")
    # the named intermediates factored by QR; the stiffnesses the maps multiply by, by a Cholesky
    # kept for the accuracy estimate only
    assert {f.name: f.method.split(" ")[0] for f in spec.factors} == {
        "C_sigma": "qr", "C_q": "qr", "C_u": "qr", "K_c": "cholesky", "K_q": "cholesky", "K_sigma": "cholesky"}
    assert all("for the accuracy estimate" in f.method for f in spec.factors if f.name.startswith("K_"))


def test_bad_input(tmp_path):
    cf = canonical("soft_synergy_elastic", True)
    ok = {"n_c": 7, "n_q": 5, "n_s": 2}
    cases = [
        (dict(sizes={"n_c": 7, "n_q": 5}), r"size n_s is not given"),
        (dict(sizes={**ok, "n_w": 3}), r"n_w is fixed to 6"),
        (dict(sizes={**ok, "n_x": 3}), r"unknown size"),
        (dict(sizes=ok, structure={"K_x": "diagonal"}), r"unknown parameter 'K_x'"),
        (dict(sizes=ok, structure={"K_c": "banded"}), r"unknown structure"),
        (dict(sizes=ok, structure={"G": "diagonal"}), r"G is not square"),
        (dict(sizes=ok, structure={"K_c": "zero"}), r"must be invertible"),
        (dict(sizes=ok, outputs="f:zz"), r"not a map of this canonical form"),
        (dict(sizes=ok, outputs="f"), r"write it as out:inp"),
        (dict(sizes=ok, name="3d hand"), r"not a valid C identifier.*try 'd_hand'"),
        (dict(sizes=ok, name="int"), r"not a valid C identifier"),
        (dict(sizes=ok, shape="sse"), r"shape must be one of"),
        (dict(sizes=ok, outputs=[]), r"^outputs: no map chosen"),
        (dict(sizes=ok, outputs=""), r"^outputs: (no map chosen|empty)"),
        (dict(sizes=ok, outputs=[3]), r"^outputs: (3 is not an 'out:inp' pair|expected text)"),
        (dict(sizes=ok, outputs=7), r"^outputs: ('named', 'all'|expected text)"),
        (dict(sizes=ok, name="h" * 300), r"^name: expected a C identifier .* at most 64"),
        (dict(sizes=ok, name=3), r"^name: expected (a C identifier|text)"),
        (dict(sizes=ok, out_dir=""), r"^out_dir: "),
    ]
    for kwargs, message in cases:
        kwargs = {"name": "ev", "out_dir": tmp_path / "x", **kwargs}
        with pytest.raises(F.FundamentalError, match=message):
            codegen.generate(cf, **kwargs)
        assert not (tmp_path / "x").exists()  # nothing written on a refused call
    with pytest.raises(F.SingularPivot):  # n_c < n_w: no grasp, G K G^T singular
        codegen.generate(cf, sizes={"n_c": 3, "n_q": 5, "n_s": 2}, name="ev", out_dir=tmp_path / "y")


def test_sizes_whose_c_cannot_be_built_are_refused_naming_them_before_any_work(tmp_path, monkeypatch, capsys):
    """The element count, by hand for the elastic grasp (G 6 x n_c, J n_c x n_q, K_c, K_q; K and
    C_u; the four named maps), and sizes past graph.MAX_ELEMENTS refused before any graph is
    built (n_c = 10^9 took 16-30 s to end in CasADi's raw std::bad_alloc)."""
    from codegen import graph

    elastic = canonical("elastic", False)
    n_c, n_q = 7, 5
    assert graph.element_count(elastic.system, {"n_c": n_c, "n_q": n_q}, elastic) == {
        "inputs": 6 * n_c + n_c * n_q + n_c**2 + n_q**2, "intermediates": n_c**2 + 6 * 6,
        "outputs": 6 * 6 + n_c * 6 + n_c * n_q + 6 * n_q}
    assert graph.element_count(elastic.system, {"n_c": n_c, "n_q": n_q}, elastic, {"K_c": "diagonal"})["inputs"] \
        == 6 * n_c + n_c * n_q + n_c + n_q**2

    def no_work(*a, **k):
        raise AssertionError("work started")
    monkeypatch.setattr(graph, "build", no_work)
    for cf, sizes in ((canonical("soft_synergy_elastic", True), {"n_c": 10**9, "n_q": 5, "n_s": 2}),
                      (elastic, {"n_c": 1500, "n_q": 1000})):  # 2.25e6 in K_c and as many in K: past 4e6
        with pytest.raises(F.ParameterError, match=rf"^sizes n_c={sizes['n_c']}, n_q={sizes['n_q']}.* elements"):
            codegen.generate(cf, sizes, out_dir=tmp_path / "big")
        assert not (tmp_path / "big").exists()
    monkeypatch.setattr("fundamental.cli.generate.canonical_form", no_work)  # refused before the derivation
    assert main(["codegen", "grasp", "--levels", "elastic", "--no-preload", "--sizes", "n_c=10000,n_q=10000",
                 "--out", str(tmp_path / "big")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --sizes n_c=10000, n_q=10000") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "big").exists()


def test_foreign_files_are_protected(tmp_path):
    cf = canonical("elastic", False)
    d = tmp_path / "out"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    with pytest.raises(F.FundamentalError, match=r"holds files the generator did not write: \['notes.txt'\]"):
        codegen.generate(cf, sizes={"n_c": 6, "n_q": 4}, name="ev", out_dir=d)
    codegen.generate(cf, sizes={"n_c": 6, "n_q": 4}, name="ev", out_dir=d, force=True)
    assert (d / "notes.txt").read_text() == "mine"
    (d / "notes.txt").unlink()
    codegen.generate(cf, sizes={"n_c": 6, "n_q": 5}, name="ev", out_dir=d)  # its own files: fine
    codegen.load(d)
    # forced, the generator writes beside foreign files, never over them (nor deletes any)
    e = tmp_path / "mine"
    e.mkdir()
    (e / "README.md").write_text("my notes")
    (e / "libev-0123456789ab.so.txt").write_text("kept")
    with pytest.raises(F.FundamentalError, match=r"holds \['README.md'\], which the generator did not write"):
        codegen.generate(cf, sizes={"n_c": 6, "n_q": 4}, name="ev", out_dir=e, force=True)
    assert sorted(p.name for p in e.iterdir()) == ["README.md", "libev-0123456789ab.so.txt"]
    assert (e / "README.md").read_text() == "my notes"


def test_loader_checks_its_inputs(generated):
    d, sys, sizes, structure = generated[0]
    ev = codegen.load(d)
    p = structured(sys, sizes, structure, 1)
    with pytest.raises(F.FundamentalError, match=r"K_c was declared diagonal but has off-diagonal entries"):
        ev(dict(p, K_c=p["K_c"] + 0.1))
    with pytest.raises(F.FundamentalError, match=r"J: expected shape \(12, 16\), got \(12, 15\)"):
        ev(dict(p, J=p["J"][:, :15]))
    with pytest.raises(F.FundamentalError, match=r"missing \['S'\]"):
        ev({k: v for k, v in p.items() if k != "S"})
    with pytest.raises(F.FundamentalError, match=r"was not generated"):
        ev(p).map("tau", "w_e")


def test_cli_codegen_and_compare_with_c_backend(tmp_path, capsys):
    out = tmp_path / "allegro"
    assert main(["codegen", "grasp", "--levels", "soft_synergy_elastic", "--no-preload", "--sizes",
                 "n_c=12,n_q=16,n_s=2,n_w=6", "--structure", "K_c=diagonal,K_q=diagonal,K_sigma=diagonal",
                 "--outputs", "named", "--name", "allegro_cfge", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [".fundamental-codegen.json", "CMakeLists.txt", "Makefile", "README.md", "allegro_cfge.c",
         "allegro_cfge.h", "test_allegro_cfge.c", "bench_allegro_cfge.c", "stack.awk"])
    assert main(["compare", "grasp", "--random", "3", "--backend", "c", "--sizes", "n_c=8,n_q=6"]) == 0
    text = capsys.readouterr().out
    assert re.search(r"symbolic\s+replay\s+c", text) and "PASS" in text
    assert main(["codegen", "grasp", "--sizes", "n_c=8,n_q=6,n_s=1", "--out", str(tmp_path / "z"),
                 "--name", "bad-name"]) == 2


def test_linear_solver_factors_merge_their_solves_and_report_residuals(tmp_path, monkeypatch):
    """Large factorizations in matrix graphs are CasADi linear solvers: still exact, one solve
    per factor and dependency level, and a singular instance still returns the error code."""
    monkeypatch.setattr(codegen.graph, "FLAT_KERNEL_FLOPS", 0)
    stack, sizes = "soft_synergy_elastic", {"n_c": 9, "n_q": 8, "n_s": 2}
    for preload in (False, True):
        cf = canonical(stack, preload)
        fn, spec = codegen.graph.build(cf, sizes, None, "named", "mx", "ls")
        assert all("linear solver" in f.method for f in spec.factors)
        assert spec.n_residuals <= 2 * len(spec.factors)  # merged: not one per use
        d = tmp_path / f"ls{preload}"
        codegen.generate(cf, sizes=sizes, outputs="named", name="ls", out_dir=d, shape="mx")
        r = subprocess.run(["make", "-s", "check"], cwd=d, capture_output=True, text=True)
        assert r.returncode == 0 and "singular instance: return code 1" in r.stdout, r.stdout + r.stderr
        sys = system(stack, preload)
        p = structured(sys, sizes, None, 8)
        got, ref = codegen.load(d)(p), F.numeric_canonical_form(sys, p)
        assert_blocks_close([(pq, got.map(*pq), ref.map(*pq)) for pq in got.pairs()], tolerance(sys, p))
