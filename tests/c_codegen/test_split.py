"""The flattened core split into part functions (codegen.split): the statements are CasADi's in
their order, so the split evaluator gives the bits of the unsplit one, single calls, the batch
and the SIMD lanes alike; no part holds more than PART statements; values live across parts go
through the work vector, which does not grow; and a function split cannot be is left alone."""

import re
import subprocess

import numpy as np
import pytest
from oracles import generated_evaluator, positive_params

from codegen import lanes, split
from codegen.toolchain import compiler

CASE = ("soft_synergy_elastic", True, (6, 5, 2), {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"})


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The same evaluator unsplit and split into parts of 150 statements."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(split, "PART", 10**9)
        whole = generated_evaluator(CASE, tmp_path_factory.mktemp("whole"), shape="sx")
        mp.setattr(split, "PART", 150)
        parts = generated_evaluator(CASE, tmp_path_factory.mktemp("parts"), shape="sx")
    return whole, parts


def instances(sys, sizes, structure, count):
    rng = np.random.default_rng(3)
    p = positive_params(sys, sizes, structure, rng)
    return {k: np.repeat(v[None], count, axis=0) * (1 + 0.1 * rng.random((count, 1, 1))) for k, v in p.items()}, p


def test_the_split_evaluator_gives_the_bits_of_the_unsplit_one(pair):
    (whole, sys, sizes, structure), (parts, *_) = pair
    source = (parts.out_dir / "ev.c").read_text()
    calls = re.findall(r"^  ev_f0_part(\d+)\(arg, res, w\);$", source, flags=re.M)
    assert len(calls) > 3 and "ev_f0_part" not in (whole.out_dir / "ev.c").read_text()
    assert parts.work_size == whole.work_size  # the live values go through w: no more work
    for body in re.findall(r"^static void ev_f0_part\d+\(.*?\n(.*?)^\}$", source, flags=re.M | re.S):
        own = [s for s in body.splitlines() if not split.SLOT.fullmatch(s.strip())
               and not s.strip().startswith(("(void)", "casadi_real "))]
        assert 0 < len(own) <= 150
    assert split.statements(source, 0) == [s for s in split.statements((whole.out_dir / "ev.c").read_text(), 0)
                                           if not s.startswith(("(void)", "casadi_real ")) and s != "return 0;"]
    stacks, p = instances(sys, sizes, structure, 2 * lanes.LANES + 1)
    one, two = whole(p), parts(p)
    for name, a in one.arrays.items():
        assert np.array_equal(a, two.arrays[name]), name
    assert one.accuracy.error_estimate == two.accuracy.error_estimate
    for simd in (False, True):
        a, b = whole.batch(stacks, threads=1, simd=simd), parts.batch(stacks, threads=1, simd=simd)
        assert np.array_equal(a.status, b.status) and np.array_equal(a.accuracy, b.accuracy, equal_nan=True)
        for name in a.arrays:
            assert np.array_equal(a.arrays[name], b.arrays[name]), (name, simd)
    assert parts.lanes() is not None  # the lanes read the parts joined


def test_make_check_passes_on_the_split_evaluator(pair):
    _, (parts, *_) = pair
    r = subprocess.run(["make", "-s", "check"], cwd=parts.out_dir, capture_output=True, text=True)
    assert r.returncode == 0 and "PASS: 0 failure(s)" in r.stdout, r.stdout + r.stderr


HEAD = "static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"


def core(lines, declared=8):
    return (HEAD + f"  {split.VOID}\n  casadi_real " + ", ".join(f"a{k}" for k in range(declared)) + ";\n"
            + "".join(f"  {s}\n" for s in lines) + "  return 0;\n}\n")


def test_live_values_cross_parts_through_w_and_dead_ones_are_stored(monkeypatch, tmp_path):
    """a2 lives from the first part into the last, past the second; a1 is rewritten in the second
    part before it is read (not stored by the first); a3 is written and never read (stored, so
    that no local is set but unused)."""
    monkeypatch.setattr(split, "PART", 3)
    lines = ["a0=arg[0]? arg[0][0] : 0;", "a1=(a0*a0);", "a2=(a1+a0);",
             "a1=sqrt(a0);", "a3=(a1+a1);", "a4=(a1*a0);",
             "a5=(a2-a4);", "if (res[0]!=0) res[0][0]=a5;", "if (res[0]!=0) res[0][1]=a1;"]
    src = split.split_core(core(lines, 6), "t_")
    parts = re.findall(r"^static void (t_f0_part\d+)\(.*?\n(.*?)^\}$", src, flags=re.M | re.S)
    assert [p for p, _ in parts] == ["t_f0_part0", "t_f0_part1", "t_f0_part2"]
    slots = [[s for s in body.split() if split.SLOT.fullmatch(s)] for _, body in parts]
    assert slots == [["w[0]=a0;", "w[2]=a2;"], ["a0=w[0];", "w[1]=a1;", "w[3]=a3;", "w[4]=a4;"],
                     ["a2=w[2];", "a4=w[4];", "a1=w[1];"]]
    assert split.statements(src, 0) == lines
    program = tmp_path / "t.c"
    program.write_text("#include <math.h>\n#include <stdio.h>\n#define casadi_real double\n#define casadi_int int\n"
                       + src + core(lines, 6).replace("casadi_f0", "whole").replace("return 0;", "(void)a3; return 0;") + """
int main(void) {
  const double x = 2.25; const casadi_real *arg[1] = { &x }; double y[2] = { 0, 0 }, z[2] = { 1, 1 }, w[8];
  casadi_real *res[1] = { y }, *res2[1] = { z };
  casadi_f0(arg, res, 0, w, 0); whole(arg, res2, 0, 0, 0);
  printf("%a %a %a %a\\n", y[0], z[0], y[1], z[1]);
  return y[0] == z[0] && y[1] == z[1] && y[0] == 7.3125 - 3.375 && y[1] == 1.5 ? 0 : 1;
}
""")
    exe = tmp_path / "t"
    subprocess.run([compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", str(exe), str(program),
                    "-lm"], check=True)
    assert subprocess.run([str(exe)]).returncode == 0


@pytest.mark.parametrize("odd", ["a1=w[0];", "for (a1=0; a1<3; ++a1) {", "casadi_f1(arg, res, iw, w, 0);",
                                 "a9=(a1*a1);"])
def test_a_function_that_is_not_straight_line_code_of_its_locals_is_left_alone(monkeypatch, odd):
    monkeypatch.setattr(split, "PART", 1)
    src = core(["a0=arg[0]? arg[0][0] : 0;", "a1=(a0*a0);", odd, "if (res[0]!=0) res[0][0]=a1;"])
    assert split.split_core(src, "t_") == src
    assert split.split_core(src.replace(odd, "a2=a1;"), "t_") != src.replace(odd, "a2=a1;")
