"""Timing helper shared by the benchmark scripts: best-of-k wall time of a callable."""

from __future__ import annotations

import time


def best_time(fn, repeats: int = 5, min_seconds: float = 0.0) -> float:
    """Smallest wall time (s) of ``fn()`` over ``repeats`` runs (more while under min_seconds).

    The machine is shared and noisy: the minimum is the least disturbed run, and the scripts
    compare ratios of minima measured in the same process, never absolute times.
    """
    best, total, runs = float("inf"), 0.0, 0
    while runs < repeats or total < min_seconds:
        start = time.perf_counter()
        fn()
        elapsed = time.perf_counter() - start
        best, total, runs = min(best, elapsed), total + elapsed, runs + 1
    return best
