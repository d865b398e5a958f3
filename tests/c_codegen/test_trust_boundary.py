"""Generated folders as a trust boundary: tampered, partial, linked or hostile folders are refused
by name, never followed, never crash the process (loader cases run in a subprocess), and user
text never becomes C."""

import json
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import codegen
import fundamental as F
from codegen import folder

SIZES = {"n_c": 6, "n_q": 4}


@lru_cache(maxsize=None)
def cf():
    return F.canonical_form(F.models.grasp("elastic", preload=False))


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """One generated folder, copied fresh for each test that tampers with it."""
    d = tmp_path_factory.mktemp("pristine") / "ev"
    codegen.generate(cf(), SIZES, name="ev", out_dir=d, command="pytest")
    return d


@pytest.fixture
def ev_dir(pristine, tmp_path):
    d = tmp_path / "ev"
    shutil.copytree(pristine, d)
    return d


def load_in_subprocess(d: Path) -> subprocess.CompletedProcess:
    """Load and call the evaluator in a child process: a crash there is a failed test, not a dead run."""
    code = ("import sys, numpy as np, codegen, fundamental as F\n"
            "try:\n"
            f"    ev = codegen.load({str(d)!r})\n"
            "except F.FundamentalError as e:\n"
            "    print('REFUSED', e); sys.exit(3)\n"
            "p = F.random_params(F.models.grasp('elastic', preload=False), {'n_c': 6, 'n_q': 4}, np.random.default_rng(0))\n"
            "print('OK', float(ev(p).named('grasp_compliance')[0, 0]))\n")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)


def test_the_pristine_folder_loads(ev_dir):
    r = load_in_subprocess(ev_dir)
    assert r.returncode == 0 and r.stdout.startswith("OK"), r.stdout + r.stderr


@pytest.mark.parametrize("edit, message", [
    (lambda d: (d / "ev.c").write_text((d / "ev.c").read_text() + "\n/* edited */\n"), "SHA-256 mismatch"),
    (lambda d: (d / "ev.h").write_text((d / "ev.h").read_text().replace("EV_WORK_SIZE", "EV_WORK_SIZE_X", 1)),
     "SHA-256 mismatch"),
    (lambda d: _manifest(d, work_size=3), "SHA-256|WORK_SIZE"),
    (lambda d: _manifest(d, outputs=[dict(o, rows=o["rows"] + 3) for o in _read(d)["outputs"]]), "_SIZE is"),
    (lambda d: _manifest(d, name="../evil"), "not a C identifier"),
    (lambda d: _manifest(d, files=["../outside.c"], hashes={"../outside.c": "0"}), "not a plain file name"),
    (lambda d: _manifest(d, version=1), "manifest version"),
    (lambda d: _manifest(d, hashes={}), "hashes do not cover"),
    (lambda d: (d / folder.MANIFEST).write_text("{not json"), "not a readable manifest"),
    (lambda d: (d / "ev.c").unlink(), "missing or not a regular file"),
    (lambda d: _manifest(d, inputs=[dict(i, name="x; rm -rf") for i in _read(d)["inputs"]]), "not a C identifier"),
    # the manifest against the header: a raw work buffer too small crashed the process (SIGSEGV)
    (lambda d: _manifest(d, raw_work_size=1), "RAW_WORK_SIZE is"),
    (lambda d: _manifest(d, inputs=[dict(i, rows=i["rows"] + 1) for i in _read(d)["inputs"]]), "_SIZE is"),
    (lambda d: _manifest(d, factors=_read(d)["factors"][:-1]), "FACTORS is"),
    # two outputs' physical names swapped: named() handed out one block as the other
    (lambda d: _manifest(d, outputs=[dict(o, physical=p) for o, p in zip(
        _read(d)["outputs"], [o["physical"] for o in _read(d)["outputs"]][::-1], strict=True)]), "its outputs are"),
])
def test_a_tampered_folder_is_refused_by_name(ev_dir, edit, message):
    edit(ev_dir)
    r = load_in_subprocess(ev_dir)
    assert r.returncode == 3 and "REFUSED" in r.stdout, r.stdout + r.stderr
    import re
    assert re.search(message, r.stdout), r.stdout


def _read(d):
    return json.loads((d / folder.MANIFEST).read_text())


def _manifest(d, **changes):
    meta = dict(_read(d), **changes)
    (d / folder.MANIFEST).write_text(json.dumps(meta))


def test_regeneration_never_writes_through_a_symlink(ev_dir, tmp_path):
    outside = tmp_path / "outside.c"
    outside.write_text("precious")
    (ev_dir / "ev.c").unlink()
    (ev_dir / "ev.c").symlink_to(outside)
    with pytest.raises(F.ParameterError, match="symbolic link"):
        codegen.generate(cf(), SIZES, name="ev", out_dir=ev_dir, command="pytest")
    assert outside.read_text() == "precious"
    link = tmp_path / "link"
    link.symlink_to(ev_dir)
    with pytest.raises(F.ParameterError, match="symbolic link"):
        codegen.generate(cf(), SIZES, name="ev", out_dir=link, command="pytest")


