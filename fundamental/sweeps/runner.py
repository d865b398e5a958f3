"""Run a sweep: the design's instances in chunks, one Dask task per chunk, on a local cluster of
every core by default or on an existing Dask cluster (``scheduler="tcp://host:8786"``), or in
this process (``scheduler="serial"``).

Nothing is lost and nothing is mixed in:

* every chunk's rows are written, as soon as the chunk is done, to
  ``OUT/chunks/part-NNNNNNNNN.parquet`` (atomically, by ``fundamental.files``), and the file's
  Parquet key-value metadata (key ``fundamental.sweep``) records the design's digest, the
  chunk's instance range ``[start, stop)``, its row count, its columns and the SHA-256 of its
  contents (every column's values);
* ``resume=True`` goes on with the sweep ``OUT/sweep.json`` records (the same design, chunk
  size and metrics): every chunk already there is verified (readable, this design's digest,
  its range, one row per instance, the index column equal to the range, the design's
  parameter values, and its contents, metrics and statuses included, unchanged since written:
  their SHA-256 the one recorded) and a chunk that fails is refused by name, before any work (remove it to
  have it computed again); nothing foreign is ever read as rows;
* ``force=True`` into a folder that holds a sweep starts afresh: the sweep's own files
  (``sweep.json``, the results, the figure, and the chunks whose metadata says a sweep wrote
  them) are removed first, other files are left alone and never read; a link, a device or a
  FIFO in the folder or in its ``chunks`` is refused before any work or any write;
* the results files are removed when a run starts and written only at its end, after the
  table is checked to hold every instance index exactly once: a folder whose run was
  interrupted holds ``sweep.json`` and finished chunks (it resumes), never results claiming
  rows that are not there.

An instance that fails is a row with its status and error. A worker that dies mid-task loses
nothing: Dask runs its tasks again elsewhere. The table is the same whatever the scheduler and
the number of workers: the instances and their seeds come from the design alone, and rows are
sorted by instance.

Bounds, all checked before anything is written or a cluster is started: at most
``max_instances`` instances (default ``MAX_INSTANCES``, 10^6; at most 10^9), and a table that
fits this machine's memory (estimated from the axes' lengths: ``table_bytes``); ``chunk`` at most
``MAX_CHUNK`` (10^5) instances per task; ``workers`` at most ``max_workers()`` (4 per core,
at most 256).

Outputs: ``results.parquet`` and ``results.csv`` (one row per instance: index, every parameter,
every metric, status, error) and ``figure.png`` (the main metric: a heat map over two grid
axes, a curve over one, else its distribution, a bar per value for an integer metric; the
axes in the problem's units).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
from pathlib import Path

from .. import checks, files
from ..checks import arguments
from ..errors import FundamentalError, ParameterError
from .design import MAX_INSTANCES, Design
from .problems import PROBLEMS, check_metrics, problem

CHUNK = 32  # instances per task: enough to amortize a task's dispatch, few enough to spread
MAX_CHUNK = 10**5  # instances per task: a chunk is one file and one task's memory
MAX_WORKERS = 256
#: the Parquet key-value metadata key of a chunk's record
META = b"fundamental.sweep"
RECORD = "sweep.json"
RESULTS = ("results.parquet", "results.csv", "figure.png")
_PART = re.compile(r"part-[0-9]{9}\.parquet\Z")
_MAX_CHUNK_BYTES = 1 << 30  # a chunk of MAX_CHUNK rows is far below; a bigger file is not one
_MAX_RECORD_BYTES = 1 << 28
# a table cell is 8 bytes; per row, the status and error texts (and a choice's name) about this
# much more; the rows are held about this many times over (chunks, their concatenation, the
# sorted table, its CSV text)
_ROW_TEXT, _COPIES = 128, 3


def max_workers() -> int:
    """The most processes a local cluster is given: 4 per core, at most 256."""
    return min(MAX_WORKERS, 4 * (os.cpu_count() or 1))


@arguments()
def columns(design: Design, metrics: list) -> list:
    """The table's columns, in order: index, every parameter, every metric, status, error."""
    return ["index", *problem(design.problem).parameters, *metrics, "status", "error"]


@arguments()
def table_bytes(design: Design, metrics: list) -> int:
    """An upper estimate of the memory the sweep's table takes, from the axes' lengths alone."""
    return design.size * (8 * len(columns(design, metrics)) + _ROW_TEXT) * _COPIES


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


