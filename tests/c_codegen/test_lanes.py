"""The SIMD batch (codegen.lanes): every statement form of CasADi's flattened core keeps its C
meaning on vectors (checked bit for bit against the scalar C on special values: NaN, signed
zeros, infinities), and a batch across lanes gives the bits of the scalar batch, statuses
and reasons included, on evaluators with and without pivoting, padded groups and threads."""

import struct
import subprocess
import warnings

import numpy as np
import pytest
from oracles import assert_blocks_close, generated_evaluator, positive_params

import fundamental as F
from codegen import lanes
from codegen.toolchain import compiler
from fundamental.core.tolerance import ACCURACY_RTOL

FORMS = ["(a0<a1)", "(a0<=a1)", "(a0==a1)", "(a0!=a1)", "(a0&&a1)", "(a0||a1)", "(!a0)", "(a0?a1:0)",
         "casadi_fabs(a0)", "sqrt(a0)", "casadi_sq(a1)", "(2./a0)", "(-a1)", "-1.5", "(a0/a1)", "(a0-a1)",
         "(a0*a1)", "(a0+a1)", "(a0?a1:a0)"]
SPECIAL = [0.0, -0.0, 1.0, -2.5, 3.0, np.inf, -np.inf, np.nan, 1e-310, 4.0]


def scalar_core():
    """A core in CasADi's SX style: two inputs, one output per statement form."""
    body = ["  (void)arg; (void)res; (void)iw; (void)w; (void)mem;",
            "  casadi_real " + ", ".join(f"a{k}" for k in range(len(FORMS) + 2)) + ";",
            "  a0=arg[0]? arg[0][0] : 0;", "  a1=arg[0]? arg[0][1] : 0;"]
    for k, form in enumerate(FORMS):
        body += [f"  a{k + 2}={form};", f"  if (res[0]!=0) res[0][{k}]=a{k + 2};"]
    return ("static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, "
            "int mem) {\n" + "\n".join(body) + "\n  return 0;\n}\n")


