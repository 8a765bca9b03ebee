"""inference.resample: farthest-point sampling against a brute-force reference; random subsets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pc_from_image.inference.resample import farthest_point_indices, random_indices, resample_indices


def _fps_reference(points, n, start):
    """Textbook FPS with explicit loops: each step recomputes every point's distance to the chosen set."""
    chosen = [start]
    while len(chosen) < n:
        best, best_d = None, -1.0
        for i, p in enumerate(points):
            d = min(sum((p[k] - points[j][k]) ** 2 for k in range(3)) for j in chosen)
            if d > best_d:
                best, best_d = i, d
        chosen.append(best)
    return chosen


def test_fps_matches_brute_force():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(60, 3))
    start = int(np.argmax(((pts - pts.mean(0)) ** 2).sum(1)))
    np.testing.assert_array_equal(farthest_point_indices(pts, 15), _fps_reference(pts.tolist(), 15, start))
    seeded = farthest_point_indices(pts, 10, seed=3)
    np.testing.assert_array_equal(seeded, _fps_reference(pts.tolist(), 10, int(seeded[0])))
    assert int(seeded[0]) == int(np.random.default_rng(3).integers(60))


def test_fps_spreads_better_than_random():
    """Covering radius (max distance of any point to the subset) of FPS is within 2x of optimal,
    so on a dense grid it beats random subsets clearly."""
    g = np.array(list(itertools.product(np.linspace(-1, 1, 9), repeat=3)))

    def cover(idx):
        d = ((g[:, None] - g[idx][None]) ** 2).sum(-1)
        return np.sqrt(d.min(1).max())

    assert cover(farthest_point_indices(g, 27)) < cover(random_indices(g, 27, seed=0))


def test_random_is_distinct_seeded_and_checked():
    pts = np.random.default_rng(1).normal(size=(50, 3))
    a = random_indices(pts, 20, seed=5)
    assert len(set(a.tolist())) == 20 and (np.diff(a) > 0).all()
    np.testing.assert_array_equal(a, random_indices(pts, 20, seed=5))
    assert not np.array_equal(a, random_indices(pts, 20, seed=6))
    np.testing.assert_array_equal(resample_indices(pts, 50, "random"), np.arange(50))
    for bad in (0, 51, 2.5, True):
        with pytest.raises(ValueError, match="n must be an integer in 1..50"):
            resample_indices(pts, bad)
    with pytest.raises(ValueError, match="method must be one of"):
        resample_indices(pts, 3, "grid")
