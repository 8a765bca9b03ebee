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

Every write is atomic (see ``pc_from_image.io.atomic``). Every load problem raises
``CloudFileError`` with a one-line ``<file>: <reason>; <fix>`` message. A mesh file (one
with faces) is refused by default, because mesh vertices are not a surface sample and
would silently bias every metric; ``mesh_vertices=True`` accepts its vertices anyway.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pc_from_image.io.atomic import atomic_path, atomic_write_bytes
from pc_from_image.io.errors import CloudFileError

CLOUD_FORMATS: tuple[str, ...] = ("ply", "ply-ascii", "obj", "npz", "glb")
"""Names accepted by ``save_cloud(format=...)``."""

_FORMAT_SUFFIX = {"ply": ".ply", "ply-ascii": ".ply", "obj": ".obj", "npz": ".npz", "glb": ".glb"}
_SUFFIX_FORMAT = {".ply": "ply", ".obj": "obj", ".npz": "npz", ".glb": "glb"}
GLTF_SUFFIXES = (".glb", ".gltf")
GLTF_FROM_CAMERA = np.diag([1.0, -1.0, -1.0])
"""Camera axes -> glTF axes (and back: it is its own inverse); a 180 degree turn about x."""
NPZ_POINTS_KEY = "points"
NPZ_COLORS_KEY = "colors"
_FIX_REEXPORT = "save the points as .ply, .obj, .npz (key 'points', shape (N, 3)) or .glb"


def cloud_format(path: str | os.PathLike[str], format: str | None = None) -> str:
    """The format to write ``path`` in: ``format`` if given (checked against the suffix), else from the suffix."""
    suffix = Path(path).suffix.lower()
    if format is None:
        if suffix not in _SUFFIX_FORMAT:
            raise ValueError(
                f"cannot infer a point-cloud format from suffix {suffix!r} of {path}; "
                f"use .ply, .obj, .npz or .glb or pass format= one of {CLOUD_FORMATS}"
            )
        return _SUFFIX_FORMAT[suffix]
    if format not in CLOUD_FORMATS:
        raise ValueError(f"unknown point-cloud format {format!r}; expected one of {CLOUD_FORMATS}")
    if suffix != _FORMAT_SUFFIX[format]:
        raise ValueError(
            f"format {format!r} is written as {_FORMAT_SUFFIX[format]} but the path {path} ends in {suffix!r}"
        )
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
    format: one of CLOUD_FORMATS; None infers it from the suffix (.ply -> binary PLY).
    GLB is written in glTF's axes (module docstring).
    Raises ValueError on bad arrays, an unknown format or a suffix that does not match it.
    """
    fmt = cloud_format(path, format)
    pts = _check_points(points)
    cols = None if colors is None else _check_colors(colors, len(pts))
    if fmt == "ply":
        return _save_binary_ply(path, pts, cols)
    if fmt == "npz":
        arrays = {NPZ_POINTS_KEY: pts}
        if cols is not None:
            arrays[NPZ_COLORS_KEY] = cols
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)
        return Path(path)

    import trimesh

    if fmt == "glb":
        data = trimesh.Scene(trimesh.PointCloud(pts @ GLTF_FROM_CAMERA.T, colors=cols)).export(file_type="glb")
        return atomic_write_bytes(path, data)
    cloud = trimesh.PointCloud(pts, colors=cols)
    if fmt == "obj":
        data = cloud.export(file_type="obj", include_color=cols is not None)
    else:
        data = cloud.export(file_type="ply", encoding="ascii")
    return atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)


def _save_binary_ply(path: str | os.PathLike[str], pts: np.ndarray, cols: np.ndarray | None) -> Path:
    import point_cloud_utils as pcu

    # Fresh C-ordered arrays: point-cloud-utils 0.34 crashes on views into larger arrays. Colours
    # go in as k / 255, which it writes back as exactly k.
    v = np.array(pts, dtype=np.float32, order="C", copy=True)
    with atomic_path(path) as tmp:
        if cols is None:
            pcu.save_mesh_v(str(tmp), v)
        else:
            pcu.save_mesh_vc(str(tmp), v, np.array(cols, dtype=np.float64, order="C") / 255.0)
    return Path(path)


def load_cloud(path: str | os.PathLike[str], *, mesh_vertices: bool = False) -> np.ndarray:
    """Read a point cloud file -> points (N, 3) float64, N >= 1, all finite.

    Formats: .npz via numpy (key 'points', else 'vertices', else a single array); anything
    else through ``trimesh.load`` (PLY ASCII/binary, OBJ, GLB, and the other formats trimesh
    reads); .glb / .gltf are turned from glTF's axes into ours (module docstring).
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
        raise CloudFileError(p, "is a directory, not a point-cloud file", "give the path of a .ply, .obj, .npz or .glb file")
    if p.suffix.lower() == ".npz":
        pts, colors = _load_npz_points(p)
    else:
        pts, colors = _load_trimesh_points(p, mesh_vertices)
    pts = _checked_loaded(p, pts)
    if colors is not None:
        colors = np.asarray(colors)
        if colors.ndim != 2 or len(colors) != len(pts) or colors.shape[1] not in (3, 4):
            colors = None  # colours that do not match the points one to one are dropped, not guessed
        else:
            colors = np.ascontiguousarray(colors[:, :3].astype(np.uint8))
    return pts, colors


