"""The one timer of the benchmarks: the median over rounds (this machine is noisy)."""

import statistics
import time


def median_time(f, repeat: int, inner: int = 1) -> float:
    """Median over ``repeat`` rounds of the time of one call of ``f`` (each round ``inner`` calls)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(inner):
            f()
        times.append((time.perf_counter() - t) / inner)
    return statistics.median(times)
