"""Point-cloud previews as PNG: three views (front, side, top) or a turntable, by z-buffered splats.

Clouds are in camera axes (x right, y down, z forward; the object frame of docs/geometry.md):

| view | looks from | image right | image down | depth |
|---|---|---|---|---|
| front | the input camera | +x | +y | +z |
| side (turntable 90 deg) | the object's right (+x) | +z | +y | -x |
| top | above (-y) | +x | -z (near the camera = bottom) | +y |
| turntable angle a | orbit about the vertical (y) axis | x cos a + z sin a | +y | -x sin a + z cos a |

Projection is orthographic. Every view uses the same centre (the cloud's bbox centre) and scale
(its radius about that centre fills 90 % of the panel), so panels are comparable. Each point is
a disk of `radius` pixels; per pixel the nearest point wins (ties: the earlier point). Points
are coloured by their own colours, else by their z in the input view (near = red, far = blue,
OpenCV TURBO) so the same point has the same colour in every panel; nearer points in a view are
drawn brighter. Clouds over MAX_POINTS points are subsampled (default_rng(0)) for speed.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from pc_from_image.io.atomic import atomic_write_bytes

THREE_VIEWS = ("front", "side", "top")
MAX_POINTS = 200_000
BACKGROUND = 245


def view_rotation(view: str | float) -> np.ndarray:
    """(3, 3) R with view coordinates (right, down, depth) = R @ p for a camera-axes point p.

    view: "front", "side", "top", or a turntable angle in degrees about the vertical axis.
    """
    if view == "front":
        view = 0.0
    elif view == "side":
        view = 90.0
    elif view == "top":
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    if isinstance(view, str):
        raise ValueError(f"view must be one of {THREE_VIEWS} or an angle in degrees, got {view!r}")
    a = math.radians(float(view))
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def disk_offsets(radius: int) -> np.ndarray:
    """(K, 2) int64 (dx, dy) with dx^2 + dy^2 <= radius^2, row-major (dy, then dx)."""
    if isinstance(radius, bool) or int(radius) != radius or radius < 0:
        raise ValueError(f"radius must be an integer >= 0, got {radius!r}")
    r = int(radius)
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    keep = dx**2 + dy**2 <= r * r
    return np.stack([dx[keep], dy[keep]], axis=1).astype(np.int64)


def splat(pixels: np.ndarray, depth: np.ndarray, colors: np.ndarray, size: int, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Z-buffered disks on a size x size canvas.

    pixels: (P, 2) continuous (x, y) panel coordinates; depth: (P,) (smaller = nearer);
    colors: (P, 3) uint8. Returns (image (size, size, 3) uint8 with BACKGROUND where empty,
    winner (size, size) int64 index of the point shown, -1 where empty).
    """
    pixels = np.asarray(pixels, dtype=np.float64)
    depth = np.asarray(depth, dtype=np.float64)
    colors = np.asarray(colors)
    p = len(pixels)
    if pixels.shape != (p, 2) or depth.shape != (p,) or colors.shape != (p, 3):
        raise ValueError(f"pixels (P, 2), depth (P,), colors (P, 3) must agree, got {pixels.shape}, {depth.shape}, {colors.shape}")
    if size < 1:
        raise ValueError(f"size must be >= 1, got {size}")
    image = np.full((size, size, 3), BACKGROUND, dtype=np.uint8)
    winner = np.full(size * size, -1, dtype=np.int64)
    finite = np.isfinite(pixels).all(axis=1) & np.isfinite(depth)
    if p == 0 or not finite.any():
        return image, winner.reshape(size, size)
    idx = np.flatnonzero(finite)
    base = np.floor(pixels[idx]).astype(np.int64)
    off = disk_offsets(radius)
    xs = (base[:, None, 0] + off[None, :, 0]).ravel()
    ys = (base[:, None, 1] + off[None, :, 1]).ravel()
    owner = np.repeat(idx, len(off))
    inside = (xs >= 0) & (xs < size) & (ys >= 0) & (ys < size)
    flat, owner = ys[inside] * size + xs[inside], owner[inside]
    if flat.size:
        order = np.lexsort((depth[owner], flat))  # stable: equal depths keep point order
        flat, owner = flat[order], owner[order]
        first = np.ones(len(flat), dtype=bool)
        first[1:] = flat[1:] != flat[:-1]
        winner[flat[first]] = owner[first]
    winner = winner.reshape(size, size)
    shown = winner >= 0
    image[shown] = colors[winner[shown]]
    return image, winner


def depth_colors(z: np.ndarray) -> np.ndarray:
    """(P,) values -> (P, 3) uint8 RGB, smallest = red end of TURBO, largest = blue end."""
    import cv2

    z = np.asarray(z, dtype=np.float64)
    lo, hi = (float(z.min()), float(z.max())) if z.size else (0.0, 1.0)
    t = (z - lo) / (hi - lo) if hi > lo else np.zeros_like(z)
    grey = np.round(255.0 * (1.0 - t)).astype(np.uint8).reshape(-1, 1)
    return cv2.applyColorMap(grey, cv2.COLORMAP_TURBO).reshape(-1, 3)[:, ::-1].copy()