# -- the checks, before any work ---------------------------------------------------------------------
def _scheduler(value) -> str:
    s = checks.text(value, "scheduler", max_len=1024)
    if s in ("local", "serial") or re.fullmatch(r"[a-z]+://\S+", s) or re.fullmatch(r"[\w.\-]+:[0-9]{1,5}", s):
        return s
    raise ParameterError(f"scheduler: expected 'local', 'serial' or a Dask scheduler's address "
                         f"(tcp://host:8786), got {checks._shown(s)}")


def _workers(value, scheduler: str):
    if value is None:
        return None
    if scheduler != "local":
        raise ParameterError(f"workers: sets the processes of a local cluster (scheduler 'local'), not of "
                             f"scheduler {scheduler!r}")
    return checks.count(value, "workers", most=max_workers())


def _evaluator_dir(evaluator, simd: bool):
    if evaluator is None:
        if simd:
            raise ParameterError("simd: runs the generated evaluator's batch across SIMD lanes; give an evaluator")
        return None
    ev = checks.reading_folder(evaluator, "evaluator")
    if not (ev / ".fundamental-codegen.json").is_file():
        raise ParameterError(f"evaluator {evaluator}: not a folder written by fundamental codegen")
    return str(ev.resolve())


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):
        return None


def _check_size(design: Design, metrics: list, max_instances) -> None:
    """Refuse a design above ``max_instances`` or whose table would not fit in memory."""
    limit = checks.count(max_instances, "max_instances", most=checks.MAX_COUNT)
    size = design.size
    if size > limit:
        shape = " x ".join([str(len(v)) for v in design.grid.values()] + ([f"{design.samples} samples"]
                                                                           if design.random else []))
        raise_it = (f"raise it with max_instances={size} (--max-instances {size}) or make the design smaller"
                    if size <= checks.MAX_COUNT else f"a sweep runs at most {checks.MAX_COUNT}: make the design smaller")
        raise ParameterError(f"max_instances: the design holds {size} instances ({shape or '1'}), more than the "
                             f"limit of {limit}; {raise_it}")
    need, have = table_bytes(design, metrics), _physical_memory()
    if have is not None and need > have:
        raise ParameterError(f"max_instances: the table of {size} instances would take about {need / 2**30:.1f} GiB, "
                             f"more than this machine's {have / 2**30:.1f} GiB of memory; make the design smaller")


# -- the output folder -------------------------------------------------------------------------------
def _record(design: Design, metrics: list, chunk: int) -> dict:
    return {"design": design.spec(), "digest": design.digest(), "chunk": chunk, "metrics": list(metrics),
            "instances": design.size}


def _held_record(out: Path) -> dict:
    """The record ``out`` holds, read and checked to be one (a ParameterError naming resume)."""
    path = out / RECORD
    kind = checks.kind_of(path)
    if kind is None:
        raise ParameterError(f"resume: {out} holds no sweep (no {RECORD}) to resume")
    if kind != "a file":
        raise ParameterError(f"resume: {path} is {kind}, not a sweep record")
    checks.reading_file(path, "resume", max_bytes=_MAX_RECORD_BYTES)
    try:
        held = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ParameterError(f"resume: {path} is not a sweep record ({type(e).__name__}: {e}); "
                             "start afresh with force") from None
    if not isinstance(held, dict) or not {"digest", "chunk", "metrics"} <= set(held):
        raise ParameterError(f"resume: {path} is not a sweep record (no digest, chunk and metrics); "
                             "start afresh with force")
    return held


def _check_resume(out: Path, design: Design, metrics: list, chunk: int) -> None:
    held = _held_record(out)
    if held["digest"] != design.digest():
        raise ParameterError(f"resume: {out} holds another sweep (its design differs); use a new out folder")
    if held["chunk"] != chunk:  # its chunks are files by first instance: another size would overlap them
        raise ParameterError(f"chunk {chunk}: the sweep in {out} ran in chunks of {held['chunk']}; "
                             f"resume it with chunk={held['chunk']} (--chunk {held['chunk']})")
    if held["metrics"] != list(metrics):
        raise ParameterError(f"metrics {list(metrics)}: the sweep in {out} computes {held['metrics']}; "
                             "resume it with those")


