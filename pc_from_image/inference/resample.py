"""`--points N`: pick N of a predicted cloud's points (never more than it has; no new points).

- ``fps`` (farthest-point sampling, the PointNet++ rule): start at the point farthest from the
  centroid (deterministic) or at a seeded random point, then repeatedly add the point whose
  distance to the chosen set is largest. Spreads the N points evenly over the shape.
- ``random``: N distinct points uniformly at random with numpy's default_rng(seed).
"""

from __future__ import annotations

import numpy as np

from pc_from_image.geometry.sampling import farthest_point_order

METHODS = ("fps", "random")


def _check(points: np.ndarray, n: int) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"points must be (N, 3) with N >= 1, got {pts.shape}")
    if isinstance(n, bool) or int(n) != n or not 1 <= n <= len(pts):
        raise ValueError(f"n must be an integer in 1..{len(pts)} (the points available), got {n!r}")
    return pts


def farthest_point_indices(points: np.ndarray, n: int, seed: int | None = None) -> np.ndarray:
    """Indices (n,) int64 of farthest-point sampling of points (P, 3).

    seed None starts at the point farthest from the centroid (ties: lowest index); an int starts
    at a point drawn by default_rng(seed). Ties in later steps go to the lowest index.
    """
    pts = _check(points, n)
    if seed is None:
        start = int(np.argmax(((pts - pts.mean(axis=0)) ** 2).sum(axis=1)))
    else:
        start = int(np.random.default_rng(seed).integers(len(pts)))
    return farthest_point_order(pts, int(n), start)


def random_indices(points: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """Indices (n,) int64 of n distinct points drawn uniformly by default_rng(seed)."""
    pts = _check(points, n)
    return np.sort(np.random.default_rng(seed).choice(len(pts), size=int(n), replace=False)).astype(np.int64)


def resample_indices(points: np.ndarray, n: int, method: str = "fps", seed: int | None = None) -> np.ndarray:
    """Indices (n,) of the chosen points: method "fps" or "random" (seed None = 0 for random)."""
    if method == "fps":
        return farthest_point_indices(points, n, seed)
    if method == "random":
        return random_indices(points, n, 0 if seed is None else seed)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")