def _checked(points: np.ndarray, colors: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"points must be (N, 3) with N >= 1, got {pts.shape}")
    keep = np.isfinite(pts).all(axis=1)
    if not keep.any():
        raise ValueError("points hold no finite point to draw")
    if colors is None:
        cols = depth_colors(pts[keep, 2])
    else:
        cols = np.asarray(colors)
        if cols.shape[0] != len(pts) or cols.ndim != 2 or cols.shape[1] not in (3, 4):
            raise ValueError(f"colors must be ({len(pts)}, 3|4), got {cols.shape}")
        if np.issubdtype(cols.dtype, np.floating):
            cols = np.round(np.clip(cols, 0.0, 1.0) * 255.0)
        cols = cols[keep, :3].astype(np.uint8)
    pts = pts[keep]
    if len(pts) > MAX_POINTS:
        sel = np.sort(np.random.default_rng(0).choice(len(pts), MAX_POINTS, replace=False))
        pts, cols = pts[sel], cols[sel]
    return pts, cols


def render_panel(points: np.ndarray, colors: np.ndarray, R: np.ndarray, center: np.ndarray, scale: float, size: int, radius: int) -> np.ndarray:
    """One (size, size, 3) uint8 orthographic panel of points (P, 3) seen through R (view_rotation)."""
    v = (np.asarray(points, dtype=np.float64) - center) @ np.asarray(R, dtype=np.float64).T
    pixels = size / 2.0 + scale * v[:, :2]
    image, winner = splat(pixels, v[:, 2], colors, size, radius)
    shown = winner >= 0
    if shown.any():
        d = v[winner[shown], 2]
        lo, hi = float(v[:, 2].min()), float(v[:, 2].max())
        shade = 1.0 - 0.45 * ((d - lo) / (hi - lo) if hi > lo else np.zeros_like(d))
        image[shown] = np.round(image[shown].astype(np.float64) * shade[:, None]).astype(np.uint8)
    return image


def _label(panel: np.ndarray, text: str) -> None:
    import cv2

    # A light halo under dark text keeps the label readable on dark insets too.
    cv2.putText(panel, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (235, 235, 235), 3, cv2.LINE_AA)
    cv2.putText(panel, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)


def render_views(
    points: np.ndarray,
    colors: np.ndarray | None = None,
    turntable: int = 0,
    size: int = 256,
    radius: int | None = None,
    inset: np.ndarray | None = None,
    inset_label: str = "input",
    columns: int | None = None,
) -> np.ndarray:
    """(H, W, 3) uint8 RGB sheet: the three views (turntable 0) or `turntable` evenly spaced orbit views.

    points (N, 3) camera axes; colors None or (N, 3|4) (uint8 or floats in [0, 1]); size: panel
    side; radius: splat radius (None = max(1, size // 128)); inset: an optional (h, w, 3) uint8
    image shown first (e.g. the network's input crop); columns: panels per row (None = all in
    one row for three views, else at most 6).
    """
    import cv2

    if isinstance(turntable, bool) or int(turntable) != turntable or turntable < 0:
        raise ValueError(f"turntable must be an integer >= 0 (0 = three views), got {turntable!r}")
    if size < 32:
        raise ValueError(f"size must be >= 32 pixels, got {size}")
    pts, cols = _checked(points, colors)
    radius = max(1, size // 128) if radius is None else int(radius)
    center = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    extent = float(np.sqrt(((pts - center) ** 2).sum(axis=1)).max())
    scale = 0.45 * size / extent if extent > 0 else 1.0
    if turntable == 0:
        views = [(name, view_rotation(name)) for name in THREE_VIEWS]
    else:
        views = [(f"{360.0 * i / turntable:g} deg", view_rotation(360.0 * i / turntable)) for i in range(int(turntable))]
    panels = []
    if inset is not None:
        inset = np.asarray(inset)
        if inset.ndim != 3 or inset.shape[2] != 3 or inset.dtype != np.uint8:
            raise ValueError(f"inset must be (h, w, 3) uint8, got {inset.shape} {inset.dtype}")
        tile = cv2.resize(inset, (size, size), interpolation=cv2.INTER_NEAREST_EXACT if inset.shape[0] < size else cv2.INTER_AREA)
        _label(tile, inset_label)
        panels.append(tile)
    for name, R in views:
        panel = render_panel(pts, cols, R, center, scale, size, radius)
        _label(panel, name)
        panels.append(panel)
    if columns is None:
        columns = len(panels) if turntable == 0 else min(6, len(panels))
    columns = max(1, min(int(columns), len(panels)))
    rows = -(-len(panels) // columns)
    gap = 2
    sheet = np.full((rows * size + (rows + 1) * gap, columns * size + (columns + 1) * gap, 3), 200, dtype=np.uint8)
    for i, panel in enumerate(panels):
        r, c = divmod(i, columns)
        y, x = gap + r * (size + gap), gap + c * (size + gap)
        sheet[y : y + size, x : x + size] = panel
    return sheet


def save_preview(path: str | os.PathLike[str], points: np.ndarray, colors: np.ndarray | None = None, **kwargs) -> Path:
    """Write render_views(points, colors, **kwargs) as a PNG, atomically; returns the path."""
    import cv2

    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"previews are PNG files; {path} should end in .png")
    sheet = render_views(points, colors, **kwargs)
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(sheet[..., ::-1]))
    if not ok:
        raise OSError(f"OpenCV could not encode the preview for {path}")
    return atomic_write_bytes(path, buf.tobytes())