def _check_out(out, design: Design, metrics: list, resume: bool, force: bool, chunk: int) -> Path | None:
    """The output folder checked, before any work; nothing is written."""
    if out is None:
        if resume or force:
            raise ParameterError(f"{'resume' if resume else 'force'}: applies to an output folder; give out")
        return None
    if resume:
        out = checks.reading_folder(out, "out")
        _check_resume(out, design, metrics, chunk)
        if not os.access(out, os.W_OK | os.X_OK):
            raise ParameterError(f"out {out}: the folder is not writable; its sweep cannot go on there")
    else:
        out = files.out_folder(out, "out", force, subfolders=("chunks",))  # its chunks are removed or written
    for name in ("chunks", RECORD, *RESULTS):
        kind = checks.kind_of(out / name)
        if kind not in (None, "a folder" if name == "chunks" else "a file"):
            raise ParameterError(f"out {out}: {name} is {kind}; refusing to write through it or over it")
    return out


def _remove(path: Path) -> None:
    """Remove ``path`` if it is a regular file (the sweep's own file); never a link or a folder."""
    files.remove(path, "out: the sweep's file")


def _sweep_chunks(folder: Path) -> list:
    """The files of ``folder`` a sweep wrote: chunk names whose metadata holds a sweep's record."""
    if checks.kind_of(folder) != "a folder":
        return []
    found = []
    with os.scandir(folder) as entries:
        for entry in entries:
            if _PART.match(entry.name) and entry.is_file(follow_symlinks=False) and _chunk_meta(Path(entry.path)):
                found.append(Path(entry.path))
    return found


def _prepare_out(out: Path, design: Design, metrics: list, resume: bool, chunk: int) -> None:
    """Make the folder ready: no results of an earlier run, a fresh record unless resuming."""
    files.folder(out / "chunks", "out")
    for name in RESULTS:  # written again at the end only: until then no results claim any row
        _remove(out / name)
    if not resume:
        _remove(out / RECORD)
        for part in _sweep_chunks(out / "chunks"):  # an earlier sweep's rows are never this design's
            _remove(part)
        files.write(out / RECORD, json.dumps(_record(design, metrics, chunk), indent=2), "the sweep record")


# -- chunks ------------------------------------------------------------------------------------------
def _chunks(size: int, chunk: int) -> list:
    return [(s, min(s + chunk, size)) for s in range(0, size, chunk)]


def _part(out: Path, start: int) -> Path:
    return out / "chunks" / f"part-{start:09d}.parquet"


