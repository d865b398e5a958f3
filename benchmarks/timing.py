"""The one timer of the benchmarks: the median over rounds (this machine is noisy).

``clock="cpu"`` times the calling thread's CPU time (time.thread_time): on a machine shared with
other work, wall time counts the rounds the process waited for a core; CPU time does not."""

import statistics
import time

CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


def median_time(f, repeat: int, inner: int = 1, clock: str = "wall") -> float:
    """Median over ``repeat`` rounds of the time of one call of ``f`` (each round ``inner`` calls)."""
    now = CLOCKS[clock]
    times = []
    for _ in range(repeat):
        t = now()
        for _ in range(inner):
            f()
        times.append((now() - t) / inner)
    return statistics.median(times)