def _load_npz_points(p: Path) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        with np.load(p, allow_pickle=False) as archive:
            keys = list(archive.files)
            if NPZ_POINTS_KEY in keys:
                key = NPZ_POINTS_KEY
            elif "vertices" in keys:
                key = "vertices"
            elif len(keys) == 1:
                key = keys[0]
            else:
                raise CloudFileError(
                    p,
                    f"NPZ has no '{NPZ_POINTS_KEY}' array (found {keys or 'no arrays'})",
                    f"store the (N, 3) points under the key '{NPZ_POINTS_KEY}'",
                )
            colors = archive[NPZ_COLORS_KEY] if NPZ_COLORS_KEY in keys and key == NPZ_POINTS_KEY else None
            return archive[key], colors
    except CloudFileError:
        raise
    except Exception as exc:  # numpy raises several unrelated types for corrupt archives
        raise CloudFileError(p, f"cannot be read as NPZ ({type(exc).__name__}: {exc})", _FIX_REEXPORT) from exc


def _load_trimesh_points(p: Path, mesh_vertices: bool) -> tuple[np.ndarray, np.ndarray | None]:
    import trimesh

    try:
        # process=False: keep every point and its order (no merging of duplicates).
        loaded = trimesh.load(p, process=False)
    except NotImplementedError as exc:
        raise CloudFileError(p, f"unsupported file type {p.suffix or '(no suffix)'!r}", _FIX_REEXPORT) from exc
    except Exception as exc:  # trimesh's readers raise many types for malformed files
        raise CloudFileError(p, f"cannot be read as a point cloud ({type(exc).__name__}: {exc})", _FIX_REEXPORT) from exc

    geometries = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    if not geometries:
        raise CloudFileError(p, "contains no points", "write at least one point to the file")
    parts, colors = [], []
    for geom in geometries:
        faces = getattr(geom, "faces", None)
        if faces is not None and len(faces) > 0 and not mesh_vertices:
            raise CloudFileError(
                p,
                f"is a mesh ({len(faces)} faces), not a point cloud",
                "sample its surface into points (e.g. trimesh.sample.sample_surface) and save those",
            )
        if not isinstance(geom, (trimesh.PointCloud, trimesh.Trimesh)):
            raise CloudFileError(p, f"holds a {type(geom).__name__}, not a point cloud", _FIX_REEXPORT)
        parts.append(np.asarray(geom.vertices, dtype=np.float64))
        colors.append(_vertex_colors(geom))
    points = np.concatenate(parts, axis=0)
    if p.suffix.lower() in GLTF_SUFFIXES:
        points = points @ GLTF_FROM_CAMERA.T
    if any(c is None for c in colors):
        return points, None
    return points, np.concatenate(colors, axis=0)


def _vertex_colors(geom) -> np.ndarray | None:
    """(V, 4) uint8 per-vertex colours of a trimesh geometry, None when it has none."""
    import trimesh

    if isinstance(geom, trimesh.PointCloud):
        cols = np.asarray(geom.colors)
    else:
        visual = getattr(geom, "visual", None)
        if getattr(visual, "kind", None) != "vertex":
            return None
        cols = np.asarray(visual.vertex_colors)
    if cols.ndim != 2 or len(cols) != len(geom.vertices):
        return None
    return cols


def _checked_loaded(p: Path, pts: np.ndarray) -> np.ndarray:
    if not np.issubdtype(np.asarray(pts).dtype, np.number):
        raise CloudFileError(p, f"points have non-numeric dtype {np.asarray(pts).dtype}", _FIX_REEXPORT)
    arr = np.asarray(pts, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise CloudFileError(p, f"points have shape {arr.shape}, expected (N, 3)", _FIX_REEXPORT)
    if arr.shape[0] == 0:
        raise CloudFileError(p, "contains no points", "write at least one point to the file")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise CloudFileError(
            p, f"{int(bad.sum())} of {len(arr)} points are NaN or inf", "remove the non-finite points and save again"
        )
    return np.ascontiguousarray(arr)
