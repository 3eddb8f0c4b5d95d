"""Timing helpers shared by the benchmarks: repeated calls, medians and 99th percentiles."""

from __future__ import annotations

from collections.abc import Callable
from time import perf_counter
from typing import Any

import numpy as np

__all__ = ["summary", "time_calls"]


def time_calls(function: Callable[[int], Any], repeat: int, warmup: int = 20) -> np.ndarray:
    """Call ``function(k)`` for k = 0..repeat-1 (after ``warmup`` calls); times in us."""
    for k in range(warmup):
        function(k)
    times = np.empty(repeat)
    for k in range(repeat):
        start = perf_counter()
        function(k)
        times[k] = perf_counter() - start
    return 1e6 * times


def summary(times_us: np.ndarray) -> tuple[float, float]:
    """Median and 99th percentile of call times [us]."""
    return float(np.median(times_us)), float(np.percentile(times_us, 99))
