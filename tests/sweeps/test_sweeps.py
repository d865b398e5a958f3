"""Sweeps on Dask: the design is deterministic; a real LocalCluster of two workers gives the
table a serial run gives; a stopped sweep resumes to the same table; a worker killed mid-sweep
loses nothing; a failing instance is a row; bad specifications are refused by name."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fundamental as F
from fundamental.cli import main
from fundamental.sweeps import Design, linspace, sweep
from fundamental.sweeps.design import Design as _Design

TASKS = Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=24, seed=3)


def test_instances_depend_on_the_design_alone():
    a, b = TASKS.instances(), TASKS.instances(5, 9)
    assert [x["index"] for x in a] == list(range(24)) and a[5:9] == b
    d = Design("talos-push", grid={"crouch": (0.8, 1.0), "mu": (0.2, 0.5, 0.8)}, random={}, seed=1)
    assert d.size == 6 and [(x["crouch"], x["mu"]) for x in d.instances()] == [
        (0.8, 0.2), (0.8, 0.5), (0.8, 0.8), (1.0, 0.2), (1.0, 0.5), (1.0, 0.8)]


def test_a_precision_task_row_matches_the_task_analysis():
    """Instance 0's synergy matrix, drawn from its seed, gives the dimensions all_named_tasks gives."""
    row = sweep(TASKS, scheduler="serial", progress=False, chunk=4).iloc[0]
    inst = TASKS.instances(0, 1)[0]
    S = np.random.default_rng(inst["seed"]).standard_normal((4, int(round(inst["n_s"]))))
    g = F.examples.load("precision-grasp", synergies=S)
    tasks = F.tasks.all_named_tasks(g.system(), g.parameters())
    for name, t in tasks.items():
        assert row[f"dim_{name}"] == t.dimension, name


def test_a_local_cluster_of_two_workers_gives_the_serial_table(tmp_path):
    serial = sweep(TASKS, scheduler="serial", progress=False, chunk=5)
    dask = sweep(TASKS, tmp_path / "s", scheduler="local", workers=2, progress=False, chunk=5)
    pd.testing.assert_frame_equal(serial, dask)
    pd.testing.assert_frame_equal(serial, pd.read_parquet(tmp_path / "s" / "results.parquet"))
    assert (serial["status"] == "ok").all() and len(serial) == 24


def test_a_stopped_sweep_resumes_to_the_same_table(tmp_path):
    out = tmp_path / "s"
    full = sweep(TASKS, out, scheduler="serial", progress=False, chunk=5)
    parts = sorted((out / "chunks").glob("part-*.parquet"))
    assert len(parts) == 5
    for p in parts[1:3]:  # as if stopped before these chunks were written
        p.unlink()
    (out / "results.parquet").unlink()
    resumed = sweep(TASKS, out, scheduler="serial", progress=False, chunk=5, resume=True)
    pd.testing.assert_frame_equal(full, resumed)
    assert pd.read_csv(out / "results.csv").shape[0] == 24 and (out / "figure.png").stat().st_size > 0
    other = Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=24, seed=4)
    with pytest.raises(F.ParameterError, match="another sweep"):
        sweep(other, out, scheduler="serial", progress=False, resume=True)
    with pytest.raises(F.ParameterError, match="resume it with chunk=5"):  # other chunks would overlap its files
        sweep(TASKS, out, scheduler="serial", progress=False, chunk=4, resume=True)
    with pytest.raises(F.FundamentalError, match="not empty"):
        sweep(TASKS, out, scheduler="serial", progress=False)
    (out / "results.parquet").unlink()  # a chunks folder that leads elsewhere: refused, nothing written there
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for p in sorted((out / "chunks").iterdir()):
        p.rename(elsewhere / p.name)
    (out / "chunks").rmdir()
    (out / "chunks").symlink_to(elsewhere)
    before = sorted(elsewhere.iterdir())
    with pytest.raises(F.FundamentalError, match="symbolic link"):
        sweep(TASKS, out, scheduler="serial", progress=False, chunk=5, resume=True)
    assert sorted(elsewhere.iterdir()) == before


