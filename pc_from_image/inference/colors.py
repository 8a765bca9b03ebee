"""A colour for every completed point (docs/reconstruct.md, "Colours").

The rule: a completed point is *visible* when it projects (through the crop's K) into a mask
pixel of the crop and lies at most ``ColorRule.depth_tolerance`` object radii behind the
predicted depth of that pixel; it takes that pixel's colour. Every other point is *hidden* (the
back and the sides the photo does not show) and takes the colour of the nearest point of the
visible surface, i.e. of the partial cloud, whose points are the mask pixels back-projected
from the predicted depth and carry their pixel's colour.

Pixel (u, v) covers [u, u + 1) x [v, v + 1) in continuous coordinates, so the pixel of a
projection is (floor(u), floor(v)), the convention of geometry.camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pc_from_image.geometry.camera import Intrinsics


@dataclass(frozen=True)
class ColorRule:
    """How completed points are coloured (module docstring)."""

    depth_tolerance: float = 0.1  # object radii a point may lie behind its pixel's predicted depth and still be visible

    def __post_init__(self) -> None:
        if not (math.isfinite(self.depth_tolerance) and self.depth_tolerance >= 0):
            raise ValueError(f"depth_tolerance must be finite and >= 0, got {self.depth_tolerance!r}")


def project_to_pixels(points_cam: np.ndarray, K: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) camera-frame points -> ((N, 2) int64 pixel (col, row), (N,) bool in front of the camera).

    Points at or behind the camera plane get pixel (-1, -1)."""
    p = np.asarray(points_cam, dtype=np.float64)
    z = p[:, 2]
    front = z > 1e-9
    safe = np.where(front, z, 1.0)
    u = K.fx * p[:, 0] / safe + K.cx
    v = K.fy * p[:, 1] / safe + K.cy
    pix = np.stack([np.floor(u), np.floor(v)], axis=1)
    pix = np.where(front[:, None] & np.isfinite(pix), pix, -1.0)
    return np.clip(pix, -1, np.iinfo(np.int32).max).astype(np.int64), front


def visible_mask(points_cam: np.ndarray, K: Intrinsics, mask: np.ndarray, depth: np.ndarray, rule: ColorRule) -> tuple[np.ndarray, np.ndarray]:
    """((N,) bool visible, (N, 2) int64 pixel (col, row)) of camera-frame points against the crop.

    mask (S, S) bool; depth (S, S) camera z-depth of the crop in object units (0 outside the mask)."""
    h, w = mask.shape
    pix, front = project_to_pixels(points_cam, K)
    col, row = pix[:, 0], pix[:, 1]
    inside = front & (col >= 0) & (col < w) & (row >= 0) & (row < h)
    visible = np.zeros(len(pix), dtype=bool)
    ci, ri = col[inside], row[inside]
    z = np.asarray(points_cam, dtype=np.float64)[inside, 2]
    visible[inside] = mask[ri, ci] & (z <= depth[ri, ci] + rule.depth_tolerance)
    return visible, pix


def nearest_indices(queries: np.ndarray, cloud: np.ndarray) -> np.ndarray:
    """(Q,) int64 index of the nearest cloud point (C, 3) of every query (Q, 3); C >= 1."""
    import point_cloud_utils as pcu  # already loaded by the network's grid encoding

    if len(queries) == 0:
        return np.zeros(0, dtype=np.int64)
    # Fresh C-ordered float64 copies, and at least two query rows: point-cloud-utils 0.34 crashes on
    # views into larger arrays and answers a one-row query with a wrong index.
    q = np.array(queries, dtype=np.float64, order="C", copy=True)
    c = np.array(cloud, dtype=np.float64, order="C", copy=True)
    n = len(q)
    if n == 1:
        q = np.repeat(q, 2, axis=0)
    _, idx = pcu.k_nearest_neighbors(q, c, 1)
    return np.asarray(idx, dtype=np.int64).reshape(-1)[:n]


def point_colors(
    points_cam: np.ndarray,
    K: Intrinsics,
    rgb: np.ndarray,
    mask: np.ndarray,
    depth: np.ndarray,
    partial_cam: np.ndarray,
    partial_colors: np.ndarray,
    rule: ColorRule = ColorRule(),
) -> tuple[np.ndarray, np.ndarray]:
    """((N, 3) uint8 colours, (N,) bool visible) of the completed points (module docstring).

    points_cam (N, 3) and partial_cam (P, 3), P >= 1: camera frame, object units; rgb (S, S, 3)
    uint8 crop; mask (S, S) bool; depth (S, S) camera z-depth; partial_colors (P, 3) uint8.
    """
    if len(partial_cam) == 0 or len(partial_cam) != len(partial_colors):
        raise ValueError(f"need a non-empty partial cloud with one colour per point, got {len(partial_cam)} points, {len(partial_colors)} colours")
    visible, pix = visible_mask(points_cam, K, mask, depth, rule)
    colors = np.empty((len(points_cam), 3), dtype=np.uint8)
    colors[visible] = rgb[pix[visible, 1], pix[visible, 0]]
    hidden = ~visible
    colors[hidden] = np.asarray(partial_colors, dtype=np.uint8)[nearest_indices(np.asarray(points_cam)[hidden], partial_cam)]
    return colors, visible
