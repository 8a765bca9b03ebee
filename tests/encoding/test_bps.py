"""Grid BPS encoding against double loops; grid ordering; masks; gradients."""

import itertools

import numpy as np
import pytest
import torch

from pc_from_image.encoding.bps import (
    bps_encode,
    bps_nearest_indices,
    grid_coordinates,
    grid_points,
    grid_to_volume,
    nearest_in_cloud,
    search_candidates,
    volume_to_grid,
)


def test_grid_coordinates_are_cell_centres_of_unit_cube():
    np.testing.assert_allclose(grid_coordinates(2), [-0.5, 0.5])
    np.testing.assert_allclose(grid_coordinates(4), [-0.75, -0.25, 0.25, 0.75])
    c = grid_coordinates(32)
    assert c[0] == pytest.approx(-1 + 1 / 32) and c[-1] == pytest.approx(1 - 1 / 32)
    np.testing.assert_allclose(np.diff(c), 2 / 32)


def test_grid_ordering_x_slowest_z_fastest():
    k = 3
    g = grid_points(k, dtype=torch.float64)
    c = grid_coordinates(k)
    assert g.shape == (27, 3)
    for ix, iy, iz in itertools.product(range(k), repeat=3):
        np.testing.assert_array_equal(g[(ix * k + iy) * k + iz].numpy(), [c[ix], c[iy], c[iz]])


def test_volume_round_trip_and_axes():
    k = 3
    values = torch.randn(2, k**3, 4)
    vol = grid_to_volume(values, k)
    assert vol.shape == (2, 4, k, k, k)
    for ix, iy, iz in itertools.product(range(k), repeat=3):
        torch.testing.assert_close(vol[:, :, ix, iy, iz], values[:, (ix * k + iy) * k + iz, :])
    torch.testing.assert_close(volume_to_grid(vol), values)
    # The grid's own coordinates as a volume: channel 0 varies along D (x), channel 2 along W (z).
    gv = grid_to_volume(grid_points(k, dtype=torch.float64)[None], k)[0]
    assert torch.all(gv[0, 1] > gv[0, 0]) and torch.all(gv[2, :, :, 1] > gv[2, :, :, 0])


@pytest.mark.parametrize("k", [1, 2, 5])
def test_encoding_equals_double_loop(k):
    rng = np.random.default_rng(k)
    pts = rng.uniform(-1.2, 1.2, size=(2, 17, 3))
    valid = rng.random((2, 17)) < 0.7
    valid[:, 0] = True
    grid = grid_points(k, dtype=torch.float64).numpy()
    delta, idx = bps_encode(torch.tensor(pts), k, torch.tensor(valid), return_indices=True)
    assert delta.shape == (2, k**3, 3) and idx.shape == (2, k**3) and delta.dtype == torch.float64
    for b in range(2):
        for j, g in enumerate(grid):
            best, best_d = -1, np.inf
            for i in range(17):
                if not valid[b, i]:
                    continue
                d = np.sum((pts[b, i] - g) ** 2)
                if d < best_d:
                    best, best_d = i, d
            assert idx[b, j].item() == best
            np.testing.assert_allclose(delta[b, j].numpy(), pts[b, best] - g, rtol=0, atol=1e-15)


def test_invalid_points_are_never_chosen_even_on_a_grid_point():
    k = 4
    grid = grid_points(k)
    pts = torch.zeros(1, 10, 3)
    pts[0, :5] = grid[:5]  # invalid points sitting exactly on basis points
    pts[0, 5:] = torch.tensor([[0.9, 0.9, 0.9]])
    valid = torch.zeros(1, 10, dtype=torch.bool)
    valid[0, 5:] = True
    idx = bps_nearest_indices(pts, k, valid)
    assert idx.min() >= 5


def test_nan_in_invalid_points_is_ignored_but_not_in_valid_ones():
    pts = torch.rand(1, 6, 3)
    pts[0, 2] = float("nan")
    valid = torch.ones(1, 6, dtype=torch.bool)
    valid[0, 2] = False
    delta = bps_encode(pts, 3, valid)
    assert torch.isfinite(delta).all()
    with pytest.raises(ValueError, match="NaN"):
        bps_encode(pts, 3)


def test_cloud_without_valid_points_raises():
    pts = torch.rand(2, 5, 3)
    valid = torch.ones(2, 5, dtype=torch.bool)
    valid[1] = False
    with pytest.raises(ValueError, match="cloud 1 has no valid point"):
        bps_encode(pts, 4, valid)


@pytest.mark.parametrize(
    "points, valid, k",
    [
        (torch.rand(5, 3), None, 4),
        (torch.rand(1, 5, 2), None, 4),
        (torch.zeros(1, 5, 3, dtype=torch.int64), None, 4),
        (torch.rand(1, 0, 3), None, 4),
        (torch.rand(1, 5, 3), torch.ones(1, 4, dtype=torch.bool), 4),
        (torch.rand(1, 5, 3), torch.ones(1, 5), 4),
        (torch.rand(1, 5, 3), None, 0),
        (torch.rand(1, 5, 3), None, 2.5),
    ],
)
def test_bad_inputs_raise_value_error(points, valid, k):
    with pytest.raises(ValueError):
        bps_encode(points, k, valid)


def test_grid_plus_delta_recovers_chosen_points():
    pts = torch.rand(3, 50, 3) * 2 - 1
    delta, idx = bps_encode(pts, 6, return_indices=True)
    chosen = torch.stack([pts[b, idx[b]] for b in range(3)])
    torch.testing.assert_close(grid_points(6)[None] + delta, chosen)


