"""geometry.bounding_sphere: the exact minimum ball against brute force, degenerate inputs and optimality."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pc_from_image.geometry.bounding_sphere import _ball_from, minimum_ball


def _brute_force_ball(pts):
    best = (None, np.inf)
    for k in (1, 2, 3, 4):
        for subset in itertools.combinations(range(len(pts)), k):
            c, r = _ball_from([pts[i] for i in subset])
            if r < best[1] and np.all(np.linalg.norm(pts - c, axis=1) <= r + 1e-9):
                best = (c, r)
    return best


def test_minimum_ball_matches_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(30):
        pts = rng.normal(size=(int(rng.integers(1, 11)), 3)) * rng.uniform(0.05, 3.0, size=3)
        c, r = minimum_ball(pts)
        c_ref, r_ref = _brute_force_ball(pts)
        assert np.isclose(r, r_ref, atol=1e-9) and np.allclose(c, c_ref, atol=1e-6)


def test_minimum_ball_on_degenerate_and_large_inputs():
    line = np.array([[0, 0, 0], [1, 0, 0], [0.3, 0, 0], [1, 0, 0]], dtype=float)
    c, r = minimum_ball(line)
    assert np.allclose(c, [0.5, 0, 0]) and np.isclose(r, 0.5)
    # Thin rod: the ball is fixed by its two ends (the case trimesh's Voronoi search misses).
    rng = np.random.default_rng(1)
    rod = np.column_stack([rng.uniform(-1, 1, 500), rng.uniform(-0.05, 0.05, (500, 2))])
    rod[:2] = [[-2, 0, 0], [2, 0, 0]]
    c, r = minimum_ball(rod)
    assert np.allclose(c, 0, atol=1e-12) and np.isclose(r, 2.0)
    cloud = rng.normal(size=(2000, 3))
    c, r = minimum_ball(cloud)
    d = np.linalg.norm(cloud - c, axis=1)
    assert d.max() <= r + 1e-9
    # Optimality: the origin of the ball lies in the convex hull of its support points (KKT).
    from scipy.optimize import linprog
    support = cloud[d > r - 1e-7] - c
    res = linprog(np.zeros(len(support)), A_eq=np.vstack([support.T, np.ones(len(support))]),
                  b_eq=np.r_[np.zeros(3), 1.0], bounds=(0, None))
    assert 2 <= len(support) <= 4 and res.status == 0
    with pytest.raises(ValueError, match="NaN"):
        minimum_ball(np.array([[0.0, np.nan, 0.0]]))
