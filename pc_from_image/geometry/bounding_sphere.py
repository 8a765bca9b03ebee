"""Exact minimum enclosing ball of a point set (Welzl).

trimesh.nsphere.minimum_nsphere only tries furthest-site Voronoi vertices, so it misses the
optimum whenever the ball is fixed by two or three points (long thin objects such as rifles);
Welzl's algorithm (Welzl 1991, "Smallest enclosing disks (balls and ellipsoids)") is exact.
The shapes' unit bounding sphere (data.shapes.bounding_sphere) and the metrics' `object`
protocol (metrics.normalize) both use this one ball.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

_REL_TOL = 1e-10


def _ball_from(support: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Smallest ball with all 1..4 support points (3,) on its boundary -> (centre (3,), radius)."""
    p0 = support[0]
    if len(support) == 1:
        return p0.copy(), 0.0
    # The centre is p0 + A^T x where A's rows are (p_i - p0); |c - p_i| = |c - p0| gives the system below.
    a = np.stack([p - p0 for p in support[1:]])
    gram = a @ a.T
    rhs = 0.5 * np.einsum("ij,ij->i", a, a)
    x = np.linalg.lstsq(gram, rhs, rcond=None)[0]
    centre = p0 + a.T @ x
    return centre, float(np.linalg.norm(centre - p0))


def minimum_ball(points: np.ndarray, seed: int = 0) -> tuple[np.ndarray, float]:
    """Minimum enclosing ball of points (N, 3) -> (centre (3,), radius). Deterministic for a given seed."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"points must be (N>=1, 3), got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points contain NaN or inf")
    if len(pts) > 8:
        try:
            pts = pts[ConvexHull(pts).vertices]
        except QhullError:
            pass  # flat or degenerate input: run on all points
    pts = pts[np.random.default_rng(seed).permutation(len(pts))]
    scale = float(np.abs(pts).max()) or 1.0
    tol = _REL_TOL * scale

    def outside(c: np.ndarray, r: float, p: np.ndarray) -> bool:
        return float(np.linalg.norm(p - c)) > r + tol

    def grow(n: int, support: list[np.ndarray]) -> tuple[np.ndarray, float]:
        # Smallest ball of pts[:n] with `support` on the boundary (iterative form of Welzl's recursion).
        c, r = _ball_from(support) if support else (pts[0].copy(), 0.0)
        if len(support) == 4:
            return c, r
        start = 0 if support else 1
        for i in range(start, n):
            if outside(c, r, pts[i]):
                c, r = grow(i, support + [pts[i]])
        return c, r

    return grow(len(pts), [])
