"""The timing harness every benchmark uses: per-call samples, paired baselines, statistics.

Times come from ``time.perf_counter_ns`` per call (wall clock) and ``time.process_time``
over a loop (CPU time, which leaves out the time this process waited while others ran: on a
shared, loaded machine the steadier number).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

__all__ = [
    "PAIR_BLOCK",
    "check_count",
    "cycling",
    "stats_us",
    "time_us",
    "timed_cpu_us",
    "timed_pair_us",
    "timed_us",
]


def timed_us(fn: Callable[[int], object], n: int) -> NDArray[np.float64]:
    """Wall time of ``fn(k)`` for k = 0 .. n-1, one sample per call [us]."""
    return timed_cpu_us(fn, n)[0]


def timed_cpu_us(fn: Callable[[int], object], n: int) -> tuple[NDArray[np.float64], float]:
    """Wall time per call [us] (one sample each), and the mean CPU time per call [us].

    The CPU time (``time.process_time`` over the whole loop) leaves out the time this process
    waited while other processes ran: on a shared, loaded machine it is the steadier number.
    """
    out = np.empty(n)
    clock = time.perf_counter_ns
    cpu0 = time.process_time()
    for k in range(n):
        t0 = clock()
        fn(k)
        out[k] = clock() - t0
    cpu_us = 1e6 * (time.process_time() - cpu0) / n
    return out / 1e3, cpu_us


PAIR_BLOCK = 100
"""Calls per block when a case and its baseline are timed in alternating blocks."""


def timed_pair_us(
    fn: Callable[[int], object], base: Callable[[int], object], n: int, block: int = PAIR_BLOCK
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
    """``fn(k)`` and ``base(k)`` for k = 0 .. n-1, timed in alternating blocks of ``block``.

    Blocks of ~10 ms keep each function's caches warm within a block (as a tight loop has
    them), while both share every phase of the machine's load, which on a shared machine
    changes over seconds.

    Returns:
        Wall time per call of each [us] (one sample per call), and the mean CPU time
        (``process_time``) per call of each [us].
    """
    out, ref = np.empty(n), np.empty(n)
    cpu = [0.0, 0.0]
    clock = time.perf_counter_ns
    for start in range(0, n, block):
        ks = range(start, min(start + block, n))
        for which, f, dest in ((1, base, ref), (0, fn, out)):
            c0 = time.process_time()
            for k in ks:
                t0 = clock()
                f(k)
                dest[k] = clock() - t0
            cpu[which] += time.process_time() - c0
    return out / 1e3, ref / 1e3, 1e6 * cpu[0] / n, 1e6 * cpu[1] / n


def stats_us(samples: NDArray[np.float64], cpu_mean_us: float | None = None) -> dict[str, float]:
    """Median and p99 of per-call samples [us], and the mean CPU time per call when given."""
    out = {"median_us": float(np.median(samples)), "p99_us": float(np.percentile(samples, 99))}
    if cpu_mean_us is not None:
        out["cpu_mean_us"] = float(cpu_mean_us)
    return out


def time_us(fn: Callable[[], object], n_repeats: int) -> dict[str, float]:
    """Median and p99 of ``fn()`` [us] after a short warm-up."""
    for _ in range(min(50, n_repeats)):
        fn()
    return stats_us(timed_us(lambda _k: fn(), n_repeats))


def check_count(name: str, value: int, least: int = 1) -> int:
    """``value`` as an int, checked to be an integer >= ``least`` (ConfigError otherwise)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def cycling(n: int) -> Callable[[], int]:
    """A counter over 0 .. n-1, round and round: every timed call sees a new input row."""
    index = [0]

    def step() -> int:
        index[0] = (index[0] + 1) % n
        return index[0]

    return step