def test_a_worker_killed_mid_sweep_loses_nothing():
    from distributed import Client, LocalCluster

    design = Design("talos-push", grid={"mu": linspace("mu", 0.2, 0.9, 12)})
    serial = sweep(design, scheduler="serial", progress=False, chunk=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        pids = list(client.run(os.getpid).values())

        def kill():
            time.sleep(4.0)  # the workers are busy with the first chunks
            os.kill(pids[0], signal.SIGKILL)
        killer = threading.Thread(target=kill)
        killer.start()
        table = sweep(design, scheduler=cluster.scheduler_address, progress=False, chunk=1)
        killer.join()
    pd.testing.assert_frame_equal(serial, table)


def test_a_failing_instance_is_a_row_and_the_sweep_goes_on(monkeypatch):
    """An instance that fails where it runs (the design's ranges pass it) is an error row."""
    from fundamental.sweeps import problems

    real = problems._talos

    def talos(crouch):
        if crouch == 0.8:
            raise F.ModelError("crouch 0.8: no posture (a failure met in the instance)")
        return real(crouch)

    monkeypatch.setattr(problems, "_talos", talos)
    t = sweep(Design("talos-push", grid={"crouch": (0.8, 1.0)}), scheduler="serial", progress=False)
    assert list(t["status"]) == ["error", "ok"] and "crouch 0.8" in t["error"][0] and np.isnan(t["push"][0])


def test_a_push_at_a_friction_of_1e_9_is_an_inaccurate_row_that_keeps_it():
    """6-D soles at mu = 1e-9: the row keeps the push (mu m g / 2, within the estimate it
    states) and says inaccurate; at mu = 0.3 the row is ok."""
    from fundamental.robots.humanoid import Humanoid
    from fundamental.studies.locomanipulation import G0

    d = Design("talos-push", grid={"mu": (1e-9, 0.3)}, fixed={"contacts": "soles"})
    with pytest.warns(F.AccuracyWarning):
        t = sweep(d, scheduler="serial", progress=False)
    assert list(t["status"]) == ["inaccurate", "ok"] and "push estimated accurate to" in t["error"][0]
    accuracy = float(t["error"][0].split("accurate to ")[1].split(" N")[0])
    closed = 1e-9 * Humanoid("talos").mass * G0 / 2
    assert abs(t["push"][0] - closed) <= max(accuracy, 1e-4 * closed)


def test_a_contact_set_axis_gives_the_push_of_that_contact_set():
    d = Design("talos-push", grid={"contacts": ("feet", "soles+torso")}, fixed={"mu": 0.3})
    t = sweep(d, scheduler="serial", progress=False)
    from fundamental.robots.humanoid import Humanoid
    from fundamental.studies.locomanipulation import push

    feet, = push(Humanoid("talos"), mus=(0.3,), sets=("rigid",))
    braced, = push(Humanoid("talos"), mus=(0.3,), sets=("rigid",), feet="surface", extra=("torso",))
    assert list(t["contacts"]) == ["feet", "soles+torso"] and (t["status"] == "ok").all()
    assert np.allclose(t["push"], [feet.force, braced.force], rtol=1e-9) and braced.force > feet.force


@pytest.mark.parametrize("make, message", [
    (lambda: _Design("nope"), "unknown sweep problem"),
    (lambda: _Design("talos-push", grid={"height": (1.0,)}), "'height' is not a parameter"),
    (lambda: _Design("talos-push", grid={"mu": ()}), "empty range"),
    (lambda: _Design("talos-push", random={"mu": (0.5, 0.5)}), "empty range"),
    (lambda: _Design("talos-push", grid={"mu": (float("nan"),)}), "not a finite number"),
    (lambda: _Design("talos-push", random={"mu": (0.1, 0.2)}, samples=0), "samples"),
    (lambda: _Design("talos-push", grid={"mu": (0.5,)}, fixed={"mu": 0.2}), "both grid and fixed"),
    (lambda: _Design("talos-push", grid={"contacts": ("feet", "wings")}), "'wings' is not one of"),
    (lambda: _Design("talos-push", random={"contacts": (0, 1)}), "sweep it as a grid"),
    (lambda: _Design("talos-push", fixed={"mu": "feet"}), "expected a number"),
    # outside a parameter's documented range: refused before any instance (each would be an error row)
    (lambda: _Design("talos-push", fixed={"mu": 0.0}), r"fixed parameter mu: 0 is outside its range \(a value above 0\)"),
    (lambda: _Design("talos-push", grid={"crouch": (0.2, 1.0)}), r"crouch: 0.2 is outside its range \(a value at least 0.3 and at most 1.6\)"),
    (lambda: _Design("talos-push", random={"mu": (-0.1, 0.5)}), "random parameter mu: -0.1 is outside its range"),
    (lambda: _Design("precision-tasks", fixed={"n_s": 9}), "n_s: 9 is outside its range"),
    (lambda: _Design("allegro-compliance", grid={"k_c": (100.0, -1.0)}), "k_c: -1 is outside its range"),
    # past the 1e100 cap (no range documented) or a subnormal stiffness: refused up front, not error rows
    (lambda: _Design("allegro-compliance", fixed={"squeeze": 1e200}), r"fixed parameter squeeze: .*\[-1e\+100, 1e\+100\]"),
    (lambda: _Design("allegro-compliance", grid={"flexion": (0.5, 1e150)}), r"grid parameter flexion: .*got 1e\+150"),
    (lambda: _Design("allegro-compliance", random={"squeeze": (-1e200, 1e200)}), "random parameter squeeze: "),
    (lambda: _Design("talos-push", fixed={"mu": 1e200}), "fixed parameter mu: .*1e\\+100"),
    (lambda: _Design("allegro-compliance", fixed={"k_q": 1e-320}), "fixed parameter k_q: .* reciprocal overflows"),
    (lambda: sweep(TASKS, metrics=["volume"], scheduler="serial"), "'volume'"),
    (lambda: sweep(TASKS, scheduler="serial", chunk=0), "chunk"),
    (lambda: sweep(TASKS, scheduler="serial", simd=True), "give an evaluator"),
])
def test_bad_specifications_are_refused_by_name(make, message):
    with pytest.raises(F.ParameterError, match=message):
        make()


@pytest.mark.parametrize("argv, message", [
    (["--grid", "mu=0.2:0.8"], "START:STOP:NUM"),
    (["--grid", "mu=0.2:0.8:x"], "not an integer"),
    (["--grid", "foo=1,2"], "'foo' is not a parameter"),
    (["--random", "mu=nan:1"], "not a finite number"),
    (["--grid", "mu=0.5:0.5:3"], "empty range"),
    (["--metrics", "volume"], "'volume'"),
    (["--grid", "contacts=feet,hands"], "'hands' is not one of"),
    (["--scheduler", "tcp://127.0.0.1:9"], "no Dask scheduler"),
    (["--grid", "mu=0.3,,0.6"], "--grid mu '0.3,,0.6': an empty item"),  # dropped before
    (["--grid", "mu=0.3,0.6,"], "--grid mu '0.3,0.6,': an empty item"),
    (["--grid", "mu=0.2:0.8:\u00b3"], "not an integer"),  # '³'.isdigit() is True, int('³') fails
    (["--grid", "mu=0.2:0.8:\u0663"], "not an integer"),  # int('٣') is 3: not ASCII digits
    (["--grid", "mu=\u0660.\u0663,0.6"], "expected a number"),  # float('٠.٣') is 0.3
    (["--scheduler", "127.0.0.1:\u0669"], "scheduler address"),
])
def test_cli_bad_sweeps_exit_2_naming_the_field(argv, message, capsys, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", "talos-push", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()  # refused before anything is written (a scheduler is reached first)


@pytest.mark.parametrize("argv, message", [
    (["--set", "squeeze=1e200"], "fixed parameter squeeze"),
    (["--set", "k_c=1e200"], "fixed parameter k_c"),
    (["--grid", "flexion=0.5,1e150"], "grid parameter flexion"),
    (["--random", "squeeze=-1e200:1e200"], "random parameter squeeze"),
    (["--grid", "k_c=1e-300:1e300:3"], "grid parameter k_c"),
    (["--set", "k_q=1e-320"], "fixed parameter k_q"),
])
def test_cli_values_past_the_cap_exit_2_before_any_instance(argv, message, capsys, tmp_path):
    """These exited 0 with error rows ("1 failed"): every instance was refused on its own."""
    out = tmp_path / "out"
    assert main(["sweep", "allegro-compliance", *argv, "--scheduler", "serial", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_cli_writes_the_table_and_the_figure(tmp_path, capsys):
    out = tmp_path / "push"
    assert main(["sweep", "talos-push", "--grid", "crouch=0.8:1.2:2", "--grid", "mu=0.3,0.6", "--scheduler", "serial",
                 "--out", str(out)]) == 0
    t = pd.read_parquet(out / "results.parquet")
    assert t.shape[0] == 4 and {"crouch", "mu", "push", "tipping", "status", "error"} <= set(t.columns)
    assert (out / "figure.png").exists() and (out / "results.csv").exists()


def test_allegro_compliance_through_the_generated_c_batch_equals_the_closed_forms(tmp_path):
    """The Allegro sweep with a generated evaluator (its C batch per task) gives the metrics the
    closed forms give, instance by instance."""
    ev_dir = tmp_path / "ev"
    assert main(["codegen", "grasp", "--levels", "elastic", "--sizes", "n_c=12,n_q=16", "--out", str(ev_dir)]) == 0
    d = Design("allegro-compliance", grid={"flexion": linspace("flexion", 0.3, 0.7, 3)}, fixed={"k_c": 500.0})
    python = sweep(d, scheduler="serial", progress=False)
    c = sweep(d, scheduler="serial", progress=False, evaluator=ev_dir)
    assert (python["status"] == "ok").all() and (c["status"] == "ok").all()
    for m in ("compliance_min_eig", "compliance_max_eig", "compliance_trace", "compliance_logdet", "rank_R_f"):
        assert np.allclose(python[m], c[m], rtol=1e-8), m
    assert len(set(np.round(python["compliance_max_eig"], 12))) == 3  # the flexion changes the compliance
    with pytest.warns(UserWarning, match="no SIMD lane core"):  # this one has kernel calls (MX): said, and scalar
        lanes = sweep(d, scheduler="serial", progress=False, evaluator=ev_dir, simd=True)
    pd.testing.assert_frame_equal(lanes, c, check_exact=True)


def _shown(stream: str) -> list:
    """The lines a terminal shows of ``stream``: a carriage return goes back to the line's start
    (a progress bar rewrites, then erases, its line)."""
    lines = []
    for line in stream.split("\n"):
        shown = ""
        for piece in line.split("\r"):
            shown = piece + shown[len(piece):]
        lines.append(shown.rstrip())
    return [line for line in lines if line]


def _local_cluster_starts() -> bool:
    from distributed import LocalCluster

    try:
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None):
            return True
    except Exception:  # noqa: BLE001 - whatever keeps a cluster from starting here
        return False


@pytest.mark.parametrize("whole_group", [False, True], ids=["kill-INT", "ctrl-C"])
def test_an_interrupted_local_sweep_says_one_line_and_exits_130(tmp_path, whole_group):
    """SIGINT to the command (kill -INT) or to its whole process group (Ctrl-C in a terminal,
    which reaches the workers too) while a local cluster computes: exit 130, and standard error
    shows the one line (no Dask log of the cancelled tasks, closed connections, killed workers)."""
    out = tmp_path / "s"
    root = Path(F.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    p = subprocess.Popen([sys.executable, "-m", "fundamental", "sweep", "precision-tasks", "--random", "n_s=0.6:3.4",
                          "--samples", "2000", "--scheduler", "local", "--workers", "2", "--chunk", "1",
                          "--out", str(out)], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)  # bytes: text mode would read a carriage return as a new line
    try:
        deadline = time.monotonic() + 120
        while p.poll() is None and time.monotonic() < deadline and not any((out / "chunks").glob("part-*.parquet")):
            time.sleep(0.2)
        if p.poll() is not None or not any((out / "chunks").glob("part-*.parquet")):
            p.kill()
            stdout, stderr = p.communicate(timeout=60)
            if not _local_cluster_starts():
                pytest.skip("Dask's local cluster cannot start here")
            raise AssertionError(f"the sweep computed no chunk on the local cluster: {stderr[-2000:].decode()}")
        if whole_group:
            os.killpg(p.pid, signal.SIGINT)
        else:
            p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
    stderr = stderr.decode()
    assert p.returncode == 130, stderr
    assert _shown(stderr) == ["error: interrupted; files are written whole or not at all"], stderr
    assert stdout == b"" and (out / "sweep.json").is_file() and not (out / "results.parquet").exists()
