"""Unit 3D grid basis point set encoding (paper §3.2, eq. 1; Prokudin et al. 2019, "Efficient
learning on point clouds with basis point sets").

Grid. ``grid_points(k)`` are the k^3 cell centres of the cube [-1, 1]^3 split into k cells per axis,
i.e. coordinate ``c_i = -1 + (2 i + 1) / k`` for i = 0..k-1 on every axis. The cube is the box around
the unit bounding sphere of the object frame (origin at the bounding-sphere centre, unit = its radius,
see docs/geometry.md), so every object point lies inside the grid's extent.

Ordering. Row ``j = (ix * k + iy) * k + iz`` holds the point ``(c_ix, c_iy, c_iz)`` (x slowest, z
fastest: ``np.meshgrid(c, c, c, indexing="ij")`` flattened in C order). Hence a per-grid-point tensor
``(B, k^3, C)`` becomes the 3D-CNN volume ``(B, C, k, k, k)`` with axes (D, H, W) = (x, y, z) by
``values.transpose(1, 2).reshape(B, C, k, k, k)`` (``grid_to_volume``) and back by ``volume_to_grid``.

Encoding. ``delta_j = x_{n(j)} - b_j`` with ``n(j) = argmin_i |x_i - b_j|``: the index is found
without gradient, the gather ``x_{n(j)}`` is differentiable, so a loss on the encoding reaches the
input points (end-to-end training through the back-projected depth).

Search (chosen by measurement; first round with scipy's cKDTree as "ours", bench/encoding.py, 2-core Xeon shared with other jobs, load ~2.7,
torch 2 threads, k=32 -> 32768 grid points against N=1024 points, median ms per cloud, methods
interleaved per repeat):

    cloud                   ours   bare cKDTree(points).query(grid)   ours/bare   chunked torch.cdist
    uniform in a cube       11.1   10.2                                1.09        184
    sphere surface          19.1   20.4                                0.94        188
    visible hemisphere      19.5   21.2                                0.92         96
    chair, front-facing     22.5   23.6                                0.95         57
    airplane, front-facing  37.1   47.1                                0.79        189
    lamp, front-facing      18.1   19.7                                0.92        186

A KD-tree on the N input points queried by the fixed grid wins: the cdist brute force touches all
33.5 M pairs. A voxel/octree trick (query only the corners of grid blocks and fill a block when all
eight corners share one nearest point, exact because Voronoi cells are convex) saved under 10 % of
the queries and was slower; so was a coarse-to-fine pass giving per-bucket distance upper bounds.
Far-away grid points are the expensive queries (thin, flat clouds like the airplane's wings).

The tree is point-cloud-utils' nanoflann KD-tree (``k_nearest_neighbors``), searched in the cloud's
own precision (the grid coordinates are exact in float32). On the partial clouds the shipped model
back-projects from the example photos (546 to 5 080 points), one thread, the two interleaved:
scipy's cKDTree (32-point sliding-midpoint leaves, the best of its settings) 51.2 ms per cloud,
nanoflann 21.2 ms, with identical indices on all 32 768 grid points of every cloud
(`bench/search_partial_clouds.py 1`, the 2-core machine shared with a training run).
Ties (equidistant points) go to whichever point nanoflann reports; tests compare distances.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch

GRID_EXTENT = (-1.0, 1.0)
"""The grid spans this interval on every axis (the box around the object frame's unit sphere)."""



def grid_coordinates(k: int) -> np.ndarray:
    """k -> (k,) float64 cell centres of [-1, 1] split into k cells: -1 + (2 i + 1) / k."""
    if not isinstance(k, (int, np.integer)) or isinstance(k, bool) or k < 1:
        raise ValueError(f"grid size k must be a positive integer, got {k!r}")
    lo, hi = GRID_EXTENT
    return lo + (np.arange(k, dtype=np.float64) + 0.5) * ((hi - lo) / k)


@lru_cache(maxsize=8)
def _grid_np(k: int) -> np.ndarray:
    c = grid_coordinates(k)
    grid = np.stack(np.meshgrid(c, c, c, indexing="ij"), axis=-1).reshape(-1, 3)
    grid = np.ascontiguousarray(grid)
    grid.setflags(write=False)  # cached and shared: nobody may modify it
    return grid


@lru_cache(maxsize=16)
def _grid_np_as(k: int, dtype: np.dtype) -> np.ndarray:
    grid = _grid_np(k).astype(dtype)
    grid.setflags(write=False)
    return grid


_NP_DTYPES = {torch.float32: np.float32, torch.float64: np.float64}


def grid_points(k: int, device: torch.device | str | None = None, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """k -> (k^3, 3) grid basis points, row (ix * k + iy) * k + iz = (c_ix, c_iy, c_iz). A fresh tensor."""
    np_dtype = _NP_DTYPES.get(dtype)
    if np_dtype is not None:  # numpy copy + from_numpy: no multi-threaded torch conversion (see _GatherMinusGrid)
        return torch.from_numpy(_grid_np_as(k, np_dtype).copy()).to(device)
    return torch.tensor(_grid_np(k), device=device, dtype=dtype)


def grid_to_volume(values: torch.Tensor, k: int) -> torch.Tensor:
    """values: (B, k^3, C) per grid point -> (B, C, k, k, k) volume with axes (x, y, z)."""
    if values.dim() != 3 or values.shape[1] != k**3:
        raise ValueError(f"values must be (B, k^3={k**3}, C), got {tuple(values.shape)}")
    b, _, c = values.shape
    return values.transpose(1, 2).reshape(b, c, k, k, k)


def volume_to_grid(volume: torch.Tensor) -> torch.Tensor:
    """volume: (B, C, k, k, k) with axes (x, y, z) -> (B, k^3, C) in grid_points order."""
    if volume.dim() != 5 or not (volume.shape[2] == volume.shape[3] == volume.shape[4]):
        raise ValueError(f"volume must be (B, C, k, k, k), got {tuple(volume.shape)}")
    b, c = volume.shape[:2]
    return volume.reshape(b, c, -1).transpose(1, 2)


def _check_points(points: torch.Tensor, valid: torch.Tensor | None) -> None:
    if not isinstance(points, torch.Tensor) or points.dim() != 3 or points.shape[2] != 3:
        shape = tuple(points.shape) if isinstance(points, torch.Tensor) else type(points).__name__
        raise ValueError(f"points must be a (B, N, 3) tensor, got {shape}")
    if not points.is_floating_point():
        raise ValueError(f"points must be floating point, got {points.dtype}")
    if points.shape[1] == 0:
        raise ValueError("points has N=0 points per cloud; every cloud needs at least one valid point")
    if valid is not None:
        if not isinstance(valid, torch.Tensor) or valid.dtype != torch.bool or tuple(valid.shape) != tuple(points.shape[:2]):
            got = (tuple(valid.shape), valid.dtype) if isinstance(valid, torch.Tensor) else type(valid).__name__
            raise ValueError(f"valid must be a bool tensor of shape {tuple(points.shape[:2])}, got {got}")


def search_candidates(valid_index: np.ndarray, max_points: int) -> np.ndarray:
    """At most max_points evenly spaced entries of valid_index (all of them when max_points is 0).

    valid_index: (V,) int64 indices of a cloud's valid points, in pixel (raster) order, so evenly
    spaced entries cover the whole silhouette. Returns (min(V, max_points),) int64, sorted.
    """
    if max_points < 0:
        raise ValueError(f"max_points must be >= 0 (0 = all points), got {max_points}")
    n = valid_index.size
    if max_points == 0 or n <= max_points:
        return valid_index
    return valid_index[np.linspace(0, n - 1, max_points).round().astype(np.int64)]


def nearest_in_cloud(cloud: np.ndarray, k: int, workers: int = 1) -> np.ndarray:
    """Index of the nearest cloud point of every grid point: cloud (N, 3) float -> (k^3,) int64.

    Searched in float64 for float64 clouds, else in float32 (half precision is widened).
    workers: search threads (1 = in the calling thread).
    """
    import point_cloud_utils as pcu  # imported on first use: it is not needed for `pcfi --help`

    dtype = np.float64 if cloud.dtype == np.float64 else np.float32
    # A fresh array that owns its memory: point-cloud-utils 0.34 crashes on a view into a larger array.
    data = np.array(cloud, dtype=dtype, order="C", copy=True)
    grid = _grid_np_as(k, np.dtype(dtype))
    if grid.shape[0] == 1:
        # point-cloud-utils 0.34 answers a one-row query with a wrong index (a 0-d result); two rows are right.
        grid = np.repeat(grid, 2, axis=0)
    _, idx = pcu.k_nearest_neighbors(grid, data, 1, num_threads=0 if workers <= 1 else int(workers))
    return np.asarray(idx, dtype=np.int64).reshape(-1)[: k**3]


def bps_nearest_indices(
    points: torch.Tensor, k: int = 32, valid: torch.Tensor | None = None, workers: int | None = None, max_points: int = 0
) -> torch.Tensor:
    """Nearest input point of every grid point, without gradient.

    points: (B, N, 3) in the object frame; valid: (B, N) bool or None (all valid); invalid points are
    never chosen. max_points > 0 searches only that many evenly spaced valid points of each cloud
    (search_candidates: the query cost grows with the cloud, and a 128^2 depth map back-projects to
    up to ~5 000 points). workers: threads of the KD-tree query; None = torch's intra-op thread count.
    Returns (B, k^3) int64 indices into N, on points.device. Ties go to whichever point the
    KD-tree (nearest_in_cloud) reports. Raises ValueError for a cloud with no valid point or a non-finite
    valid coordinate.
    """
    _check_points(points, valid)
    if workers is None:
        workers = torch.get_num_threads()
    pts = points.detach().to("cpu").numpy()
    vmask = None if valid is None else valid.detach().to("cpu").numpy()
    out = np.empty((pts.shape[0], _grid_np(k).shape[0]), dtype=np.int64)
    for b in range(pts.shape[0]):
        if vmask is None and not max_points:
            cloud, keep = pts[b], None
        else:
            keep = np.flatnonzero(vmask[b]) if vmask is not None else np.arange(pts.shape[1])
            if keep.size == 0:
                raise ValueError(f"cloud {b} has no valid point; bps_encode needs at least one per cloud")
            keep = search_candidates(keep, max_points)
            cloud = pts[b][keep]
        if not np.isfinite(cloud).all():
            raise ValueError(f"cloud {b} has a NaN or inf coordinate among its valid points")
        idx = nearest_in_cloud(cloud, k, workers)
        out[b] = idx if keep is None else keep[idx]
    return torch.from_numpy(out).to(points.device)


class _GatherMinusGrid(torch.autograd.Function):
    """CPU forward in numpy: points[b, idx] - grid. Tiny torch ops on CPU pay an OpenMP wake-up of
    several ms each when the cores are shared (measured 7 ms per op at load 4 on 2 cores, against
    0.1 ms single-threaded), so the forward stays in numpy; backward is one scatter-add."""

    @staticmethod
    def forward(ctx, points: torch.Tensor, idx: torch.Tensor, k: int) -> torch.Tensor:
        pts = points.detach().numpy()
        ind = idx.numpy()
        grid = _grid_np_as(k, pts.dtype)
        delta = np.take_along_axis(pts, ind[..., None], axis=1)
        delta -= grid
        ctx.save_for_backward(idx)
        ctx.n_points = points.shape[1]
        return torch.from_numpy(delta)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (idx,) = ctx.saved_tensors
        out = torch.zeros(grad.shape[0], ctx.n_points, 3, dtype=grad.dtype, device=grad.device)
        out.scatter_add_(1, idx.unsqueeze(-1).expand(-1, -1, 3), grad)
        return out, None, None


def bps_encode(
    points: torch.Tensor,
    k: int = 32,
    valid: torch.Tensor | None = None,
    *,
    return_indices: bool = False,
    workers: int | None = None,
    max_points: int = 0,
) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    """Grid BPS encoding (paper eq. 1): delta_j = nearest input point - b_j.

    points: (B, N, 3); valid: (B, N) bool or None. Returns delta (B, k^3, 3) in points' dtype and
    device, differentiable w.r.t. points (gather), and with return_indices also the (B, k^3) int64
    nearest-point indices. grid_points(k) + delta recovers the chosen input points up to float rounding.
    workers, max_points: as in bps_nearest_indices.
    """
    idx = bps_nearest_indices(points, k, valid, workers=workers, max_points=max_points)
    if points.device.type == "cpu" and points.dtype in (torch.float32, torch.float64):
        delta = _GatherMinusGrid.apply(points, idx, k)
    else:
        nearest = torch.gather(points, 1, idx.unsqueeze(-1).expand(-1, -1, 3))
        delta = nearest - grid_points(k, points.device, points.dtype)
    return (delta, idx) if return_indices else delta