def _chunk_meta(path) -> dict | None:
    """The sweep record of a chunk file (a path or a buffer of its bytes), or None (not Parquet,
    unreadable, or no record)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
        record = json.loads(meta[META]) if META in meta else None
    except (OSError, ValueError, pa.ArrowException):
        return None
    return record if isinstance(record, dict) else None


def _contents_digest(t) -> str:
    """The SHA-256 of a chunk's contents: every column's name, Arrow type and values (not the
    file's bytes, which its own record is part of; not its metadata). The same table read back
    from its Parquet file gives the same digest; any edited cell changes it."""
    import hashlib

    import numpy as np
    import pyarrow as pa

    h = hashlib.sha256()
    for name, col in zip(t.column_names, t.columns, strict=True):
        arr = col.combine_chunks()
        h.update(json.dumps([name, str(arr.type), len(arr), arr.null_count]).encode())
        if arr.null_count == 0 and (pa.types.is_integer(arr.type) or pa.types.is_floating(arr.type)):
            values = arr.to_numpy()
            h.update(np.ascontiguousarray(values, dtype=values.dtype.newbyteorder("<")).tobytes())
        else:  # text, booleans, nulls: their values, exactly (floats by repr, NaN by name)
            h.update(json.dumps(arr.to_pylist(), default=repr).encode())
    return h.hexdigest()


def _write_chunk(path: Path, table, design: Design, start: int, stop: int) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.Table.from_pandas(table, preserve_index=False)
    record = {"digest": design.digest(), "start": start, "stop": stop, "rows": len(table),
              "columns": list(table.columns), "sha256": _contents_digest(t)}
    t = t.replace_schema_metadata({**(t.schema.metadata or {}), META: json.dumps(record).encode()})
    files.write(path, lambda tmp: pq.write_table(t, tmp), "a chunk of rows")


def _chunk_fault(path: Path, design: Design, start: int, stop: int, cols: list):
    """``(None, rows)`` if ``path`` is this design's chunk ``[start, stop)``, as written, else ``(why, None)``."""
    import io

    import numpy as np
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    kind = checks.kind_of(path)
    if kind != "a file":
        return f"is {kind}, not a chunk file", None
    if path.stat().st_size > _MAX_CHUNK_BYTES:
        return "is larger than any chunk", None
    try:  # read once: the record, the table and the rows are of the same bytes
        data = path.read_bytes()
    except OSError as e:
        return f"cannot be read ({e.strerror or e})", None
    if len(data) > _MAX_CHUNK_BYTES:
        return "is larger than any chunk", None
    record = _chunk_meta(pa.BufferReader(data))
    if record is None:
        return "is not a chunk a sweep wrote (unreadable, or no fundamental.sweep record)", None
    if record.get("digest") != design.digest():
        return f"belongs to another design (digest {record.get('digest')!r}, this one's {design.digest()!r})", None
    if (record.get("start"), record.get("stop")) != (start, stop):
        return (f"holds instances {record.get('start')} to {record.get('stop')}, not {start} to {stop} "
                "(another chunk size)"), None
    try:
        table = pq.read_table(pa.BufferReader(data))
        rows = pd.read_parquet(io.BytesIO(data))
    except Exception as e:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
        return f"cannot be read ({type(e).__name__})", None
    if list(rows.columns) != cols:
        return f"has the columns {list(rows.columns)}, not {cols}", None
    if len(rows) != stop - start or not np.array_equal(rows["index"].to_numpy(), np.arange(start, stop)):
        return f"has {len(rows)} rows whose index is not {start} to {stop - 1}", None
    expected = pd.DataFrame(design.instances(start, stop)).drop(columns="seed")
    for name in expected.columns:
        if not np.array_equal(rows[name].to_numpy(), expected[name].to_numpy()):
            return f"its {name} values are not the design's", None
    if not isinstance(record.get("sha256"), str):
        return "records no SHA-256 of its contents (written by an older version): its rows cannot be verified", None
    if _contents_digest(table) != record["sha256"]:
        return "its contents changed since it was written (their SHA-256 is not the one its record holds)", None
    return None, rows


def _verified(out: Path, design: Design, metrics: list, spans: list, label: str = "resume") -> dict:
    """The rows of every chunk (by first instance) of ``spans`` present in ``out``, each verified; a ParameterError
    starting with ``label`` and naming the faulty chunks (the first few) otherwise."""
    cols, good, bad = columns(design, metrics), {}, []
    for s, e in spans:
        path = _part(out, s)
        if checks.kind_of(path) is None:
            continue
        why, rows = _chunk_fault(path, design, s, e, cols)
        if why is None:
            good[s] = rows
        else:
            bad.append(f"{path.relative_to(out)} {why}")
    if bad:
        raise ParameterError(f"{label}: {len(bad)} chunk file(s) of {out} are not this sweep's: " + "; ".join(bad[:3])
                             + ("; ..." if len(bad) > 3 else "") + "; remove them to have them computed again")
    return good


def _complete(table, size: int):
    """``table`` sorted by instance, checked to hold every index from 0 to size - 1 exactly once."""
    import numpy as np

    table = table.sort_values("index", kind="stable").reset_index(drop=True)
    if len(table) != size or not np.array_equal(table["index"].to_numpy(), np.arange(size)):
        index = table["index"].to_numpy()
        raise FundamentalError(f"the sweep's table has {len(table)} rows for {size} instances "
                               f"({len(index) - len(np.unique(index))} repeated, "
                               f"{size - np.isin(np.arange(size), index).sum()} missing); nothing written")
    return table


def _check_rows(table, start: int, stop: int, cols: list) -> None:
    """Refuse the computed rows of chunk ``[start, stop)`` unless they are its instances, once each."""
    import numpy as np

    if list(table.columns) != cols or len(table) != stop - start \
            or not np.array_equal(table["index"].to_numpy(), np.arange(start, stop)):
        raise FundamentalError(f"chunk {start} to {stop - 1}: the task returned {len(table)} rows "
                               f"(columns {list(table.columns)}) that are not instances {start} to {stop - 1} "
                               "once each; nothing of it written")


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="instance", file=sys.stderr, desc="sweep")


