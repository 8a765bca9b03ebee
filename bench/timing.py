"""Timing loops shared by the benchmarks (wall clock, time.perf_counter)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def interleaved_ms(fns: dict[str, Callable[[], object]], repeats: int) -> tuple[dict[str, float], list[dict[str, float]]]:
    """Time every fn once per repeat in a rotating order, so all methods see the same machine load
    (the cores are shared). One untimed warm-up call each. -> (median ms per name, per-repeat ms dicts)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    names = list(fns)
    for fn in fns.values():
        fn()
    rows = []
    for r in range(repeats):
        row = {}
        for name in names[r % len(names):] + names[: r % len(names)]:
            t = time.perf_counter()
            fns[name]()
            row[name] = (time.perf_counter() - t) * 1e3
        rows.append(row)
    return {n: float(statistics.median(row[n] for row in rows)) for n in names}, rows


def repeat_s(fn: Callable[[], object], warmup: int, repeats: int, budget_s: float | None = None, min_repeats: int = 1) -> list[float]:
    """Seconds of each timed call of fn after `warmup` untimed ones; stops early once `budget_s`
    seconds of timed calls are spent (but never before `min_repeats` calls)."""
    if repeats < 1 or warmup < 0:
        raise ValueError(f"need repeats >= 1 and warmup >= 0, got {repeats}, {warmup}")
    for _ in range(warmup):
        fn()
    times: list[float] = []
    spent = 0.0
    while len(times) < repeats:
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
        spent += times[-1]
        if budget_s is not None and spent >= budget_s and len(times) >= min_repeats:
            break
    return times