def test_a_failed_regeneration_leaves_the_previous_evaluator(ev_dir):
    before = {p.name: p.read_bytes() for p in ev_dir.iterdir()}
    (ev_dir / "README.md").unlink()
    (ev_dir / "README.md").mkdir()  # a target that cannot be replaced
    with pytest.raises(F.ParameterError, match="not a regular file"):
        codegen.generate(F.canonical_form(F.models.grasp("elastic", preload=True)), SIZES, name="ev", out_dir=ev_dir)
    after = {p.name: p.read_bytes() for p in ev_dir.iterdir() if p.is_file()}
    assert {k: v for k, v in before.items() if k != "README.md"} == {k: v for k, v in after.items()}
    assert not [p for p in ev_dir.parent.iterdir() if p.name.startswith(".ev.")]  # no temporary left


def test_user_text_cannot_close_a_comment(tmp_path):
    d = tmp_path / "inj"
    command = 'fundamental codegen */ int injected_symbol(void) { return 1; } /* \n evil:'
    codegen.generate(cf(), SIZES, name="inj", out_dir=d, command=command)
    for f in ("inj.c", "inj.h", "test_inj.c"):
        text = (d / f).read_text()
        assert "int injected_symbol(void)" in text and "*/ int injected" not in text
    lib = codegen.build.compile_library(d)
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True).stdout
    assert "injected_symbol" not in symbols and "inj_eval" in symbols
    assert "\n evil:" not in (d / "Makefile").read_text() + (d / "README.md").read_text()


def test_a_trigraph_in_user_text_stays_text(tmp_path):
    """??/ is a backslash in ISO C (a line splice, an error under -Werror): written ?\\?/ in comments."""
    d = tmp_path / "tri"
    codegen.generate(cf(), SIZES, name="tri", out_dir=d, command="regenerate me ??/")
    assert "??/" not in (d / "tri.c").read_text() and "?\\?/" in (d / "tri.c").read_text()
    done = subprocess.run(["make", "-C", str(d), "check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


@pytest.mark.parametrize("name", ["test", "all", "clean", "help", "install", "Package"])
def test_a_name_cmake_reserves_is_refused(name, tmp_path):
    with pytest.raises(F.ParameterError, match="CMake reserves"):
        codegen.generate(cf(), SIZES, name=name, out_dir=tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_a_failed_compile_leaves_the_previous_library(ev_dir):
    good = codegen.build.compile_library(ev_dir)
    with pytest.raises(RuntimeError, match="compiling"):
        codegen.build.compile_library(ev_dir, flags=["-std=c99", "--no-such-flag"])
    assert good.exists() and not [p for p in ev_dir.iterdir() if p.name.startswith(".lib")]


def test_concurrent_loads_of_a_fresh_folder(ev_dir):
    """Four processes compile and load the same folder at once: each gets a whole library."""
    for p in ev_dir.glob("lib*.so"):
        p.unlink()
    code = ("import sys, codegen\n"
            f"ev = codegen.load({str(ev_dir)!r})\n"
            "print('OK')\n")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(4)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 and o.strip() == "OK" for p, (o, _) in zip(procs, outs, strict=True)), outs
    assert len(list(ev_dir.glob("lib*.so"))) == 1


def test_a_bad_instance_is_flagged_not_the_batch(pristine):
    ev = codegen.load(pristine)
    system = F.models.grasp("elastic", preload=False)
    ps = [F.random_params(system, SIZES, np.random.default_rng(k)) for k in range(5)]
    ps[1]["J"][0, 0] = np.nan
    ps[3]["K_c"] = -ps[3]["K_c"]  # not positive definite
    stacked = {k: np.stack([p[k] for p in ps]) for k in ps[0]}
    out = ev.batch(stacked)
    assert out.status.tolist() == [0, 2, 0, 4, 0]
    assert "instance 1: J has non-finite values" in out.problems[1] and "instance 3: K_c" in out.problems[3]
    assert np.isnan(out.named("grasp_compliance")[1]).all()
    ref = F.numeric_canonical_form(system, ps[4]).named("grasp_compliance")
    assert np.allclose(out.named("grasp_compliance")[4], ref, rtol=1e-9, atol=1e-12)
    with pytest.raises(F.ParameterError, match="no instance"):
        ev.batch({k: v[:0] for k, v in stacked.items()})
    with pytest.raises(F.ParameterError, match="K_c: a stiffness must be positive definite"):
        ev(ps[3])  # one call refuses as cf.evaluate does
    with pytest.raises(F.ParameterError, match="J: non-finite value"):
        ev(ps[1])


def test_the_c_returns_code_2_for_non_finite_input(pristine, tmp_path):
    """The C checks its own inputs, so a caller that is not Python gets the documented code: the
    generated test program feeds it a NaN, then 1e101 (past the cap), and expects code 2."""
    d = tmp_path / "build"
    shutil.copytree(pristine, d)
    out = subprocess.run(["make", "-s", "-C", str(d), "check"], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "non-finite instance: return code 2 (expected 2)" in out.stdout
    assert "too large instance: return code 2 (expected 2)" in out.stdout  # past MAX_MAGNITUDE (1e100)


def test_a_folder_reached_through_a_link_is_not_loaded(pristine, tmp_path):
    """The folder trusted is the one named: a link to a generated folder is refused by name."""
    import os

    link = tmp_path / "link"
    os.symlink(pristine, link)
    with pytest.raises(F.ParameterError, match="symbolic link"):
        codegen.load(link)
