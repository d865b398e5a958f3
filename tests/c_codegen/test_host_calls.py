"""The host entry points of a generated evaluator (inputs checked and packed in C): the fast
single call, the prepared call for loops and the threaded batch agree with the Python path, the
closed forms and the dense solve; a bad value is refused with the field named, whichever path
sees it first."""

import numpy as np
import pytest
from oracles import assert_blocks_close, generated_evaluator, positive_params

import fundamental as F

CASES = {  # stack, preload, sizes, structure
    "diag": ("soft_synergy_elastic", True, (9, 8, 2), {"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"}),
    "dense": ("soft_synergy_elastic", True, (7, 5, 2), {"K_q": "symmetric"}),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request, tmp_path_factory):
    return generated_evaluator(CASES[request.param], tmp_path_factory.mktemp(request.param))


def instance(sys, sizes, structure, seed):
    return positive_params(sys, sizes, structure, np.random.default_rng(seed))


def test_fast_call_equals_the_python_path_and_the_dense_solve(built):
    ev, sys, sizes, structure = built
    p = instance(sys, sizes, structure, 1)
    fast = ev(p)
    slow = ev({k: v.tolist() for k, v in p.items()})  # lists: the Python path converts and checks
    ref = F.numeric_canonical_form(sys, p)
    for o, i in fast.pairs():
        assert np.array_equal(fast.map(o, i), slow.map(o, i))
    assert_blocks_close([(pq, fast.map(*pq), ref.map(*pq)) for pq in fast.pairs()], 1e-9)


def test_prepared_call_follows_what_is_written_into_its_inputs(built):
    ev, sys, sizes, structure = built
    p, q = instance(sys, sizes, structure, 2), instance(sys, sizes, structure, 3)
    call = ev.prepare(p)
    first = {pq: call().map(*pq).copy() for pq in call().pairs()}
    for pq, v in first.items():
        assert np.array_equal(v, ev(p).map(*pq))
    call.update(**q)
    second = call()
    for pq in second.pairs():
        assert np.array_equal(second.map(*pq), ev(q).map(*pq))
    call.inputs["K_c"][0, 0] = np.nan  # written directly into the buffer: the C still checks it
    with pytest.raises(F.ParameterError, match="K_c: non-finite"):
        call()
    with pytest.raises(TypeError):  # the C reads the bound buffers: another array in their place is refused
        call.inputs["K_c"] = q["K_c"]


@pytest.mark.parametrize("threads", [1, 2])
def test_batch_on_threads_equals_one_call_per_instance(built, threads):
    ev, sys, sizes, structure = built
    count = 1300  # three chunks, the last one short
    ps = [instance(sys, sizes, structure, 100 + k) for k in range(count)]
    stacked = {k: np.stack([p[k] for p in ps]) for k in ps[0]}
    bad_nan, bad_spd = 7, 1100
    stacked["K_q"][bad_nan, 0, 0] = np.nan
    stacked["K_c"][bad_spd] = -stacked["K_c"][bad_spd]
    out = ev.batch(stacked, threads=threads)
    assert out.status[bad_nan] == 2 and "K_q has non-finite" in out.problems[bad_nan]
    assert out.status[bad_spd] == 4 and "K_c" in out.problems[bad_spd]
    ok = [k for k in range(count) if k not in (bad_nan, bad_spd)]
    assert np.all(out.status[ok] == 0) and set(out.problems) == {bad_nan, bad_spd}
    for k in (0, 511, 512, 1299):
        single = ev(ps[k])
        for pq in single.pairs():
            assert np.array_equal(out.map(*pq)[k], single.map(*pq))
    assert all(np.isnan(out.map(*pq)[bad_nan]).all() for pq in out.pairs())


def test_two_threads_give_the_same_numbers_as_one(built):
    ev, sys, sizes, structure = built
    ps = [instance(sys, sizes, structure, 7 + k) for k in range(1500)]
    stacked = {k: np.stack([p[k] for p in ps]) for k in ps[0]}
    one, two = ev.batch(stacked, threads=1), ev.batch(stacked, threads=2)
    for pq in one.pairs():
        assert np.array_equal(one.map(*pq), two.map(*pq))


@pytest.mark.parametrize("spoil, message", [
    (lambda p: p["K_c"].__setitem__((0, 0), np.inf), "K_c: non-finite"),
    (lambda p: p.__setitem__("K_c", -p["K_c"]), "K_c: a stiffness must be positive definite"),
    (lambda p: p["K_c"].__setitem__((0, 1), p["K_c"][0, 1] + 1.0), "K_c"),
])
def test_the_c_checks_refuse_with_the_python_message(built, spoil, message):
    ev, sys, sizes, structure = built
    p = instance(sys, sizes, structure, 4)
    spoil(p)
    with pytest.raises(F.ParameterError, match=message):
        ev(p)


@pytest.mark.parametrize("bad, message", [(0, "threads"), (-1, "threads"), (True, "threads"), (1.5, "threads")])
def test_bad_thread_counts_are_refused(built, bad, message):
    ev, sys, sizes, structure = built
    p = instance(sys, sizes, structure, 5)
    with pytest.raises(F.ParameterError, match=message):
        ev.batch({k: v[None] for k, v in p.items()}, threads=bad)


def test_the_host_module_and_the_ctypes_path_give_the_same_numbers(built, monkeypatch):
    """Where Python's headers exist the loader builds codegen/host.c (inputs by the buffer
    protocol); without it the ctypes path serves, with the same numbers and the same errors."""
    import sysconfig
    from pathlib import Path

    ev, sys, sizes, structure = built
    has_headers = (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file()
    assert (ev._host is not None) == has_headers
    p = instance(sys, sizes, structure, 9)
    with_host = ev(p)
    call = ev.prepare(p)
    prepared = {pq: call().map(*pq).copy() for pq in with_host.pairs()}
    monkeypatch.setattr(ev, "_host", None)
    without = ev(p)
    for pq in with_host.pairs():
        assert np.array_equal(with_host.map(*pq), without.map(*pq))
        assert np.array_equal(prepared[pq], ev.prepare(p)().map(*pq))
    p["K_c"][0, 0] = np.nan
    with pytest.raises(F.ParameterError, match="K_c: non-finite"):
        ev(p)


def test_arrays_in_any_memory_layout_take_the_c_checks_with_the_same_numbers(built):
    """A transpose or a strided slice (as the humanoid's Q and U come) is copied into the bound
    buffers and checked in C: the numbers of the contiguous call, a NaN named the same way."""
    ev, sys, sizes, structure = built
    p = instance(sys, sizes, structure, 11)
    ref = ev(p)
    strided = {k: np.asfortranarray(v) if k in ("G", "J") else np.repeat(v, 2, axis=1)[:, ::2] for k, v in p.items()}
    assert not any(a.flags.c_contiguous for k, a in strided.items() if k == "G" or a.shape[1] > 1)
    assert ev._fast(strided) is not None  # not the Python path
    out = ev(strided)
    for pq in ref.pairs():
        assert np.array_equal(out.map(*pq), ref.map(*pq))
    strided["G"][0, 0] = np.nan
    with pytest.raises(F.ParameterError, match="G: non-finite"):
        ev(strided)
