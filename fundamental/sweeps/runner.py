"""Run a sweep: the design's instances in chunks, one Dask task per chunk, on a local cluster of
every core by default or on an existing Dask cluster (``scheduler="tcp://host:8786"``), or in
this process (``scheduler="serial"``).

Nothing is lost. Every chunk's rows are written, as soon as the chunk is done, to
``OUT/chunks/part-NNNNNN.parquet`` (atomically); ``resume=True`` skips the chunks already
there (the design must be the one ``OUT/sweep.json`` records). An instance that fails is a row
with its status and error. A worker that dies mid-task loses nothing: Dask runs its tasks
again elsewhere. The table is the same whatever the scheduler and the number of workers: the
instances and their seeds come from the design alone, and rows are sorted by instance.

Outputs: ``results.parquet`` and ``results.csv`` (one row per instance: index, every parameter,
every metric, status, error) and ``figure.png`` (the main metric: a heat map over two grid
axes, a curve over one, else a histogram).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .. import files
from ..core.params import check_count
from ..errors import ParameterError
from .design import Design
from .problems import check_metrics, problem

CHUNK = 32  # instances per task: enough to amortize a task's dispatch, few enough to spread


def run_chunk(problem_name: str, design_spec: dict, start: int, stop: int, metrics: list, evaluator_dir=None,
              simd: bool = False):
    """Rows of instances ``start`` .. ``stop`` of the design (what a worker runs)."""
    import pandas as pd

    design = Design(**design_spec)
    instances = design.instances(start, stop)
    evaluator = None
    if evaluator_dir is not None:
        evaluator = _evaluator(str(evaluator_dir))
        evaluator = _Lanes(evaluator) if simd else evaluator
    rows = problem(problem_name).evaluate(instances, metrics, evaluator)
    table = pd.DataFrame([{**{k: v for k, v in inst.items() if k != "seed"}, **row}
                          for inst, row in zip(instances, rows, strict=True)])
    return table


_EVALUATORS = {}


def _evaluator(path: str):
    """A generated evaluator, loaded once per process (compiled once per folder)."""
    if path not in _EVALUATORS:
        import codegen

        _EVALUATORS[path] = codegen.load(path)
    return _EVALUATORS[path]


class _Lanes:
    """An evaluator whose batch runs across SIMD lanes (the same bits, ``codegen.lanes``)."""

    def __init__(self, ev):
        self.ev, self.inputs = ev, ev.inputs

    def batch(self, stacks):
        return self.ev.batch(stacks, simd=True)


def _out_dir(out, design: Design, resume: bool, force: bool, chunk: int) -> Path | None:
    if out is None:
        return None
    out = Path(out)
    if out.is_symlink():
        raise ParameterError(f"--out {out}: is a symbolic link; give the real folder")
    record = out / "sweep.json"
    if resume:
        if not record.exists():
            raise ParameterError(f"--resume: {out} holds no sweep (no sweep.json) to resume")
        held = json.loads(record.read_text())
        if held.get("digest") != design.digest():
            raise ParameterError(f"--resume: {out} holds another sweep (its design differs); use a new --out")
        if held.get("chunk") != chunk:  # its chunks are files by first instance: another size would overlap them
            raise ParameterError(f"--resume: the sweep in {out} ran in chunks of {held.get('chunk')}; "
                                 f"resume it with --chunk {held.get('chunk')}")
    elif out.exists() and any(out.iterdir()) and not force:
        raise ParameterError(f"--out {out}: the folder is not empty; choose a new one, pass --resume or --force")
    files.folder(out / "chunks")  # a resumed folder's chunks may not lead elsewhere
    if not resume:
        files.write(record, json.dumps({"design": design.spec(), "digest": design.digest(), "chunk": chunk},
                                       indent=2))
    return out


def _chunks(size: int, chunk: int) -> list:
    return [(s, min(s + chunk, size)) for s in range(0, size, chunk)]


def _part(out: Path, start: int) -> Path:
    return out / "chunks" / f"part-{start:09d}.parquet"


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="instance", file=sys.stderr, desc="sweep")


def sweep(design: Design, out=None, metrics=None, scheduler: str = "local", workers: int | None = None,
          chunk: int = CHUNK, resume: bool = False, force: bool = False, progress: bool = True,
          evaluator=None, simd: bool = False):
    """Run ``design``; return the table (a pandas DataFrame, one row per instance, by index).

    Args:
        design: the ``Design``.
        out: a folder for the chunks, ``results.parquet``, ``results.csv``, ``figure.png`` and
            ``sweep.json`` (None: nothing written).
        metrics: the metrics to compute (default every metric of the problem).
        scheduler: ``local`` (a ``distributed.LocalCluster`` of ``workers`` processes, default
            one per core), ``serial`` (this process), or the address of a running Dask scheduler.
        workers: processes of the local cluster.
        chunk: instances per task.
        resume: skip the chunks ``out`` holds already (the same design).
        force: write into a non-empty ``out`` that holds no sweep to resume.
        progress: a progress bar on standard error.
        evaluator: a folder generated by ``codegen`` for the problem's model: its C batch
            evaluates each task's instances (problems that can use one).
        simd: that batch across SIMD lanes (built once per folder and host; the same table).

    Raises:
        ParameterError: a bad metric, chunk, worker count, scheduler or output folder (before any work).
    """
    import pandas as pd

    prob = problem(design.problem)
    metrics = check_metrics(prob, metrics)
    check_count(chunk, "chunk", types=int)
    if workers is not None:
        check_count(workers, "workers", types=int)
    if evaluator is not None and not (Path(evaluator) / ".fundamental-codegen.json").is_file():
        raise ParameterError(f"evaluator {evaluator}: not a folder written by fundamental codegen")
    if simd and evaluator is None:
        raise ParameterError("simd: runs the generated evaluator's batch across SIMD lanes; give an evaluator")
    target = _out_dir(out, design, resume, force, chunk)
    todo = [(s, e) for s, e in _chunks(design.size, chunk) if target is None or not _part(target, s).exists()]
    bar = _progress(design.size, progress)
    if bar is not None:
        bar.update(design.size - sum(e - s for s, e in todo))
    done = {}

    def finish(start, stop, table):
        done[start] = table
        if target is not None:
            files.write(_part(target, start), lambda tmp: table.to_parquet(tmp, index=False), "a chunk of rows")
        if bar is not None:
            bar.update(stop - start)
    args = (design.problem, design.spec())
    ev = None if evaluator is None else str(Path(evaluator).resolve())
    if scheduler == "serial":
        for s, e in todo:
            finish(s, e, run_chunk(*args, s, e, metrics, ev, simd))
    else:
        _on_dask(scheduler, workers, todo, args, metrics, (ev, simd), finish)
    if bar is not None:
        bar.close()
    # with an output folder every chunk is read back as written: a resumed sweep's table is then
    # the one a sweep run in one go gives, to the dtype
    parts = [pd.read_parquet(_part(target, s)) for s, _ in _chunks(design.size, chunk)] if target is not None \
        else [done[s] for s, _ in _chunks(design.size, chunk)]
    table = pd.concat(parts, ignore_index=True).sort_values("index", kind="stable").reset_index(drop=True)
    if target is not None:
        files.write(target / "results.parquet", lambda tmp: table.to_parquet(tmp, index=False), "the results")
        files.write(target / "results.csv", table.to_csv(index=False), "the results")
        from .. import figures

        figures.sweep(table, design, prob.main if prob.main in metrics else metrics[0], target / "figure.png")
    return table


def _on_dask(scheduler, workers, todo, args, metrics, ev, finish):
    """The chunks as Dask tasks; each finished chunk handed to ``finish`` as it completes
    (``ev``: the evaluator folder or None, and whether its batch runs on SIMD lanes)."""
    from distributed import Client, LocalCluster, as_completed

    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client, cluster = Client(scheduler, timeout="10s"), None
        except (OSError, ValueError, TimeoutError) as e:
            raise ParameterError(f"--scheduler {scheduler}: no Dask scheduler there ({e})") from None
    try:
        futures = {client.submit(run_chunk, *args, s, e, metrics, *ev, pure=False, retries=2): (s, e)
                   for s, e in todo}
        for fut in as_completed(futures):
            s, e = futures[fut]
            finish(s, e, fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


__all__ = ["sweep", "run_chunk", "CHUNK"]
