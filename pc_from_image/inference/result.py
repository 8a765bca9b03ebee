"""What one reconstruction gives: the coloured completed cloud, the visible surface, the depth.

Coordinates are in the view object frame (camera axes x right, y down, z forward; origin at
the object's predicted bounding-sphere centre, unit = its radius) unless a method says camera
frame: ``camera = object + result.center``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from pc_from_image.geometry.camera import CenterParams, Intrinsics
from pc_from_image.inference.colors import ColorRule
from pc_from_image.preprocess.prepare import Prepared

FRAMES = ("object", "camera")


@dataclass
class Result:
    """The reconstruction of one photo.

    points (N, 3) float64: the completed cloud; colors (N, 3) uint8: one colour per point
    (inference.colors: visible points their pixel's, hidden ones the nearest visible point's);
    visible (N,) bool: which points took their own pixel's colour; partial (P, 3) float64: the
    visible surface, one point per mask pixel of the S x S crop (row-major), back-projected from
    the predicted depth; partial_colors (P, 3) uint8: those pixels; depth_rel (S, S) float32:
    predicted depth relative to the centre, 0 outside the mask; mask (S, S) bool: the crop's
    mask; center_params: (u_c, v_c) the centre projected in crop pixels and z_c its depth;
    prepared: the network input it came from (crop, K, the photo's mask); color_rule: the rule
    the colours followed; seconds: this photo's share of its batch's inference time.
    """

    points: np.ndarray
    colors: np.ndarray
    visible: np.ndarray
    partial: np.ndarray
    partial_colors: np.ndarray
    depth_rel: np.ndarray
    mask: np.ndarray
    center_params: CenterParams
    prepared: Prepared
    color_rule: ColorRule = ColorRule()
    seconds: float = 0.0

    @property
    def crop_intrinsics(self) -> Intrinsics:
        """K of the S x S crop the network saw (the grid of crop_depth and mask)."""
        return self.prepared.K

    @property
    def intrinsics(self) -> Intrinsics:
        """K of the full-size upright photo (the grid of depth), focal length as resolved."""
        return self.prepared.K_full

    @property
    def center(self) -> np.ndarray:
        """(3,) the object's centre in the photo's camera frame, object units: camera = object + center."""
        return self.center_params.camera_position(self.prepared.K)

    def camera_offset(self, K: Intrinsics | None = None) -> np.ndarray:
        """(3,) the centre in the camera frame for the crop K used (default: this result's crop)."""
        return self.center_params.camera_position(self.prepared.K if K is None else K)

    def camera_depth(self) -> np.ndarray:
        """(S, S) float64 z-depth of the crop in object units (camera z / radius) = z_c + depth_rel; 0 outside the mask."""
        return np.where(self.mask, self.center_params.z_c + self.depth_rel.astype(np.float64), 0.0)

    @property
    def crop_depth(self) -> np.ndarray:
        """(S, S) float64: camera_depth(), the depth in the crop's grid."""
        return self.camera_depth()

    @cached_property
    def depth(self) -> np.ndarray:
        """(H, W) float32 z-depth aligned with the upright photo (object units), 0 off the object.

        The crop depth is resampled at the photo's pixel centres (bilinear, weighted by the crop
        mask so the background's 0 never blends in) inside the photo's mask; a mask pixel whose
        neighbourhood in the crop holds no object pixel stays 0."""
        import cv2

        p = self.prepared
        width, height = p.info.size
        out = np.zeros((height, width), dtype=np.float32)
        bx0, by0, bx1, by1 = p.mask_bbox
        x0, y0, side = p.crop_box
        s = self.mask.shape[0]
        cols = ((np.arange(bx0, bx1, dtype=np.float64) + 0.5 - x0) * s / side - 0.5).astype(np.float32)
        rows = ((np.arange(by0, by1, dtype=np.float64) + 0.5 - y0) * s / side - 0.5).astype(np.float32)
        map_x = np.broadcast_to(cols[None, :], (len(rows), len(cols))).copy()
        map_y = np.broadcast_to(rows[:, None], (len(rows), len(cols))).copy()
        weight = self.mask.astype(np.float32)
        num = cv2.remap((self.camera_depth() * weight).astype(np.float32), map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        den = cv2.remap(weight, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        keep = p.object_mask & (den > 1e-6)
        window = np.zeros_like(num)
        window[keep] = num[keep] / den[keep]
        out[by0:by1, bx0:bx1] = window
        return out

    def photo_mask(self) -> np.ndarray:
        """(H, W) bool: the mask that was used, in the upright photo's grid."""
        return self.prepared.photo_mask()

    def in_frame(self, frame: str = "object") -> tuple[np.ndarray, np.ndarray]:
        """(completed points, partial points) in "object" or "camera" coordinates."""
        if frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
        if frame == "object":
            return self.points, self.partial
        offset = self.center
        return self.points + offset, self.partial + offset

    def save(self, path: str | os.PathLike[str], frame: str = "object", partial: bool = False) -> Path:
        """Write the coloured completed cloud (partial=True: the visible surface) to path, in the
        format its suffix names (.ply, .obj, .npz, .glb; io.clouds), atomically; returns the path."""
        from pc_from_image.io.clouds import save_cloud

        full, part = self.in_frame(frame)
        if partial:
            return save_cloud(path, part, self.partial_colors)
        return save_cloud(path, full, self.colors)