@arguments()
def sweep(design: Design, out=None, metrics=None, scheduler: str = "local", workers: int | None = None,
          chunk: int = CHUNK, resume: bool = False, force: bool = False, progress: bool = True,
          evaluator=None, simd: bool = False, max_instances: int | None = None):
    """Run ``design``; return the table (a pandas DataFrame, one row per instance, by index).

    Args:
        design: the ``Design``.
        out: a folder for the chunks, ``results.parquet``, ``results.csv``, ``figure.png`` and
            ``sweep.json`` (None: nothing written).
        metrics: the metrics to compute (default every metric of the problem).
        scheduler: ``local`` (a ``distributed.LocalCluster`` of ``workers`` processes, default
            one per core), ``serial`` (this process), or the address of a running Dask scheduler.
        workers: processes of the local cluster, at most ``max_workers()`` (4 per core, at most 256).
        chunk: instances per task, at most ``MAX_CHUNK`` (10^5).
        resume: go on with the sweep ``out`` holds (the same design, chunk and metrics): its
            chunks are verified, a foreign or damaged one is refused by name.
        force: write into a non-empty ``out``; a sweep there is replaced (its own files removed).
        progress: a progress bar on standard error.
        evaluator: a folder generated by ``codegen`` for the problem's model: its C batch
            evaluates each task's instances (problems that can use one).
        simd: that batch across SIMD lanes (built once per folder and host; the same table).
        max_instances: the largest design run (None: ``MAX_INSTANCES``, 10^6; at most 10^9).
            The count comes from the axes' lengths, before anything is allocated or written.

    Raises:
        ParameterError: naming the parameter, before any work and with nothing written: a bad
            design, metric, chunk, worker count, scheduler, evaluator or output folder; a design
            above ``max_instances`` or this machine's memory; a resumed folder whose record or
            chunks are not this sweep's.
        FundamentalError: the assembled table does not hold every instance exactly once
            (nothing is then written but the chunks).
    """
    if not isinstance(design, Design):
        raise ParameterError(f"design: expected a fundamental.sweeps.Design, got {type(design).__name__}")
    prob = problem(design.problem)
    metrics = check_metrics(prob, metrics)
    resume, force, progress, simd = (checks.flag(v, n) for v, n in
                                     ((resume, "resume"), (force, "force"), (progress, "progress"), (simd, "simd")))
    if resume and force:
        raise ParameterError("force: resume goes on with the sweep out holds, force replaces it; give one")
    chunk = checks.count(chunk, "chunk", most=MAX_CHUNK)
    scheduler = _scheduler(scheduler)
    workers = _workers(workers, scheduler)
    ev = _evaluator_dir(evaluator, simd)
    if ev is not None and not prob.generated:  # it would be ignored: the table would not be what was asked
        raise ParameterError(f"evaluator: {prob.name} runs in Python; a generated evaluator runs "
                             f"{sorted(n for n, p in PROBLEMS.items() if p.generated)}")
    _check_size(design, metrics, MAX_INSTANCES if max_instances is None else max_instances)
    target = _check_out(out, design, metrics, resume, force, chunk)
    spans = _chunks(design.size, chunk)
    done = _verified(target, design, metrics, spans) if resume else {}
    todo = [(s, e) for s, e in spans if s not in done]
    with _client(scheduler, workers, bool(todo)) as client:
        if target is not None:
            _prepare_out(target, design, metrics, resume, chunk)
        _run(design, metrics, todo, target, client, (ev, simd), progress, done)
    # with an output folder every chunk is read back as written, and verified: a resumed sweep's
    # table is then the one a sweep run in one go gives, to the dtype
    if target is not None:
        done = _verified(target, design, metrics, spans, "out")
    return _finish(design, prob, metrics, target, [done[s] for s, _ in spans if s in done])


def _run(design, metrics, todo, target, client, ev, progress, done) -> None:
    """Compute the chunks of ``todo`` (on Dask through ``client``, else in this process); each one
    written (to ``target``) and kept as it finishes."""
    bar = _progress(design.size, progress)
    if bar is not None:
        bar.update(design.size - sum(e - s for s, e in todo))

    cols = columns(design, metrics)

    def finish(start, stop, table):
        _check_rows(table, start, stop, cols)  # before it is written: a chunk file holds its range, once
        if target is not None:
            _write_chunk(_part(target, start), table, design, start, stop)
        done[start] = table
        if bar is not None:
            bar.update(stop - start)
    args = (design.problem, design.spec())
    try:
        if client is None:
            for s, e in todo:
                finish(s, e, run_chunk(*args, s, e, metrics, *ev))
        else:
            _on_dask(client, todo, args, metrics, ev, finish)
    except KeyboardInterrupt:
        if bar is not None:  # erased from a terminal: the interrupt is reported in one line, by the caller
            bar.leave = False
        raise
    finally:
        if bar is not None:
            bar.close()


