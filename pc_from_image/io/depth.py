"""Depth maps as 16-bit PNGs that carry their own metric scale, and colour previews.

Encoding (written by Pillow, readable by any PNG reader as uint16):

    depth = offset + value * scale      for value in 1..65535
    value = 0                           no depth (background, masked or non-finite)

``scale`` and ``offset`` are stored in the PNG itself as tEXt chunks ``pcfi:depth_scale``
and ``pcfi:depth_offset`` (Python ``repr`` of the float64, so they round-trip exactly).
With ``scale=None`` the range of the valid depths is spread over 1..65535, so the
quantisation error is at most ``scale / 2 = (max - min) / 131068``. With an explicit
``scale`` (and ``offset=0`` by default) the file follows the common "depth in units of
``scale``" convention, e.g. ``scale=0.001`` is millimetres for depth in metres.

Which pixels are valid: ``mask & isfinite(depth)`` when a mask is given (any sign allowed,
e.g. relative depth); without a mask, ``isfinite(depth) & (depth > 0)``, the usual
convention of rendered and sensor depth maps (0, inf or NaN = no depth).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pc_from_image.io.atomic import atomic_path, atomic_write_bytes
from pc_from_image.io.errors import DepthFileError

DEPTH_SCALE_KEY = "pcfi:depth_scale"
DEPTH_OFFSET_KEY = "pcfi:depth_offset"
DEPTH_ENCODING_KEY = "pcfi:depth_encoding"
DEPTH_ENCODING_TEXT = "depth = offset + value * scale; value 0 = no depth"
MAX_VALUE = 65535


def depth_valid(depth: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Valid pixels of a depth map.

    depth: (H, W) float. mask: None or (H, W) bool-like.
    Returns (H, W) bool: mask & finite if a mask is given, else finite & depth > 0.
    """
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"depth must have shape (H, W), got {d.shape}")
    finite = np.isfinite(d)
    if mask is None:
        with np.errstate(invalid="ignore"):
            return finite & (d > 0)
    m = np.asarray(mask)
    if m.shape != d.shape:
        raise ValueError(f"mask shape {m.shape} does not match depth shape {d.shape}")
    return finite & m.astype(bool)


def encode_depth(
    depth: np.ndarray,
    mask: np.ndarray | None = None,
    scale: float | None = None,
    offset: float | None = None,
) -> tuple[np.ndarray, float, float]:
    """Quantise depth to 16 bits.

    depth: (H, W) float. mask: None or (H, W) bool (see ``depth_valid``).
    scale, offset: None picks them from the valid range (offset then defaults to
    ``min - scale`` so the nearest depth is value 1); an explicit scale uses offset 0
    unless one is given.
    Returns (values (H, W) uint16 with 0 at invalid pixels, scale, offset).
    Raises ValueError if a valid depth does not map into 1..65535.
    """
    d = np.asarray(depth, dtype=np.float64)
    valid = depth_valid(d, mask)
    values = np.zeros(d.shape, dtype=np.uint16)
    vals = d[valid]
    if scale is None:
        if offset is not None:
            raise ValueError("offset= needs an explicit scale=; pass both or neither")
        if vals.size == 0:
            return values, 1.0, 0.0
        lo, hi = float(vals.min()), float(vals.max())
        scale = (hi - lo) / (MAX_VALUE - 1) if hi > lo else 1.0
        offset = lo - scale
    else:
        scale = float(scale)
        offset = 0.0 if offset is None else float(offset)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and positive, got {scale}")
        if not np.isfinite(offset):
            raise ValueError(f"offset must be finite, got {offset}")
    q = np.round((vals - offset) / scale)
    if q.size and (q.min() < 1 or q.max() > MAX_VALUE):
        raise ValueError(
            f"valid depths in [{vals.min():.6g}, {vals.max():.6g}] map to values [{q.min():.0f}, {q.max():.0f}] "
            f"with scale={scale:.6g}, offset={offset:.6g}, outside 1..{MAX_VALUE}; "
            "pass a larger scale, a suitable offset, or scale=None to fit the range"
        )
    values[valid] = q.astype(np.uint16)
    return values, float(scale), float(offset)