def test_gradcheck_of_the_gather():
    torch.manual_seed(0)
    pts = (torch.rand(2, 7, 3, dtype=torch.float64) * 2 - 1).requires_grad_(True)
    valid = torch.ones(2, 7, dtype=torch.bool)
    valid[1, 3] = False
    assert torch.autograd.gradcheck(lambda p: bps_encode(p, 3, valid), (pts,), eps=1e-6, atol=1e-8)


def test_gradient_reaches_exactly_the_chosen_points():
    pts = (torch.rand(1, 40, 3) * 2 - 1).requires_grad_(True)
    delta, idx = bps_encode(pts, 4, return_indices=True)
    delta.sum().backward()
    counts = torch.bincount(idx[0], minlength=40).float()
    torch.testing.assert_close(pts.grad[0], counts[:, None].expand(40, 3))


def test_grid_points_dtypes_and_fresh_tensors():
    g32, g64, g16 = grid_points(4), grid_points(4, "cpu", torch.float64), grid_points(4, dtype=torch.float16)
    assert (g32.dtype, g64.dtype, g16.dtype) == (torch.float32, torch.float64, torch.float16)
    torch.testing.assert_close(g32.double(), g64, rtol=0, atol=1e-7)
    torch.testing.assert_close(g16.double(), g64, rtol=0, atol=1e-3)
    g32 += 1  # callers may modify what they get without corrupting the cache
    torch.testing.assert_close(grid_points(4).double(), g64, rtol=0, atol=1e-7)


def test_half_precision_takes_the_torch_gather_path_with_the_same_result():
    pts = torch.rand(2, 30, 3) * 2 - 1
    d32, i32 = bps_encode(pts, 4, return_indices=True)
    d16, i16 = bps_encode(pts.half(), 4, return_indices=True)
    assert d16.dtype == torch.float16
    torch.testing.assert_close(d16.float(), d32, rtol=0, atol=2e-3)
    assert (i16 == i32).float().mean() > 0.9  # half rounding may flip near-ties only


def test_search_candidates_are_evenly_spaced_and_keep_small_clouds_whole():
    idx = np.arange(10, 110, dtype=np.int64)  # 100 valid indices
    assert np.array_equal(search_candidates(idx, 0), idx)
    assert np.array_equal(search_candidates(idx, 100), idx) and np.array_equal(search_candidates(idx, 500), idx)
    sub = search_candidates(idx, 5)
    assert np.array_equal(sub, [10, 35, 60, 84, 109])  # first and last kept, even steps of 99/4
    assert len(np.unique(search_candidates(idx, 99))) == 99
    with pytest.raises(ValueError, match="max_points must be >= 0"):
        search_candidates(idx, -1)


@pytest.mark.parametrize("workers", [1, 2])
def test_max_points_equals_a_double_loop_over_the_candidates(workers):
    rng = np.random.default_rng(5)
    k, n, m = 4, 40, 7
    pts = rng.uniform(-1, 1, size=(2, n, 3))
    valid = rng.random((2, n)) < 0.6
    idx = bps_nearest_indices(torch.tensor(pts), k, torch.tensor(valid), workers=workers, max_points=m)
    grid = grid_points(k, dtype=torch.float64).numpy()
    for b in range(2):
        cand = search_candidates(np.flatnonzero(valid[b]), m)
        assert len(cand) == m
        for j, g in enumerate(grid):
            want = cand[np.argmin(((pts[b, cand] - g) ** 2).sum(1))]
            assert idx[b, j].item() == want  # an index into the full cloud, among the candidates
    # Without a valid mask the candidates are spread over all N points.
    full = bps_nearest_indices(torch.tensor(pts), k, None, max_points=m)
    assert set(full[0].tolist()) <= set(search_candidates(np.arange(n), m).tolist())
    # max_points at or above the valid count changes nothing.
    assert torch.equal(bps_nearest_indices(torch.tensor(pts), k, torch.tensor(valid), max_points=n),
                       bps_nearest_indices(torch.tensor(pts), k, torch.tensor(valid)))


def test_gradcheck_with_max_points():
    rng = np.random.default_rng(2)
    pts = torch.tensor(rng.uniform(-1, 1, size=(1, 30, 3)), requires_grad=True)
    assert torch.autograd.gradcheck(lambda p: bps_encode(p, 2, None, max_points=6), (pts,))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_nearest_in_cloud_matches_brute_force_on_views_single_rows_and_ties(dtype):
    rng = np.random.default_rng(11)
    batch = rng.uniform(-1, 1, size=(3, 60, 3)).astype(dtype)
    for k in (1, 3, 8):
        grid = grid_points(k, dtype=torch.float64).numpy()
        for cloud in (batch[1], batch[2, 5:40], batch[0, :1]):  # views into a larger array, one point
            idx = nearest_in_cloud(cloud, k, workers=2)
            d = ((cloud[None].astype(np.float64) - grid[:, None]) ** 2).sum(-1)
            assert idx.shape == (k**3,) and idx.dtype == np.int64
            np.testing.assert_allclose(d[np.arange(k**3), idx], d.min(1), rtol=1e-6, atol=1e-7)
    # Exact ties: two points mirrored about a grid point; either is a right answer.
    tie = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [0.9, 0.9, 0.9]], dtype=dtype)
    g1 = grid_points(1, dtype=torch.float64).numpy()
    assert nearest_in_cloud(tie, 1)[0] in (0, 1) and np.allclose(g1, 0)
