"""Point-cloud files: PLY (binary or ASCII), OBJ (vertices only), NPZ and GLB.

Binary PLY is written by point-cloud-utils, ASCII PLY, OBJ and GLB by trimesh, NPZ by numpy;
everything but NPZ is read by trimesh. What each format keeps:

- PLY: coordinates as float32, optional uint8 RGBA colours (ASCII PLY prints coordinates with
  8 decimals). The binary file is byte for byte what trimesh's PLY exporter writes, less its
  comment line (tests/io check this); point-cloud-utils writes it because the network already
  loads it, while importing trimesh (scipy, networkx) costs about 0.8 s of a cold
  `pcfi reconstruct`.
- OBJ: ``v x y z [r g b]`` lines with 8 decimals (trimesh's OBJ writer), no faces.
- NPZ: ``points`` (N, 3) float64, lossless; optional ``colors`` (N, 3|4) uint8.
  On load, ``points`` is read, else ``vertices`` (trimesh's attribute name), else the
  only array in the archive.
- GLB (binary glTF 2.0): one POINTS primitive, float32 positions, uint8 COLOR_0. glTF fixes
  its axes (+Y up, the asset's front towards +Z), so a GLB stores (x, -y, -z) of our camera
  axes (x right, y down, z forward): a viewer then shows the object upright with the
  photographed side towards its default camera. Loading a .glb / .gltf turns it back.

Each format is one entry of the registry in ``pc_from_image.io.cloud_formats`` (its name, suffix,
writer, optional reader, whether it keeps colours): ``save_cloud``, ``load_colored_cloud`` and the
format a suffix means read it, and ``register_cloud_format`` (re-exported here) adds one.

Every write is atomic (see ``pc_from_image.io.atomic``): the format's writer fills a temporary
file, renamed onto the target once it is complete. Every load problem raises
``CloudFileError`` with a one-line ``<file>: <reason>; <fix>`` message. A mesh file (one
with faces) is refused by default, because mesh vertices are not a surface sample and
would silently bias every metric; ``mesh_vertices=True`` accepts its vertices anyway.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pc_from_image.io.atomic import atomic_path
from pc_from_image.io.cloud_formats import (
    CLOUD_FORMATS,
    FIX_REEXPORT,
    NPZ_COLORS_KEY,
    NPZ_POINTS_KEY,
    CloudFormat,
    format_for_suffix,
    get_cloud_format,
    reader_for_suffix,
    register_cloud_format,
    suffix_list,
    unregister_cloud_format,
)
from pc_from_image.io.errors import CloudFileError

__all__ = [
    "CLOUD_FORMATS",
    "NPZ_COLORS_KEY",
    "NPZ_POINTS_KEY",
    "CloudFileError",
    "CloudFormat",
    "cloud_format",
    "load_cloud",
    "load_colored_cloud",
    "register_cloud_format",
    "save_cloud",
    "unregister_cloud_format",
]


def cloud_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """The format to write ``path`` in: ``format`` if given (checked against the suffix), else from the suffix."""
    suffix = Path(path).suffix.lower()
    if format is None:
        fmt = format_for_suffix(suffix)
        if fmt is None:
            raise ValueError(
                f"cannot infer a point-cloud format from suffix {suffix!r} of {path}; "
                f"use {suffix_list()} or pass format= one of {tuple(CLOUD_FORMATS)}"
            )
        return fmt.name
    entry = get_cloud_format(format)
    if suffix != entry.suffix:
        raise ValueError(f"format {format!r} is written as {entry.suffix} but the path {path} ends in {suffix!r}")
    return format


def _check_points(points: np.ndarray) -> np.ndarray:
    """points: (N, 3), N >= 1, finite -> float64 copy."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError("points must hold at least one point, got shape (0, 3)")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(f"points must be finite; {int(bad.sum())} of {len(arr)} rows hold NaN or inf")
    return arr


