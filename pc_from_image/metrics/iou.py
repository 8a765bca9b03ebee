"""Voxel IoU of two point clouds, GAL's protocol (Jiang et al. 2018, "GAL: Geometric adversarial loss
for single-view 3D-object reconstruction"; paper eq. 6).

The cube [lo, hi]^3 is split into R^3 voxels (R = 32) of side v = (hi - lo) / R. Every point carries a
cube of side v (one voxel) centred on it; the occupancy of a voxel is the largest overlap volume ratio
(overlap / v^3) of any point cube with it, so it lies in [0, 1]. With u = (p - lo) / v in voxel units,
the overlap of a point cube with voxel i along one axis is max(0, 1 - |u - (i + 1/2)|), so a point cube
touches at most 2 voxels per axis and at most 8 voxels in all: exactly 1 for a point at a voxel centre,
8 for a point at a voxel corner. IoU = #(occ_gt > 0 and occ_pred > 0) / #(occ_gt > 0 or occ_pred > 0).

Overlaps thinner than ``OVERLAP_TOL`` voxel along an axis count as zero, so a point meant to sit on a
voxel centre does not leak into its neighbours through float rounding. Parts of point cubes outside
the grid are ignored. The grid bounds come from the normalisation protocol (metrics.normalize):
[-1, 1]^3 for `object` (the box around the unit bounding sphere), [-0.5, 0.5]^3 for `pix3d`.
"""

from __future__ import annotations

import numpy as np

from pc_from_image.metrics.validation import as_cloud

OVERLAP_TOL = 1e-6
"""Per-axis overlaps below this many voxels are treated as no overlap (float-rounding guard)."""


def voxel_occupancy(points, lo: float = -1.0, hi: float = 1.0, resolution: int = 32) -> np.ndarray:
    """points: (N, 3) -> (R, R, R) float64 occupancy in [0, 1], index [ix, iy, iz] along (x, y, z)."""
    pts = as_cloud("points", points)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"grid bounds must satisfy lo < hi, got lo={lo}, hi={hi}")
    if not isinstance(resolution, (int, np.integer)) or resolution < 1:
        raise ValueError(f"resolution must be a positive integer, got {resolution!r}")
    r = int(resolution)
    u = (pts - lo) * (r / (hi - lo))  # (N, 3) voxel units
    first = np.floor(u - 0.5).astype(np.int64)  # lower of the two voxels each axis may touch
    occ = np.zeros(r**3, dtype=np.float64)
    for corner in range(8):
        offs = np.array([(corner >> 2) & 1, (corner >> 1) & 1, corner & 1], dtype=np.int64)
        idx = first + offs  # (N, 3)
        overlap = 1.0 - np.abs(u - (idx + 0.5))
        overlap[overlap < OVERLAP_TOL] = 0.0
        inside = np.all((idx >= 0) & (idx < r), axis=1) & np.all(overlap > 0, axis=1)
        if not inside.any():
            continue
        ratio = np.prod(overlap[inside], axis=1)
        flat = (idx[inside, 0] * r + idx[inside, 1]) * r + idx[inside, 2]
        np.maximum.at(occ, flat, ratio)
    return occ.reshape(r, r, r)


def voxel_iou(pred, gt, lo: float = -1.0, hi: float = 1.0, resolution: int = 32) -> float:
    """pred: (N, 3), gt: (M, 3) -> IoU in [0, 1] of the occupied voxels (occupancy > 0) on [lo, hi]^3."""
    occ_p = voxel_occupancy(pred, lo, hi, resolution) > 0
    occ_g = voxel_occupancy(gt, lo, hi, resolution) > 0
    union = np.count_nonzero(occ_p | occ_g)
    if union == 0:
        raise ValueError(f"neither cloud overlaps the IoU grid [{lo}, {hi}]^3; check the normalisation protocol")
    return float(np.count_nonzero(occ_p & occ_g) / union)
