"""Sweeps cannot lose or mix rows: every chunk carries its design and range and is verified on
resume; force into another sweep's folder never reads its rows; the table holds each instance
once; sizes, workers, chunks, seeds and samples are bounded before anything is written; an
interrupted run resumes and never leaves results behind. Tables are checked against the
instances computed one by one from the task analysis (not through the sweep)."""

import itertools
import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest

import fundamental as F
from fundamental.cli import main
from fundamental.sweeps import Design, linspace, runner, sweep

A = Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=6, seed=3)
B = Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=4, seed=9)
_REFERENCE = {}


def reference(design: Design) -> pd.DataFrame:
    """Each instance alone: n_s drawn from its own seed, its synergy matrix from the same seed
    (as documented in sweeps.problems), its task dimensions from all_named_tasks."""
    if design.digest() not in _REFERENCE:
        lo, hi = design.random["n_s"]
        rows = []
        for k in range(design.samples):
            n_s = np.random.default_rng([design.seed, k]).uniform(lo, hi)
            S = np.random.default_rng([design.seed, k]).standard_normal((4, int(round(n_s))))
            g = F.examples.load("precision-grasp", synergies=S)
            dims = {f"dim_{n}": float(t.dimension) for n, t in F.tasks.all_named_tasks(g.system(), g.parameters()).items()}
            rows.append({"index": k, "n_s": n_s, **dims})
        _REFERENCE[design.digest()] = pd.DataFrame(rows)
    return _REFERENCE[design.digest()]


def assert_table(table: pd.DataFrame, design: Design):
    ref = reference(design)
    assert list(table["index"]) == list(range(design.size)) and (table["status"] == "ok").all()
    pd.testing.assert_frame_equal(table[list(ref.columns)].reset_index(drop=True), ref, check_dtype=False)


def run(design, out=None, **kw):
    return sweep(design, out, scheduler="serial", progress=False, **{"chunk": 2, **kw})