def _check_colors(colors: np.ndarray, n: int) -> np.ndarray:
    """colors: (N, 3|4), uint8-like 0..255 integers or floats in [0, 1] -> uint8 (N, 3|4)."""
    arr = np.asarray(colors)
    if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] not in (3, 4):
        raise ValueError(f"colors must have shape ({n}, 3) or ({n}, 4), got {arr.shape}")
    if np.issubdtype(arr.dtype, np.floating):
        if not np.isfinite(arr).all() or arr.min() < 0.0 or arr.max() > 1.0:
            raise ValueError("float colors must be finite and in [0, 1]")
        return np.round(arr * 255.0).astype(np.uint8)
    if np.issubdtype(arr.dtype, np.integer) or arr.dtype == np.bool_:
        if arr.size and (arr.min() < 0 or arr.max() > 255):
            raise ValueError(f"integer colors must be in 0..255, got [{arr.min()}, {arr.max()}]")
        return arr.astype(np.uint8)
    raise ValueError(f"colors must be integers 0..255 or floats in [0, 1], got dtype {arr.dtype}")


def save_cloud(
    path: str | os.PathLike[str],
    points: np.ndarray,
    colors: np.ndarray | None = None,
    format: str | None = None,
) -> Path:
    """Write a point cloud atomically and return its path.

    points: (N, 3) finite, N >= 1. colors: None or (N, 3|4), uint8 0..255 or float in [0, 1].
    format: a name in CLOUD_FORMATS; None infers it from the suffix (.ply -> binary PLY). A format
    that keeps no colours (``CloudFormat.colors``) drops them.
    GLB is written in glTF's axes (module docstring).
    Raises ValueError on bad arrays, an unknown format or a suffix that does not match it.
    """
    fmt = CLOUD_FORMATS[cloud_format(path, format)]
    pts = _check_points(points)
    cols = None if colors is None else _check_colors(colors, len(pts))
    with atomic_path(path) as tmp:
        fmt.writer(tmp, pts, cols if fmt.colors else None)
    return Path(path)


def load_cloud(path: str | os.PathLike[str], *, mesh_vertices: bool = False) -> np.ndarray:
    """Read a point cloud file -> points (N, 3) float64, N >= 1, all finite.

    The reader of the format the suffix means (CLOUD_FORMATS): .npz via numpy (key 'points', else
    'vertices', else a single array); .glb / .gltf through trimesh, turned from glTF's axes into
    ours (module docstring); anything else through ``trimesh.load`` (PLY ASCII/binary, OBJ and
    the other formats trimesh reads).
    mesh_vertices: accept a mesh file and return its vertices (default: refuse it).
    Raises CloudFileError (a ValueError) with a one-line '<file>: <reason>; <fix>' message.
    """
    return load_colored_cloud(path, mesh_vertices=mesh_vertices)[0]


def load_colored_cloud(path: str | os.PathLike[str], *, mesh_vertices: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """load_cloud's points and their colours: (N, 3) float64, (N, 3) uint8 RGB or None when the
    file has none (or only some of its parts have colours)."""
    p = Path(path)
    if not p.exists():
        raise CloudFileError(p, "no such file", "check the path")
    if p.is_dir():
        raise CloudFileError(p, "is a directory, not a point-cloud file", f"give the path of a {suffix_list()} file")
    reader, keeps_colors = reader_for_suffix(p.suffix)
    pts, colors = reader(p, mesh_vertices)
    if not keeps_colors:
        colors = None
    pts = _checked_loaded(p, pts)
    if colors is not None:
        colors = np.asarray(colors)
        if colors.ndim != 2 or len(colors) != len(pts) or colors.shape[1] not in (3, 4):
            colors = None  # colours that do not match the points one to one are dropped, not guessed
        else:
            colors = np.ascontiguousarray(colors[:, :3].astype(np.uint8))
    return pts, colors


def _checked_loaded(p: Path, pts: np.ndarray) -> np.ndarray:
    if not np.issubdtype(np.asarray(pts).dtype, np.number):
        raise CloudFileError(p, f"points have non-numeric dtype {np.asarray(pts).dtype}", FIX_REEXPORT)
    arr = np.asarray(pts, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise CloudFileError(p, f"points have shape {arr.shape}, expected (N, 3)", FIX_REEXPORT)
    if arr.shape[0] == 0:
        raise CloudFileError(p, "contains no points", "write at least one point to the file")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise CloudFileError(
            p, f"{int(bad.sum())} of {len(arr)} points are NaN or inf", "remove the non-finite points and save again"
        )
    return np.ascontiguousarray(arr)