def decode_depth(values: np.ndarray, scale: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``encode_depth``.

    values: (H, W) integer 0..65535. Returns (depth (H, W) float64 with 0 where invalid,
    valid (H, W) bool = values > 0).
    """
    v = np.asarray(values)
    if v.ndim != 2:
        raise ValueError(f"values must have shape (H, W), got {v.shape}")
    valid = v > 0
    depth = np.where(valid, offset + v.astype(np.float64) * scale, 0.0)
    return depth, valid


def _check_png_suffix(path: str | os.PathLike[str]) -> None:
    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"depth images are PNG files; {path} should end in .png")


def save_depth_png(
    path: str | os.PathLike[str],
    depth: np.ndarray,
    mask: np.ndarray | None = None,
    scale: float | None = None,
    offset: float | None = None,
) -> Path:
    """Write depth (H, W) as a 16-bit PNG with its scale and offset stored in the file (atomic).

    mask: None or (H, W) bool. scale/offset: see ``encode_depth``. Returns the path.
    """
    from PIL import Image, PngImagePlugin

    _check_png_suffix(path)
    values, scale, offset = encode_depth(depth, mask, scale, offset)
    info = PngImagePlugin.PngInfo()
    info.add_text(DEPTH_SCALE_KEY, repr(scale))
    info.add_text(DEPTH_OFFSET_KEY, repr(offset))
    info.add_text(DEPTH_ENCODING_KEY, DEPTH_ENCODING_TEXT)
    with atomic_path(path) as tmp:
        Image.fromarray(values).save(tmp, format="PNG", pnginfo=info)
    return Path(path)


def load_depth_png(
    path: str | os.PathLike[str],
    scale: float | None = None,
    offset: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Read a 16-bit depth PNG -> (depth (H, W) float64, 0 where invalid; valid (H, W) bool).

    scale/offset: override the values stored in the file; needed for depth PNGs written by
    other tools (offset then defaults to 0). Raises DepthFileError (a ValueError) with a
    one-line '<file>: <reason>; <fix>' message.
    """
    from PIL import Image, UnidentifiedImageError

    p = Path(path)
    if not p.is_file():
        reason = "is a directory, not a PNG file" if p.is_dir() else "no such file"
        raise DepthFileError(p, reason, "check the path")
    try:
        with Image.open(p) as im:
            im.load()
            fmt, mode, text = im.format, im.mode, dict(getattr(im, "text", {}) or {})
            values = np.array(im)
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise DepthFileError(p, f"cannot be read as an image ({exc})", "write it with save_depth_png") from exc
    if fmt != "PNG" or not (mode.startswith("I;16") or mode == "I") or values.ndim != 2:
        raise DepthFileError(
            p, f"is a {fmt} image of mode {mode}, not a 16-bit single-channel PNG", "write it with save_depth_png"
        )
    if values.size and (values.min() < 0 or values.max() > MAX_VALUE):
        raise DepthFileError(p, f"holds values outside 0..{MAX_VALUE}", "write it with save_depth_png")
    if scale is None:
        if DEPTH_SCALE_KEY not in text:
            raise DepthFileError(
                p,
                f"has no '{DEPTH_SCALE_KEY}' text chunk, so its metric scale is unknown",
                "pass scale= (and offset=) for depth PNGs written by other tools",
            )
        scale = _parse_float(p, text, DEPTH_SCALE_KEY)
        if offset is None:
            offset = _parse_float(p, text, DEPTH_OFFSET_KEY) if DEPTH_OFFSET_KEY in text else 0.0
    offset = 0.0 if offset is None else float(offset)
    if not (np.isfinite(scale) and scale > 0) or not np.isfinite(offset):
        raise DepthFileError(p, f"scale {scale} / offset {offset} are not usable", "scale must be > 0, both finite")
    return decode_depth(values, float(scale), offset)


def _parse_float(p: Path, text: dict, key: str) -> float:
    try:
        return float(text[key])
    except ValueError as exc:
        raise DepthFileError(p, f"'{key}' is {text[key]!r}, not a number", "write it with save_depth_png") from exc


def save_depth_preview(
    path: str | os.PathLike[str],
    depth: np.ndarray,
    mask: np.ndarray | None = None,
    colormap: int | None = None,
) -> Path:
    """Write an 8-bit colour-mapped PNG of depth (H, W) for people to look at (atomic).

    Near = warm end of the colormap (default OpenCV TURBO: red), far = cold end (blue),
    invalid pixels black (see ``depth_valid`` for which pixels are valid). The colours are
    normalised per image, so a preview holds no metric information; use save_depth_png.
    """
    import cv2

    _check_png_suffix(path)
    d = np.asarray(depth, dtype=np.float64)
    valid = depth_valid(d, mask)
    gray = np.zeros(d.shape, dtype=np.uint8)
    if valid.any():
        lo, hi = d[valid].min(), d[valid].max()
        t = (d[valid] - lo) / (hi - lo) if hi > lo else np.zeros(int(valid.sum()))
        gray[valid] = np.round(255.0 * (1.0 - t)).astype(np.uint8)
    colour = cv2.applyColorMap(gray, cv2.COLORMAP_TURBO if colormap is None else colormap)
    colour[~valid] = 0
    ok, buf = cv2.imencode(".png", colour)
    if not ok:
        raise OSError(f"OpenCV could not encode the preview for {path}")
    return atomic_write_bytes(path, buf.tobytes())