def tree(folder):
    """Every file under ``folder`` with its bytes: a refusal must leave it as it was."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))} if folder.exists() else None


@pytest.fixture(scope="module")
def done_a(tmp_path_factory):
    """A finished sweep of A in chunks of 2 (three chunks), kept pristine: tests copy it."""
    out = tmp_path_factory.mktemp("a") / "a"
    assert_table(run(A, out), A)
    return out


def copy(folder, tmp_path, name="s"):
    shutil.copytree(folder, tmp_path / name, symlinks=True)
    return tmp_path / name


# -- every chunk records its design and its range ------------------------------------------------------
def test_every_chunk_records_the_design_digest_and_its_range(done_a):
    import pyarrow.parquet as pq

    for start in (0, 2, 4):
        record = json.loads(pq.read_schema(done_a / "chunks" / f"part-{start:09d}.parquet").metadata[runner.META])
        assert record["digest"] == A.digest() and (record["start"], record["stop"], record["rows"]) == (start, start + 2, 2)
    held = json.loads((done_a / "sweep.json").read_text())
    assert held["digest"] == A.digest() and held["chunk"] == 2 and held["instances"] == 6
    assert_table(pd.read_parquet(done_a / "results.parquet"), A)
    assert_table(pd.read_csv(done_a / "results.csv", keep_default_na=False), A)


# -- force into another sweep's folder ---------------------------------------------------------------
def test_force_into_another_sweeps_folder_never_reads_its_chunks(done_a, tmp_path):
    out = copy(done_a, tmp_path)
    (out / "notes.txt").write_text("mine")
    (out / "chunks" / "mine.parquet").write_text("mine too")
    table = run(B, out, force=True)  # B has 4 instances: A's chunks 0 and 2 have B's names, 4 is beyond
    assert_table(table, B)
    assert_table(pd.read_parquet(out / "results.parquet"), B)
    assert json.loads((out / "sweep.json").read_text())["digest"] == B.digest()
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["mine.parquet", "part-000000000.parquet",
                                                                  "part-000000002.parquet"]
    assert (out / "notes.txt").read_text() == "mine" and (out / "chunks" / "mine.parquet").read_text() == "mine too"
    assert_table(run(B, out, resume=True), B)  # and the new folder resumes as B


def _linked_chunk(out, tmp_path):  # chunk 0 a link to a file elsewhere: a forced run would write through it
    elsewhere = tmp_path / "elsewhere.parquet"
    (out / "chunks" / "part-000000000.parquet").rename(elsewhere)
    (out / "chunks" / "part-000000000.parquet").symlink_to(elsewhere)
    return "a symbolic link 'chunks/part-000000000.parquet'"


def _fifo_in_chunks(out, tmp_path):
    os.mkfifo(out / "chunks" / "part-000000006.parquet")
    return "a FIFO 'chunks/part-000000006.parquet'"


@pytest.mark.parametrize("spoil", [_linked_chunk, _fifo_in_chunks])
def test_force_refuses_a_link_or_fifo_among_the_chunks_before_any_work(done_a, tmp_path, monkeypatch, capsys, spoil):
    out = copy(done_a, tmp_path)
    why = spoil(out, tmp_path)
    before = {p: (os.lstat(p).st_mtime_ns, p.is_symlink()) for p in sorted(out.rglob("*"))}
    linked = {p: p.read_bytes() for p in tmp_path.glob("elsewhere*")}

    def no_work(*a, **k):
        raise AssertionError("work started")
    monkeypatch.setattr(runner, "run_chunk", no_work)
    monkeypatch.setattr(runner, "_client", no_work)
    with pytest.raises(F.FundamentalError, match="^out ") as e:
        run(B, out, force=True)
    assert why in str(e.value)
    assert main(["sweep", "precision-tasks", "--random", "n_s=0.6:3.4", "--samples", "4", "--seed", "9",
                 "--scheduler", "serial", "--chunk", "2", "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1
    after = {p: (os.lstat(p).st_mtime_ns, p.is_symlink()) for p in sorted(out.rglob("*"))}
    assert after == before and {p: p.read_bytes() for p in linked} == linked  # nothing written, nothing removed


def test_cli_force_into_another_sweeps_folder(done_a, tmp_path, capsys):
    out = copy(done_a, tmp_path)
    assert main(["sweep", "precision-tasks", "--random", "n_s=0.6:3.4", "--samples", "4", "--seed", "9",
                 "--scheduler", "serial", "--chunk", "2", "--out", str(out), "--force"]) == 0
    assert_table(pd.read_parquet(out / "results.parquet"), B)


# -- resume verifies every chunk -----------------------------------------------------------------------
def _foreign(out, tmp_path):  # chunk 2 of a sweep of another design (7 instances, chunks of 2)
    other = tmp_path / "other"
    run(Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=7, seed=4), other)
    shutil.copy(other / "chunks" / "part-000000002.parquet", out / "chunks" / "part-000000002.parquet")


def _truncated(out, tmp_path):
    p = out / "chunks" / "part-000000002.parquet"
    p.write_bytes(p.read_bytes()[:200])


def _text(out, tmp_path):
    (out / "chunks" / "part-000000002.parquet").write_text("not parquet")


def _other_range(out, tmp_path):  # this design's rows 2..4 (a chunk of 3) at chunk 2's name
    runner._write_chunk(out / "chunks" / "part-000000002.parquet", runner.run_chunk(
        A.problem, A.spec(), 2, 5, list(F.sweeps.problem(A.problem).metrics)), A, 2, 5)


def _forged_rows(out, tmp_path, change=None):  # chunk 2's record, but rows edited
    p = out / "chunks" / "part-000000002.parquet"
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pq.read_table(p)
    rows = t.to_pandas()
    change(rows)
    pq.write_table(pa.Table.from_pandas(rows, preserve_index=False).replace_schema_metadata(t.schema.metadata), p)


def _duplicated(out, tmp_path):
    _forged_rows(out, tmp_path, lambda rows: rows.__setitem__("index", [2, 2]))


def _other_values(out, tmp_path):
    _forged_rows(out, tmp_path, lambda rows: rows.__setitem__("n_s", rows["n_s"] + 0.1))


def _edited_metric(out, tmp_path):  # a metric value edited, the record and the design's values kept
    metric = next(iter(F.sweeps.problem(A.problem).metrics))
    _forged_rows(out, tmp_path, lambda rows: rows.__setitem__(metric, rows[metric] + 1.0))


def _edited_status(out, tmp_path):
    _forged_rows(out, tmp_path, lambda rows: rows.__setitem__("status", ["error", "ok"]))


def _no_contents_digest(out, tmp_path):  # a chunk whose record predates the digest of its contents
    import pyarrow.parquet as pq

    p = out / "chunks" / "part-000000002.parquet"
    t = pq.read_table(p)
    record = json.loads(t.schema.metadata[runner.META])
    del record["sha256"]
    pq.write_table(t.replace_schema_metadata({**t.schema.metadata, runner.META: json.dumps(record).encode()}), p)


def _folder(out, tmp_path):
    p = out / "chunks" / "part-000000002.parquet"
    p.unlink()
    p.mkdir()


@pytest.mark.parametrize("spoil, why", [
    (_foreign, "belongs to another design"),
    (_truncated, "not a chunk a sweep wrote"),
    (_text, "not a chunk a sweep wrote"),
    (_other_range, "holds instances 2 to 5, not 2 to 4"),
    (_duplicated, "whose index is not 2 to 3"),
    (_other_values, "n_s values are not the design's"),
    (_edited_metric, "its contents changed since it was written"),
    (_edited_status, "its contents changed since it was written"),
    (_no_contents_digest, "records no SHA-256 of its contents"),
    (_folder, "is a folder"),
])
def test_resume_refuses_a_foreign_or_damaged_chunk_by_name(done_a, tmp_path, spoil, why):
    out = copy(done_a, tmp_path)
    (out / "chunks" / "part-000000004.parquet").unlink()  # as if stopped before the last chunk
    spoil(out, tmp_path)
    before = tree(out)
    with pytest.raises(F.ParameterError, match="resume") as e:
        run(A, out, resume=True)
    assert "chunks/part-000000002.parquet" in str(e.value) and why in str(e.value)
    assert tree(out) == before  # refused before any work: nothing written, nothing removed


def test_cli_resume_with_a_foreign_chunk_exits_2_naming_it(done_a, tmp_path, capsys):
    out = copy(done_a, tmp_path)
    _foreign(out, tmp_path)
    assert main(["sweep", "precision-tasks", "--random", "n_s=0.6:3.4", "--samples", "6", "--seed", "3",
                 "--scheduler", "serial", "--chunk", "2", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "part-000000002.parquet" in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def _no_record(out):
    (out / "sweep.json").unlink()


def _corrupt_record(out):
    (out / "sweep.json").write_text("{not json")


def _list_record(out):
    (out / "sweep.json").write_text("[1, 2]")


def _binary_record(out):
    (out / "sweep.json").write_bytes(b"\xff\xfe\x00")


@pytest.mark.parametrize("spoil, argv, message", [
    (_no_record, [], "no sweep.json"),
    (_corrupt_record, [], "sweep.json is not a sweep record"),
    (_list_record, [], "sweep.json is not a sweep record"),
    (_binary_record, [], "sweep.json is not a sweep record"),
    (None, ["--chunk", "3"], "chunk 3: the sweep"),
    (None, ["--metrics", "dim_internal"], "metrics ['dim_internal']"),
    (None, ["--seed", "4"], "another sweep"),
])
def test_cli_resume_edge_cases_exit_2_in_one_line(done_a, tmp_path, capsys, spoil, argv, message):
    out = copy(done_a, tmp_path)
    if spoil is not None:
        spoil(out)
    before = tree(out)
    base = {"--seed": "3", "--chunk": "2"}
    base.update(dict(zip(argv[::2], argv[1::2], strict=True)))
    flags = [x for k, v in base.items() for x in (k, v)]
    assert main(["sweep", "precision-tasks", "--random", "n_s=0.6:3.4", "--samples", "6", "--scheduler", "serial",
                 "--out", str(out), "--resume", *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert tree(out) == before


def test_cli_out_that_is_a_file_exits_2(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("x")
    for extra in ([], ["--resume"], ["--force"]):
        assert main(["sweep", "talos-push", "--scheduler", "serial", "--out", str(f), *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: out") and ("not a folder" in err or "give a folder" in err), err
        assert f.read_text() == "x"


# -- an interrupted run ----------------------------------------------------------------------------------
def test_an_interrupted_run_leaves_a_resumable_folder_and_no_results(done_a, tmp_path, monkeypatch):
    out = copy(done_a, tmp_path)  # a finished sweep: its results exist until a new run starts
    real, calls = runner.run_chunk, []

    def dies_at_the_third_chunk(*args):
        calls.append(args[2])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)
    monkeypatch.setattr(runner, "run_chunk", dies_at_the_third_chunk)
    with pytest.raises(KeyboardInterrupt):
        run(A, out, force=True)
    assert not any((out / name).exists() for name in runner.RESULTS)  # no results claim rows that are not there
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["part-000000000.parquet", "part-000000002.parquet"]
    monkeypatch.setattr(runner, "run_chunk", real)
    assert_table(run(A, out, resume=True), A)
    assert_table(pd.read_parquet(out / "results.parquet"), A)


def test_rows_that_are_not_the_chunks_instances_are_never_written(tmp_path, monkeypatch):
    real = runner.run_chunk

    def repeats_a_row(*args):
        t = real(*args)
        return pd.concat([t, t.iloc[:1]], ignore_index=True) if args[2] == 2 else t
    monkeypatch.setattr(runner, "run_chunk", repeats_a_row)
    out = tmp_path / "s"
    with pytest.raises(F.FundamentalError, match="chunk 2 to 3: the task returned 3 rows"):
        run(A, out)
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["part-000000000.parquet"]
    assert not (out / "results.parquet").exists()
    with pytest.raises(F.FundamentalError, match="chunk 2 to 3"):
        run(A)


def test_the_table_is_checked_to_hold_every_instance_once():
    t = pd.DataFrame({"index": [0, 1, 1, 3]})
    with pytest.raises(F.FundamentalError, match=r"4 rows for 4 instances \(1 repeated, 1 missing\)"):
        runner._complete(t, 4)
    with pytest.raises(F.FundamentalError, match=r"3 rows for 4 instances \(0 repeated, 1 missing\)"):
        runner._complete(pd.DataFrame({"index": [2, 0, 1]}), 4)
    assert list(runner._complete(pd.DataFrame({"index": [2, 0, 1]}), 3)["index"]) == [0, 1, 2]


# -- sizes and bounds, before anything is allocated or written ----------------------------------------------
def test_a_huge_design_costs_nothing_until_run_and_is_refused_naming_max_instances(tmp_path):
    axes = {"mu": linspace("mu", 0.1, 0.9, 1000), "crouch": linspace("crouch", 0.5, 1.5, 1000),
            "contacts": ("feet", "soles")}
    d = Design("talos-push", grid=axes)
    assert d.size == 2 * 10**6
    small = Design("talos-push", grid={"mu": axes["mu"][:3], "crouch": axes["crouch"][-2:], "contacts": ("feet", "soles")})
    listed = [(x["mu"], x["crouch"], x["contacts"]) for x in small.instances()]
    assert listed == list(itertools.product(axes["mu"][:3], axes["crouch"][-2:], ("feet", "soles")))
    last = d.instances(d.size - 1)[0]  # instance k from k alone, not from a list of every point
    assert (last["index"], last["mu"], last["crouch"], last["contacts"]) == (2 * 10**6 - 1, 0.9, 1.5, "soles")
    out = tmp_path / "s"
    with pytest.raises(F.ParameterError, match=r"^max_instances: the design holds 2000000 instances "
                                               r"\(1000 x 1000 x 2\), more than the limit of 1000000"):
        sweep(d, out, scheduler="serial", progress=False)
    assert not out.exists()
    with pytest.raises(F.ParameterError, match="^max_instances: .* more than the limit of 5"):
        sweep(A, out, scheduler="serial", progress=False, max_instances=5)
    assert not out.exists()
    assert_table(run(A, out, max_instances=6), A)


def test_a_table_beyond_the_machines_memory_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "_physical_memory", lambda: 2**18)
    d = Design("talos-push", grid={"mu": linspace("mu", 0.1, 0.9, 1000)})
    assert runner.table_bytes(d, ["push", "tipping"]) > 2**18
    with pytest.raises(F.ParameterError, match="^max_instances: the table of 1000 instances would take"):
        sweep(d, tmp_path / "s", scheduler="serial", progress=False)
    assert not (tmp_path / "s").exists()


def test_cli_a_billion_value_axis_and_a_huge_grid_exit_2_writing_nothing(tmp_path, capsys):
    out = tmp_path / "s"
    for argv, message in ((["--grid", "mu=0.1:0.9:1000000000"], "--grid mu: the number of values"),
                          (["--grid", "mu=0.1:0.9:1000", "--grid", "crouch=0.5:1.5:1000", "--grid",
                            "contacts=feet,soles"], "max_instances: the design holds 2000000")):
        assert main(["sweep", "talos-push", *argv, "--scheduler", "serial", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1
        assert not out.exists()


TINY = Design("talos-push", grid={"mu": (0.3, 0.6)})


@pytest.mark.parametrize("kw, name", [
    ({"workers": 99999999999, "scheduler": "local"}, "workers"),
    ({"workers": runner.max_workers() + 1, "scheduler": "local"}, "workers"),
    ({"workers": 0, "scheduler": "local"}, "workers"),
    ({"workers": 2.0, "scheduler": "local"}, "workers"),
    ({"workers": True, "scheduler": "local"}, "workers"),
    ({"workers": 2, "scheduler": "serial"}, "workers"),
    ({"chunk": runner.MAX_CHUNK + 1}, "chunk"),
    ({"chunk": 2.0}, "chunk"),
    ({"scheduler": "nowhere"}, "scheduler"),
    ({"scheduler": 3}, "scheduler"),
    ({"max_instances": 0}, "max_instances"),
    ({"max_instances": 10**10}, "max_instances"),
    ({"max_instances": 1.5e6}, "max_instances"),
    ({"resume": 1}, "resume"),
    ({"force": "yes"}, "force"),
    ({"resume": True, "force": True}, "force"),
    ({"progress": None}, "progress"),
    ({"evaluator": "/nonexistent/folder"}, "evaluator"),
    ({"evaluator": "GENERATED"}, "evaluator"),  # talos-push runs in Python: it would be ignored
    ({"metrics": ["volume"]}, "metrics"),
    ({"metrics": "push"}, "metrics"),  # not read letter by letter
    ({"metrics": ["push", "push"]}, "metrics"),
])
def test_sweep_bounds_are_refused_naming_the_parameter_before_any_work(tmp_path, monkeypatch, kw, name):
    def no_work(*a, **k):
        raise AssertionError("work started")
    monkeypatch.setattr(runner, "_client", no_work)  # no cluster is started
    monkeypatch.setattr(runner, "run_chunk", no_work)
    out = tmp_path / "s"
    if kw.get("evaluator") == "GENERATED":  # a folder that looks generated
        (tmp_path / "ev").mkdir()
        (tmp_path / "ev" / ".fundamental-codegen.json").write_text("{}")
        kw = {"evaluator": tmp_path / "ev"}
    with pytest.raises(F.FundamentalError) as e:
        sweep(TINY, out, **{"scheduler": "serial", "progress": False, **kw})
    assert str(e.value).startswith(name), str(e.value)
    assert not out.exists()


def test_resume_or_force_without_an_output_folder_is_refused():
    for kw in ({"resume": True}, {"force": True}):
        with pytest.raises(F.ParameterError, match=f"^{next(iter(kw))}: applies to an output folder"):
            sweep(TINY, scheduler="serial", progress=False, **kw)
    with pytest.raises(F.ParameterError, match="^design: expected"):
        sweep({"problem": "talos-push"}, scheduler="serial")


@pytest.mark.parametrize("make, name", [
    (lambda: Design(["talos-push"]), "problem"),
    (lambda: Design("talos-push", seed=-1), "seed"),
    (lambda: Design("talos-push", seed=2**32), "seed"),
    (lambda: Design("talos-push", seed=1.0), "seed"),
    (lambda: Design("talos-push", random={"mu": (0.1, 0.9)}, samples=10**10), "samples"),
    (lambda: Design("talos-push", random={"mu": (0.1, 0.9)}, samples=True), "samples"),
    (lambda: Design("talos-push", samples=3), "samples"),  # no random axis: it would be ignored
    (lambda: Design("talos-push", grid={"mu": [0.5] * (10**6 + 1)}), "grid parameter 'mu'"),
    (lambda: Design("talos-push", grid={"mu": 0.5}), "grid parameter 'mu'"),
    (lambda: Design("talos-push", grid=[("mu", (0.5,))]), "grid"),
    (lambda: Design("talos-push", grid={"mu": (True,)}), "grid parameter mu"),
    (lambda: Design("talos-push", grid={"mu": (1 + 2j,)}), "grid parameter mu"),
    (lambda: Design("talos-push", grid={"mu": (10**400,)}), "grid parameter mu"),
    (lambda: Design("talos-push", grid={"mu": ("1e400",)}), "grid parameter mu"),
    (lambda: Design("talos-push", grid={"mu": ("0.5",)}), "grid parameter mu"),  # text is not converted
    (lambda: Design("talos-push", grid={"mu": (0.5, float("nan"))}), "grid parameter mu"),
    (lambda: Design("talos-push", random={"mu": ("0.1", "0.9")}), "random parameter mu"),
    (lambda: Design("talos-push", fixed={"mu": "0.5"}), "fixed parameter mu"),
    (lambda: Design("talos-push", fixed={"crouch": False}), "fixed parameter crouch"),
    (lambda: linspace("mu", "0.1", 0.9, 3), "mu start"),
    (lambda: TINY.point(-1), "k"),  # would wrap around to the last instance
    (lambda: TINY.point(2), "k"),  # would wrap around to the first
    (lambda: TINY.point(1.0), "k"),
    (lambda: TINY.point(True), "k"),
    (lambda: TINY.point("1"), "k"),
    (lambda: Design("talos-push", random={"mu": (0.1, float("inf"))}), "random parameter mu"),
    (lambda: Design("talos-push", fixed={"contacts": 3}), "fixed parameter contacts"),
    (lambda: Design("allegro-compliance", random={"flexion": (-1e308, 1e308)}),
     "random parameter flexion: expected a number in [-1e+100, 1e+100]"),  # the cap, before the range's width
    (lambda: Design("talos-push", random={"mu": (-1e308, 1e308)}), "random parameter mu: -1e"),  # its range
    (lambda: linspace("mu", -1e308, 1e308, 3), "mu: the range"),
    (lambda: linspace("mu", 0.1, 0.9, 10**9), "mu: the number of values"),
    (lambda: linspace("mu", 0.1, 0.9, 2.0), "mu: the number of values"),
    (lambda: TINY.instances(0, 3), "stop"),
    (lambda: TINY.instances(-1), "start"),
])
def test_design_bounds_are_refused_naming_the_parameter(make, name):
    with pytest.raises(F.ParameterError) as e:
        make()
    assert str(e.value).startswith(name), str(e.value)


def test_point_k_is_the_kth_element_of_the_product_of_the_axes():
    axes = {"mu": (0.2, 0.5, 0.8), "crouch": (0.9, 1.1), "contacts": ("feet", "soles")}
    d = Design("talos-push", grid=axes)
    expected = list(itertools.product(*axes.values()))
    assert [tuple(d.point(k).values()) for k in range(d.size)] == expected
    with pytest.raises(F.ParameterError, match=r"^k: expected an integer from 0 to 11, got 12"):
        d.point(12)


def test_cli_reads_its_numbers_from_the_text_and_the_design_holds_floats(tmp_path):
    out = tmp_path / "s"
    assert main(["sweep", "talos-push", "--grid", "mu=0.3,6e-1", "--set", "crouch=1", "--set", "contacts=feet",
                 "--scheduler", "serial", "--out", str(out)]) == 0
    held = json.loads((out / "sweep.json").read_text())["design"]
    assert held["grid"] == {"mu": [0.3, 0.6]} and held["fixed"] == {"crouch": 1.0, "contacts": "feet"}


def test_the_memory_estimate_grows_with_the_table():
    """table_bytes: 8 bytes a cell and the row's texts, held a few times: at least the cells' bytes."""
    small, large = (Design("talos-push", grid={"mu": linspace("mu", 0.1, 0.9, n)}) for n in (10, 1000))
    cells = 1000 * len(runner.columns(large, ["push", "tipping"])) * 8
    assert runner.table_bytes(large, ["push", "tipping"]) == 100 * runner.table_bytes(small, ["push", "tipping"])
    assert runner.table_bytes(large, ["push", "tipping"]) >= cells
    assert os.cpu_count() is None or runner.max_workers() == min(256, 4 * os.cpu_count())


def test_an_inaccurate_instance_keeps_its_metrics_and_says_so():
    """A row the generated C computed with its code 5 keeps the numbers, status 'inaccurate'."""
    from fundamental.sweeps.problems import _rows

    def one(k):
        if k == 1:
            return {"m": 2.5, "status": "inaccurate", "error": "estimate 3e-5 above 1e-6"}
        if k == 2:
            raise ValueError("bad")
        return {"m": float(k)}

    rows = _rows(range(3), ["m"], one)
    assert [r["status"] for r in rows] == ["ok", "inaccurate", "error"]
    assert rows[1]["m"] == 2.5 and "3e-5" in rows[1]["error"]
    assert rows[2]["m"] != rows[2]["m"]  # NaN
