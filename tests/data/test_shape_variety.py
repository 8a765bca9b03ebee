"""Measured variety of the procedural shapes (small sizes; bench/shape_variety.py runs the full measurement)."""

from __future__ import annotations

import numpy as np
import pytest

from pc_from_image.data.shapes import CATEGORIES, generate_shape
from pc_from_image.data.shapes import primitives as P
from pc_from_image.data.shapes.variety import chamfer_squared, nearest_instance_confusion, sample_points, spread_and_noise

N_SHAPES = 10  # per category; the first 5 are 1-NN references, the rest queries
N_REFERENCE = 5
SPREAD_SHAPES = 6
SPREAD_POINTS = 2048
NN_POINTS = 512


@pytest.fixture(scope="module")
def shapes():
    return {c: [generate_shape(c, i, 0) for i in range(N_SHAPES)] for c in CATEGORIES}


def test_chamfer_matches_brute_force():
    rng = np.random.default_rng(0)
    p, q = rng.normal(size=(37, 3)), rng.normal(size=(52, 3)) + 0.3
    d2 = ((p[:, None, :] - q[None, :, :]) ** 2).sum(-1)
    ref = d2.min(axis=1).mean() + d2.min(axis=0).mean()
    assert np.isclose(chamfer_squared(p, q), ref, rtol=1e-12)
    assert np.isclose(chamfer_squared(q, p), ref, rtol=1e-12)
    assert chamfer_squared(p, p) == 0.0
    with pytest.raises(ValueError, match=r"\(N>0, 3\)"):
        chamfer_squared(p[:, :2], q)


def test_sample_points_are_seeded_and_on_the_surface():
    box = P.box((2.0, 1.0, 0.5))
    a, b, c = sample_points(box, 300, 1), sample_points(box, 300, 1), sample_points(box, 300, 2)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    # On a box surface one coordinate sits on a face: |x|/1 or |y|/0.5 or |z|/0.25 equals 1.
    on_face = np.max(np.abs(a) / [1.0, 0.5, 0.25], axis=1)
    assert np.allclose(on_face, 1.0)
    # Area-uniform: the two 2x1 faces (at z = +-0.25) hold 4 of the total area 2*(2 + 1 + 0.5) = 7.
    frac = np.mean(np.isclose(np.abs(sample_points(box, 20000, 3)[:, 2]), 0.25))
    assert abs(frac - 4 / 7) < 0.015


def test_instances_differ_far_more_than_resampling(shapes):
    ratios = {}
    for c in CATEGORIES:
        spread, noise = spread_and_noise(shapes[c][:SPREAD_SHAPES], SPREAD_POINTS, seed=0)
        ratios[c] = spread / noise
    print("spread / resampling-noise Chamfer ratio per category:",
          {c: round(r, 1) for c, r in ratios.items()})
    low = {c: r for c, r in ratios.items() if r < 3.0}
    assert not low, f"categories with too little variety: {low}"


def test_nearest_instance_separates_categories(shapes):
    conf = nearest_instance_confusion(shapes, NN_POINTS, N_REFERENCE, seed=0)
    acc = float(np.trace(conf) / conf.sum())
    print(f"1-NN Chamfer accuracy over {conf.sum()} queries: {acc:.3f}")
    print("confusion (rows true, cols predicted):", *CATEGORIES, sep="\n  ")
    print(conf)
    assert conf.shape == (13, 13) and conf.sum() == 13 * (N_SHAPES - N_REFERENCE)
    assert np.all(conf.sum(axis=1) == N_SHAPES - N_REFERENCE)
    assert acc >= 0.8