def _finish(design, prob, metrics, target, parts):
    """The table, checked complete, and (with ``target``) its results files and figure."""
    import pandas as pd

    table = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=columns(design, metrics))
    table = _complete(table, design.size)
    if target is not None:
        files.write(target / "results.parquet", lambda tmp: table.to_parquet(tmp, index=False), "the results")
        files.write(target / "results.csv", table.to_csv(index=False), "the results")
        from .. import figures

        metric = prob.main if prob.main in metrics else metrics[0]
        units = {**{name: par.unit for name, par in prob.parameters.items()}, **(prob.units or {})}
        figures.sweep(table, design, metric, target / "figure.png", units=units, integer=metric in prob.integers)
    return table


#: the loggers of Dask and of what it runs on: silenced while a sweep stopped by an interrupt
#: closes its cluster (its cancelled tasks and closed connections are not errors then)
_DASK_LOGGERS = ("distributed", "tornado", "asyncio")


def _silence_dask_logs() -> dict:
    """Raise every Dask logger above CRITICAL; returns their levels before, to restore."""
    import logging

    names = [n for n in list(logging.root.manager.loggerDict) if n.split(".")[0] in _DASK_LOGGERS]
    loggers = [logging.getLogger(n) for n in {*_DASK_LOGGERS, *names}]
    before = {lg: lg.level for lg in loggers}
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    return before


def dask_setup(worker) -> None:
    """Dask's preload hook, run as each worker of a sweep's local cluster starts (``preload``):
    the worker ignores SIGINT. A Ctrl-C in a terminal reaches every process of the foreground
    group; this one's is handled here (the cluster closed, one line said), the workers'
    would each print a traceback of their own."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _quiet_worker() -> None:
    """Run on each worker of a local cluster being closed after an interrupt: its logs go to this
    process's standard error, and its cancelled tasks and lost scheduler are no errors then."""
    _silence_dask_logs()


@contextlib.contextmanager
def _client(scheduler: str, workers, needed: bool):
    """A Dask client (None for ``serial`` or when nothing is to run), connected before anything
    is written: a scheduler that is not there is refused with the folder untouched.

    Interrupted (KeyboardInterrupt), the cluster is closed with Dask's loggers silenced, here
    and on the local workers, and restored afterwards: the interrupt is reported once, by the
    caller, not as the cancelled tasks, closed connections and killed workers Dask would log.
    A normal run, and any other error, keeps Dask's logs as they are."""
    if scheduler == "serial" or not needed:
        yield None
        return
    from distributed import Client, LocalCluster

    client = cluster = None
    interrupted = False
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, dashboard_address=None, preload=[__name__],  # dask_setup
                                   # its HTTP server (health checks) on a free port, not Dask's 8787: another
                                   # cluster there would have it warn on standard error
                                   scheduler_kwargs={"dashboard_address": ":0"})
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, ValueError, TimeoutError) as e:
                raise ParameterError(f"scheduler {scheduler}: no Dask scheduler there ({e})") from None
        yield client
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        before = _silence_dask_logs() if interrupted else None
        if interrupted and client is not None and cluster is not None:
            with contextlib.suppress(Exception):  # a worker the interrupt stopped too has nothing to say
                client.run(_quiet_worker)
        # a second interrupt while closing leaves them silent: the process is ending
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        if before is not None:
            for lg, level in before.items():
                lg.setLevel(level)


def _on_dask(client, todo, args, metrics, ev, finish):
    """The chunks as Dask tasks; each finished chunk handed to ``finish`` as it completes
    (``ev``: the evaluator folder or None, and whether its batch runs on SIMD lanes)."""
    from distributed import as_completed

    futures = {client.submit(run_chunk, *args, s, e, metrics, *ev, pure=False, retries=2): (s, e)
               for s, e in todo}
    for fut in as_completed(futures):
        s, e = futures[fut]
        finish(s, e, fut.result())


__all__ = ["sweep", "run_chunk", "columns", "table_bytes", "max_workers", "CHUNK", "MAX_CHUNK", "MAX_INSTANCES"]
