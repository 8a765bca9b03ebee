"""The input a model sees from a real photo: a square around the mask's bbox, resized to S x S,
with the intrinsics carried exactly (geometry.crop)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN, INTERPOLATIONS, crop_and_resize, mask_bbox, square_crop_box


@dataclass(frozen=True)
class CropConfig:
    """Square crop around the object's mask."""

    size: int = 128  # output side S in pixels
    margin: float = DEFAULT_CROP_MARGIN  # free border on each side, as a fraction of the mask bbox's longer side
    interpolation: str | None = None  # image resampling; None = "area" when shrinking, "linear" when enlarging

    def __post_init__(self) -> None:
        if isinstance(self.size, bool) or not isinstance(self.size, int) or self.size < 8:
            raise ValueError(f"size must be an integer >= 8, got {self.size!r}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be finite and >= 0, got {self.margin!r}")
        if self.interpolation is not None and self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be None or one of {INTERPOLATIONS}, got {self.interpolation!r}")


@dataclass(frozen=True)
class CroppedView:
    """rgb (S, S, 3) uint8; mask (S, S) bool; K of the crop; box (x0, y0, size) in the source image;
    bbox (x0, y0, x1, y1) of the source mask (ends exclusive)."""

    rgb: np.ndarray
    mask: np.ndarray
    K: Intrinsics
    box: tuple[int, int, int]
    bbox: tuple[int, int, int, int]


def crop_to_mask(rgb: np.ndarray, mask: np.ndarray, K: Intrinsics, cfg: CropConfig) -> CroppedView:
    """rgb (H, W, 3) uint8 and mask (H, W) bool of the image K describes -> the S x S crop.

    The window may leave the image (zero padding). Raises ValueError for an empty mask or
    mismatched sizes.
    """
    rgb = np.asarray(rgb)
    mask = np.asarray(mask)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    if mask.shape != rgb.shape[:2] or mask.dtype != np.bool_:
        raise ValueError(f"mask must be a bool (H, W) array of the image's size {rgb.shape[:2]}, got {mask.shape} {mask.dtype}")
    bbox = mask_bbox(mask)
    box = square_crop_box(bbox, K.width, K.height, cfg.margin)
    out_rgb, K_out = crop_and_resize(rgb, K, box, cfg.size, cfg.interpolation)
    out_mask, _ = crop_and_resize(mask, K, box, cfg.size)
    return CroppedView(out_rgb, out_mask, K_out, box, bbox)


def view_tensors(view: CroppedView) -> dict:
    """The torch fields every adapter item shares: image (3, S, S) float32 in [0, 1], mask (1, S, S)
    bool, K (4,) float32 [fx, fy, cx, cy] of the crop, crop_box (3,) int64 (x0, y0, size)."""
    import torch

    return {
        "image": torch.from_numpy(view.rgb).permute(2, 0, 1).to(torch.float32).div_(255.0),
        "mask": torch.from_numpy(view.mask.copy())[None],
        "K": torch.from_numpy(view.K.as_vector().astype(np.float32)),
        "crop_box": torch.tensor(view.box, dtype=torch.int64),
    }
