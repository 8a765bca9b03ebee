"""Farthest-point sampling: the one loop behind `--points N` (inference.resample) and the spread
key points of the grid completion (models.completion)."""

from __future__ import annotations

import numpy as np


def farthest_point_order(points: np.ndarray, n: int, start: int = 0) -> np.ndarray:
    """Greedy farthest-point sampling: (P, 3) -> (n,) int64 indices, the first ``start``; each
    next pick maximises the squared distance to those already picked (ties: the lowest index).
    1 <= n <= P, 0 <= start < P."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must be (P, 3), got {pts.shape}")
    if not 0 < n <= pts.shape[0]:
        raise ValueError(f"n must be in [1, {pts.shape[0]}], got {n}")
    if not 0 <= start < pts.shape[0]:
        raise ValueError(f"start must be in [0, {pts.shape[0]}), got {start}")
    chosen = np.empty(int(n), dtype=np.int64)
    chosen[0] = start
    dist = ((pts - pts[start]) ** 2).sum(axis=1)
    for i in range(1, int(n)):
        nxt = int(np.argmax(dist))
        chosen[i] = nxt
        dist = np.minimum(dist, ((pts - pts[nxt]) ** 2).sum(axis=1))
    return chosen
