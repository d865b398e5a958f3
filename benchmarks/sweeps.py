"""Sweeps, side by side in one run: the same design serially (no Dask), on a local Dask cluster
of 1 worker and of 2 (started beforehand: their start-up is printed, not counted), in instances
per second, and the overhead per task (a local cluster's time on chunks of one cheap instance
beyond the serial run's).

The default is the issue's: 10,000 TALOS postures (talos-push over crouch and friction), which
takes a while on two cores; ``--count`` makes it smaller and ``--problem precision-tasks`` cheaper.

    python benchmarks/sweeps.py [--problem talos-push] [--count 10000] [--chunk 32]
"""

from __future__ import annotations

import argparse
import math
import time

from distributed import LocalCluster

from fundamental.sweeps import Design, linspace, sweep


def design(problem: str, count: int) -> Design:
    if problem == "talos-push":
        side = max(2, int(math.sqrt(count)))
        return Design(problem, grid={"crouch": linspace("crouch", 0.7, 1.3, side),
                                     "mu": linspace("mu", 0.2, 0.8, max(1, count // side))})
    return Design("precision-tasks", random={"n_s": (0.6, 3.4)}, samples=count, seed=1)


def rate(d: Design, **kw) -> float:
    t = time.perf_counter()
    sweep(d, progress=False, **kw)
    return d.size / (time.perf_counter() - t)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="talos-push", choices=["talos-push", "precision-tasks"])
    ap.add_argument("--count", type=int, default=10000)
    ap.add_argument("--chunk", type=int, default=32)
    args = ap.parse_args(argv)
    d = design(args.problem, args.count)
    print(f"{args.problem}: {d.size} instances, chunks of {args.chunk}")
    serial = rate(d, scheduler="serial", chunk=args.chunk)
    print(f"  serial (no Dask)              {serial:10.1f} instances/s")
    tiny = Design("precision-tasks", random={"n_s": (0.6, 1.4)}, samples=256, seed=0)
    sweep(tiny, scheduler="serial", progress=False, chunk=1)  # warm: the model is built once per process
    t0 = time.perf_counter()
    sweep(tiny, scheduler="serial", progress=False, chunk=1)
    t_serial = time.perf_counter() - t0
    for workers in (1, 2):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            start = time.perf_counter() - t0
            r = rate(d, scheduler=cluster.scheduler_address, chunk=args.chunk)
            print(f"  local cluster, {workers} worker{'s' if workers > 1 else ' '}      {r:10.1f} instances/s"
                  f"  {r / serial:5.2f}x serial (the cluster started in {start:.1f} s, not counted)")
            if workers == 1:
                sweep(tiny, scheduler=cluster.scheduler_address, progress=False, chunk=1)  # warm the worker
                t0 = time.perf_counter()
                sweep(tiny, scheduler=cluster.scheduler_address, progress=False, chunk=1)
                per_task = (time.perf_counter() - t0 - t_serial) / tiny.size
    print(f"  overhead per task (1 worker, 256 tasks of one cheap instance, warm, the client's connection "
          f"included): {per_task * 1e3:.1f} ms")

if __name__ == "__main__":
    main()
