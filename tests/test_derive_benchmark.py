"""``benchmarks/derive.py``: its naive path on the variable-stiffness stacks (which crashed with
"TypeError: Cannot convert symbols to int": n_p was left a symbol) against the dense numeric
solve of the same system on random numbers, and its report, which tells a crash (type and
message, in the table and on stderr, exit 1) from a timeout ("> N s")."""

import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fundamental as F

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import derive  # noqa: E402 - the benchmark, from its folder


def _value(e, numbers: dict, memo: dict) -> float:
    """A SymPy expression on numbers, each shared subexpression once (LUsolve's result is a DAG
    whose tree is far too large to substitute into)."""
    if id(e) in memo:
        return memo[id(e)]
    if e.is_Symbol:
        v = numbers[e]
    elif e.is_Number:
        v = float(e)
    elif e.is_Add:
        v = sum(_value(a, numbers, memo) for a in e.args)
    elif e.is_Mul:
        v = float(np.prod([_value(a, numbers, memo) for a in e.args]))
    elif e.is_Pow:
        v = _value(e.base, numbers, memo) ** _value(e.exp, numbers, memo)
    else:
        raise TypeError(f"unexpected {type(e).__name__} in the naive solve")
    memo[id(e)] = v
    return v


@pytest.mark.parametrize("stack", ["vsa", "soft_synergy_vsa"])
def test_the_naive_solve_of_a_vsa_stack_is_the_dense_solve(stack):
    m, row, col = derive.naive_solve(stack)  # raised TypeError: Cannot convert symbols to int
    system = F.models.grasp(stack, preload=True, n_w=3, sizes=derive.SMALL)
    params = F.random_params(system, {}, np.random.default_rng(7))
    numbers = {}
    for name, p in system.parameters.items():  # the benchmark's scalar symbols, entry by entry
        symbols = derive.scalar_matrix(name, *params[name].shape, p.structure == "spd")
        numbers.update({symbols[i, j]: params[name][i, j] for i in range(symbols.rows) for j in range(symbols.cols)})
    memo = {}
    naive = np.array([[_value(m[i, j], numbers, memo) for j in range(m.cols)] for i in range(m.rows)])
    dense = F.numeric_canonical_form(system, params)  # numpy's solve of the assembled system
    outputs = [v.name for v in system.variables if v.name not in system.default_inputs]
    reference = np.block([[dense.map(o, i) for i in system.default_inputs] for o in outputs])
    assert naive.shape == reference.shape
    assert np.allclose(naive, reference, rtol=1e-9, atol=1e-9 * np.abs(reference).max())
    # the entry the benchmark cancels is C_g[0, 0]; GEROME-B's derivation at these sizes agrees
    C_g = F.canonical_form(system).evaluate(params).named("grasp_compliance")
    assert np.isclose(naive[row, col], C_g[0, 0], rtol=1e-9) and np.isclose(C_g[0, 0], dense.map("u", "w_e")[0, 0])


def _raises(stack):
    raise TypeError("Cannot convert symbols to int")


def _sleeps(stack):
    time.sleep(60)


def _dies(stack):
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_crash_is_reported_as_a_crash(monkeypatch):
    monkeypatch.setattr(derive, "naive_solve", _raises)
    naive = derive.naive_time("vsa", 30)
    assert naive.crash == "TypeError: Cannot convert symbols to int" and not naive.timed_out
    line = derive.row("vsa", 0.1, naive, 30)
    assert line.endswith("TypeError: Cannot convert symbols to int") and "crash" in line and "> " not in line


def test_a_timeout_is_reported_as_a_timeout(monkeypatch):
    monkeypatch.setattr(derive, "naive_solve", _sleeps)
    start = time.monotonic()
    naive = derive.naive_time("vsa", 1)
    assert time.monotonic() - start < 30  # the worker was stopped at the cap
    assert naive.timed_out and naive.crash is None and naive.solve is None
    line = derive.row("vsa", 0.1, naive, 1)
    assert "> 1 s" in line and "> 1 s (cap)" in line and "crash" not in line


def test_a_worker_killed_by_a_signal_is_a_crash(monkeypatch):
    monkeypatch.setattr(derive, "naive_solve", _dies)
    naive = derive.naive_time("vsa", 30)
    assert naive.crash == "the worker died (exit code -9)" and not naive.timed_out


def test_the_run_exits_1_and_says_which_rows_crashed(monkeypatch, capsys):
    monkeypatch.setattr(derive, "naive_solve", _raises)
    monkeypatch.setattr(derive, "derive_time", lambda stack, repeat: 0.01)
    monkeypatch.setattr(sys, "argv", ["derive.py", "--stacks", "rigid,vsa", "--repeat", "1", "--cap", "30"])
    assert derive.main() == 1
    out, err = capsys.readouterr()
    rows = out.splitlines()[2:]
    assert len(rows) == 2 and all(r.endswith("TypeError: Cannot convert symbols to int") for r in rows)
    assert "derive.py: vsa: crashed: TypeError: Cannot convert symbols to int" in err
    assert err.strip().endswith("2 of 2 rows crashed (rigid, vsa)")