def test_every_statement_form_keeps_its_c_meaning_on_lanes(tmp_path):
    pairs = [(x, y) for x in SPECIAL for y in SPECIAL]
    pairs += [(0.0, 0.0)] * (-len(pairs) % lanes.LANES)
    core = lanes.lane_core(scalar_core(), 0)
    assert core is not None
    n, m = len(pairs), len(FORMS)
    values = ", ".join(repr(float(v)).replace("nan", "NAN").replace("inf", "INFINITY") for p in pairs for v in p)
    program = f"""#include <math.h>
#include <stdio.h>
#include <string.h>
#define casadi_real double
#define casadi_int int
static casadi_real casadi_sq(casadi_real x) {{ return x*x; }}
static casadi_real casadi_fabs(casadi_real x) {{ return fabs(x); }}
{scalar_core()}
{lanes.PRELUDE.format(LANES=lanes.LANES)}
{core}
int main(void) {{
  static const double in[{2 * n}] = {{ {values} }};
  double soa_in[2 * LANES], soa_out[{m} * LANES], slots[LANE_SLOTS * LANES], out[{m}];
  int g, l, k;
  for (g = 0; g < {n}; g += LANES) {{
    const double *arg[1]; double *res[1];
    for (l = 0; l < LANES; ++l) {{ soa_in[l] = in[2 * (g + l)]; soa_in[LANES + l] = in[2 * (g + l) + 1]; }}
    arg[0] = soa_in; res[0] = soa_out;
    lane_core(arg, res, slots);
    for (l = 0; l < LANES; ++l) {{
      const double *sarg[1] = {{ in + 2 * (g + l) }}; double *sres[1] = {{ out }};
      casadi_f0(sarg, sres, 0, 0, 0);
      for (k = 0; k < {m}; ++k) printf("%a %a\\n", out[k], soa_out[k * LANES + l]);
    }}
  }}
  return 0;
}}
"""
    (tmp_path / "t.c").write_text(program)
    exe = tmp_path / "t"
    subprocess.run([compiler(), *lanes.FLAGS[:-2], "-o", str(exe), str(tmp_path / "t.c"), "-lm"], check=True)
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")[:-1]
    assert len(lines) == n * m
    for k, line in enumerate(lines):
        scalar, lane = (float.fromhex(v) for v in line.split())
        pair, form = pairs[k // m], FORMS[k % m]
        same = (np.isnan(scalar) and np.isnan(lane)) or struct.pack("d", scalar) == struct.pack("d", lane)
        assert same, f"{form} on {pair}: scalar {scalar!r}, lanes {lane!r}"


def test_an_unknown_statement_gives_no_lane_core():
    core = scalar_core().replace("a2=(a0<a1);", "a2=fmin(a0,a1);")
    assert lanes.lane_core(core, 0) is None
    assert lanes.lane_core(scalar_core() + scalar_core().replace("casadi_f0", "casadi_f1"), 0) is None


CASES = {  # stack, preload, sizes, structure
    "pivoting": ("soft_synergy_elastic", True, (9, 8, 2), {"K_c": "diagonal", "K_q": "diagonal",
                                                             "K_sigma": "diagonal"}),
    "symmetric": ("soft_synergy_elastic", False, (7, 5, 2), {"K_q": "symmetric"}),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request, tmp_path_factory):
    ev, sys, sizes, structure = generated_evaluator(CASES[request.param], tmp_path_factory.mktemp(request.param),
                                                    shape="sx")
    assert ev.lanes() is not None
    return ev, sys, sizes, structure


def stacks(sys, sizes, structure, count):
    """count instances (not a multiple of LANES: the last group is padded), some refused or singular."""
    rng = np.random.default_rng(5)
    p = positive_params(sys, sizes, structure, rng)
    out = {k: np.repeat(v[None], count, axis=0) * (1 + 0.05 * rng.random((count, 1, 1))) for k, v in p.items()}
    out["K_c"][3, 0, 0] = np.nan  # refused: non-finite
    out["K_c"][6, 0, 0] = -1.0  # refused: not positive definite
    out["G"][9] = 0.0  # singular: nothing holds the object
    return out, p


def test_lanes_give_the_bits_of_the_scalar_batch(built):
    ev, sys, sizes, structure = built
    count = 8 * lanes.LANES + 3
    st, p = stacks(sys, sizes, structure, count)
    scalar = ev.batch(st, threads=1)
    for threads in (1, 2):
        simd = ev.batch(st, threads=threads, simd=True)
        assert np.array_equal(simd.status, scalar.status)
        assert simd.problems == scalar.problems
        # the same accuracy estimate: the estimator runs on each lane's factors, bit for bit
        assert np.array_equal(simd.accuracy, scalar.accuracy, equal_nan=True)
        for name, a in scalar.arrays.items():
            ok = simd.status == 0
            assert np.array_equal(simd.arrays[name][ok], a[ok]), name
    assert list(np.flatnonzero(scalar.status)) == [3, 6, 9] and scalar.status[9] == 1
    assert np.isnan(scalar.accuracy[[3, 6]]).all() and scalar.accuracy[9] == np.inf
    assert np.all(scalar.accuracy[scalar.status == 0] <= ACCURACY_RTOL)
    one = ev(p)  # and a batch's instance is the single call's
    first = ev.batch({k: v[None] for k, v in p.items()}, simd=True)
    ref = F.numeric_canonical_form(sys, p)
    for pq in one.pairs():
        assert np.array_equal(first.map(*pq)[0], one.map(*pq))
    assert_blocks_close([(pq, one.map(*pq), ref.map(*pq)) for pq in one.pairs()], 1e-9)


def test_a_kernel_call_core_warns_and_runs_the_scalar_batch(tmp_path):
    ev, sys, sizes, _ = generated_evaluator(("soft_synergy_elastic", False, (9, 8, 2), {}), tmp_path, shape="mx")
    assert ev.lanes() is None
    st, _ = stacks(sys, sizes, {}, 11)
    with pytest.warns(UserWarning, match="no SIMD lane core"):
        simd = ev.batch(st, simd=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scalar = ev.batch(st)
    assert np.array_equal(simd.status, scalar.status)
    with pytest.raises(F.ParameterError, match="simd must be True or False"):
        ev.batch(st, simd="yes")
