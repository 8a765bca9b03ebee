"""Square crops around an object and resampling that carries the intrinsics exactly.

Boxes are integer pixel windows (x0, y0, size) = [x0, x0+size) x [y0, y0+size) in pixel
indices, which are also their edges in continuous pixel coordinates. A box may leave the
image; the part outside is filled with zeros. Resizing a size x size window to S x S maps
continuous coordinates by X_dst = X_src * S / size, which is what OpenCV's resize does for
INTER_LINEAR / INTER_CUBIC / INTER_AREA (x_src = (x_dst + 0.5) * scale - 0.5 in index
coordinates) and INTER_NEAREST_EXACT, but not INTER_NEAREST (it samples floor(x_dst * scale),
half a source pixel off), so "nearest" here means INTER_NEAREST_EXACT.
"""

from __future__ import annotations

import math

import numpy as np

from pc_from_image.geometry.camera import Intrinsics

INTERPOLATIONS = ("nearest", "linear", "cubic", "area")

# One margin for both sides of the pipeline: synthetic views are rendered as exactly the crop
# that preprocessing takes of a photo, so the network sees the same framing in training and use.
DEFAULT_CROP_MARGIN = 0.1


def mask_bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    """Tight box (x0, y0, x1, y1), ends exclusive, of the nonzero pixels of mask (H, W)."""
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"mask must be (H, W), got shape {mask.shape}")
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        raise ValueError("mask is empty: no object pixel to crop around")
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def square_crop_box(
    mask_bbox: tuple[int, int, int, int], image_w: int, image_h: int, margin: float
) -> tuple[int, int, int]:
    """Square (x0, y0, size) centred on mask_bbox (x0, y0, x1, y1; ends exclusive).

    size = ceil(L * (1 + 2 * margin)) with L the bbox's longer side: margin is the fraction
    of L left free on each side of the longer axis. The square contains the bbox; it is
    centred to within one pixel and may extend past the image (the caller pads).
    """
    if len(mask_bbox) != 4:
        raise ValueError(f"mask_bbox must be (x0, y0, x1, y1), got {mask_bbox!r}")
    bx0, by0, bx1, by1 = (int(v) for v in mask_bbox)
    if image_w <= 0 or image_h <= 0:
        raise ValueError(f"image size must be positive, got {image_w}x{image_h}")
    if not (0 <= bx0 < bx1 <= image_w and 0 <= by0 < by1 <= image_h):
        raise ValueError(
            f"mask_bbox {mask_bbox!r} must be non-empty and inside the {image_w}x{image_h} image"
        )
    if not (math.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be finite and >= 0, got {margin!r}")
    longest = max(bx1 - bx0, by1 - by0)
    size = int(math.ceil(longest * (1.0 + 2.0 * margin) - 1e-9))
    x0 = int(math.floor((bx0 + bx1 - size) / 2.0))
    y0 = int(math.floor((by0 + by1 - size) / 2.0))
    # Flooring can leave the far edge one pixel short of the bbox; grow instead of shifting.
    size = max(size, bx1 - x0, by1 - y0)
    return x0, y0, size


def crop_box_with_padding(image: np.ndarray, box: tuple[int, int, int]) -> np.ndarray:
    """The size x size window of image (H, W[, C]) at box, zeros where it leaves the image."""
    import cv2

    x0, y0, size = (int(v) for v in box)
    h, w = image.shape[:2]
    sx0, sy0 = max(x0, 0), max(y0, 0)
    sx1, sy1 = min(x0 + size, w), min(y0 + size, h)
    if sx0 >= sx1 or sy0 >= sy1:
        return np.zeros((size, size) + image.shape[2:], dtype=image.dtype)
    inside = np.ascontiguousarray(image[sy0:sy1, sx0:sx1])
    top, left = sy0 - y0, sx0 - x0
    bottom, right = (y0 + size) - sy1, (x0 + size) - sx1
    if top == left == bottom == right == 0:
        return inside
    if image.ndim == 3 and image.shape[2] > 4:
        # copyMakeBorder's scalar value covers at most 4 channels.
        out = np.zeros((size, size) + image.shape[2:], dtype=image.dtype)
        out[top : top + inside.shape[0], left : left + inside.shape[1]] = inside
        return out
    out = cv2.copyMakeBorder(inside, top, bottom, left, right, cv2.BORDER_CONSTANT, value=0)
    return out.reshape((size, size) + image.shape[2:])


def crop_and_resize(
    image: np.ndarray,
    K: Intrinsics,
    box: tuple[int, int, int],
    out_size: int,
    interpolation: str | None = None,
) -> tuple[np.ndarray, Intrinsics]:
    """Crop the square box (zero padding outside the image) and resize it to out_size x out_size.

    image: (H, W) or (H, W, C) of the size K describes; bool masks are resampled as uint8
    and returned as bool. interpolation: "nearest" (INTER_NEAREST_EXACT), "linear", "cubic",
    "area", or None = "nearest" for bool, "area" when shrinking, "linear" when enlarging.
    Returns (out (S, S[, C]) of image's dtype, K of the output).
    """
    import cv2

    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise ValueError(f"image must be (H, W) or (H, W, C), got shape {image.shape}")
    if (image.shape[1], image.shape[0]) != (K.width, K.height):
        raise ValueError(f"image is {image.shape[1]}x{image.shape[0]} but K is for {K.width}x{K.height}")
    if len(box) != 3 or int(box[2]) <= 0:
        raise ValueError(f"box must be (x0, y0, size) with size > 0, got {box!r}")
    if int(out_size) <= 0:
        raise ValueError(f"out_size must be positive, got {out_size!r}")
    x0, y0, size = (int(v) for v in box)
    out_size = int(out_size)
    is_bool = image.dtype == np.bool_
    if interpolation is None:
        interpolation = "nearest" if is_bool else ("area" if out_size < size else "linear")
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")
    if is_bool and interpolation != "nearest":
        raise ValueError(f"bool masks can only be resized with 'nearest', got {interpolation!r}")
    flag = {
        "nearest": cv2.INTER_NEAREST_EXACT,
        "linear": cv2.INTER_LINEAR,
        "cubic": cv2.INTER_CUBIC,
        "area": cv2.INTER_AREA,
    }[interpolation]
    src = image.astype(np.uint8) if is_bool else image
    window = crop_box_with_padding(src, (x0, y0, size))
    if size == out_size:
        out = window.copy()
    else:
        out = cv2.resize(window, (out_size, out_size), interpolation=flag)
        out = out.reshape((out_size, out_size) + image.shape[2:])
    new_K = K.crop(x0, y0, size, size).resize(out_size, out_size)
    return (out.astype(bool) if is_bool else out), new_K
