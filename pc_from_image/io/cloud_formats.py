"""The point-cloud file formats: one registry entry each (name, suffix, writer, optional reader).

A format is one ``@register_cloud_format`` writer::

    @register_cloud_format("xyz", suffix=".xyz", colors=False)
    def _write_xyz(path, points, colors):
        import numpy as np  # heavy imports inside: `pcfi --help` reads this registry

        np.savetxt(path, points)

``io.clouds.save_cloud`` (and so ``Result.save``), ``load_colored_cloud`` / ``load_cloud``
(``pcfi view``, ``pcfi compare``), the format a suffix means, ``pcfi reconstruct --format`` and
its ``OutputOptions`` all read this table; nothing else names the formats.

- The writer gets a *temporary* path with the target's suffix, points (N, 3) float64 (finite,
  N >= 1) and colours (N, 3|4) uint8 or None; ``save_cloud`` renames the file onto the target
  once the writer returns (``io.atomic``), so a writer that fails leaves no partial file.
  Writers call a library (point-cloud-utils, trimesh, numpy): nothing here writes PLY or OBJ by hand.
- ``reader(path, mesh_vertices) -> (points, colors | None)`` reads the file back (the arrays are
  checked afterwards); None: trimesh reads it (``read_with_trimesh``), as it does any suffix no
  format names.
- ``colors=False``: the format keeps no colours (``save_cloud`` drops them, loading gives None).
- ``by_suffix`` (default True): the format a bare suffix means (``.ply`` is ``ply``, not
  ``ply-ascii``); at most one per suffix. Those are the formats ``pcfi reconstruct --format``
  offers, so its per-photo files ``X<suffix>`` never collide.
- ``reads``: further suffixes its reader takes (``glb``: ``.gltf``).

This module imports nothing heavy at module level (numpy, trimesh, point-cloud-utils load inside
the writers and readers): the CLI builds its help text from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

Writer = Callable[[Path, "np.ndarray", "np.ndarray | None"], None]
Reader = Callable[[Path, bool], "tuple[np.ndarray, np.ndarray | None]"]


@dataclass(frozen=True)
class CloudFormat:
    """One point-cloud file format (module docstring)."""

    name: str
    suffix: str
    writer: Writer
    reader: Reader | None = None
    colors: bool = True
    by_suffix: bool = True
    reads: tuple[str, ...] = ()


CLOUD_FORMATS: dict[str, CloudFormat] = {}
"""The registry, name -> CloudFormat, in registration order (``save_cloud(format=...)`` takes the names)."""


def register_cloud_format(
    name: str,
    *,
    suffix: str,
    reader: Reader | None = None,
    colors: bool = True,
    by_suffix: bool = True,
    reads: tuple[str, ...] = (),
) -> Callable[[Writer], Writer]:
    """Decorator: register the writer below as format ``name`` (module docstring); returns it unchanged.

    Raises ValueError for a name already taken, a suffix that is not '.lowercase', or a second
    ``by_suffix`` format for the same suffix.
    """
    if not suffix.startswith(".") or suffix != suffix.lower() or len(suffix) < 2:
        raise ValueError(f"cloud format {name!r}: suffix must be '.' + lowercase letters, got {suffix!r}")
    bad = [s for s in reads if not s.startswith(".") or s != s.lower()]
    if bad:
        raise ValueError(f"cloud format {name!r}: reads must be '.'-suffixes in lowercase, got {bad[0]!r}")

    def add(writer: Writer) -> Writer:
        if name in CLOUD_FORMATS:
            raise ValueError(f"cloud format {name!r} is registered already")
        if by_suffix:
            taken = [f.name for f in CLOUD_FORMATS.values() if f.by_suffix and suffix in (f.suffix, *f.reads)]
            if taken:
                raise ValueError(f"cloud format {name!r}: suffix {suffix} already means format {taken[0]!r}; register it with by_suffix=False")
        CLOUD_FORMATS[name] = CloudFormat(name, suffix, writer, reader, bool(colors), bool(by_suffix), tuple(reads))
        return writer

    return add


def unregister_cloud_format(name: str) -> CloudFormat:
    """Remove format ``name`` from the registry (tests, plug-ins); returns its entry. KeyError if unknown."""
    return CLOUD_FORMATS.pop(name)


def get_cloud_format(name: str) -> CloudFormat:
    """The entry of ``name``; ValueError naming the known formats if there is none."""
    try:
        return CLOUD_FORMATS[name]
    except KeyError:
        raise ValueError(f"unknown point-cloud format {name!r}; expected one of {tuple(CLOUD_FORMATS)}") from None


def format_for_suffix(suffix: str) -> CloudFormat | None:
    """The format a file suffix ('.ply', any case) means, or None (reading: its ``reads`` too)."""
    suffix = suffix.lower()
    for fmt in CLOUD_FORMATS.values():
        if fmt.by_suffix and fmt.suffix == suffix:
            return fmt
    return None


def reader_for_suffix(suffix: str) -> tuple[Reader, bool]:
    """(reader, whether the format keeps colours) for a file with this suffix; trimesh's for suffixes no format names."""
    suffix = suffix.lower()
    for fmt in CLOUD_FORMATS.values():
        if fmt.by_suffix and suffix in (fmt.suffix, *fmt.reads):
            return (fmt.reader or read_with_trimesh), fmt.colors
    return read_with_trimesh, True


def output_formats() -> tuple[str, ...]:
    """The formats ``pcfi reconstruct --format`` offers: each suffix's own format, in registration order."""
    return tuple(f.name for f in CLOUD_FORMATS.values() if f.by_suffix)


def suffix_list() -> str:
    """'.ply, .obj, .npz or .glb': the suffixes that name a format, for messages."""
    suffixes = [CLOUD_FORMATS[name].suffix for name in output_formats()]
    return suffixes[0] if len(suffixes) == 1 else ", ".join(suffixes[:-1]) + " or " + suffixes[-1]


# --- the built-in formats (what each keeps: io.clouds' docstring and docs/io.md) ---------------

GLTF_AXES = (1.0, -1.0, -1.0)
"""Camera axes -> glTF axes (and back: it is its own inverse): a 180 degree turn about x, as diag(GLTF_AXES)."""
NPZ_POINTS_KEY = "points"
NPZ_COLORS_KEY = "colors"
FIX_REEXPORT = "save the points as .ply, .obj, .npz (key 'points', shape (N, 3)) or .glb"


def _gltf_from_camera():
    import numpy as np

    return np.diag(GLTF_AXES)


def _npz_reader(path: Path, mesh_vertices: bool):
    return read_npz(path)


def _gltf_reader(path: Path, mesh_vertices: bool):
    points, colors = read_with_trimesh(path, mesh_vertices)
    return points @ _gltf_from_camera().T, colors


@register_cloud_format("ply", suffix=".ply")
def _write_binary_ply(path: Path, points, colors) -> None:
    """Binary little-endian PLY by point-cloud-utils: trimesh's bytes less its comment line, without importing trimesh."""
    import numpy as np
    import point_cloud_utils as pcu

    # Fresh C-ordered arrays: point-cloud-utils 0.34 crashes on views into larger arrays. Colours
    # go in as k / 255, which it writes back as exactly k.
    v = np.array(points, dtype=np.float32, order="C", copy=True)
    if colors is None:
        pcu.save_mesh_v(str(path), v)
    else:
        pcu.save_mesh_vc(str(path), v, np.array(colors, dtype=np.float64, order="C") / 255.0)


@register_cloud_format("ply-ascii", suffix=".ply", by_suffix=False)
def _write_ascii_ply(path: Path, points, colors) -> None:
    import trimesh

    write_bytes(path, trimesh.PointCloud(points, colors=colors).export(file_type="ply", encoding="ascii"))


@register_cloud_format("obj", suffix=".obj")
def _write_obj(path: Path, points, colors) -> None:
    import trimesh

    write_bytes(path, trimesh.PointCloud(points, colors=colors).export(file_type="obj", include_color=colors is not None))


@register_cloud_format("npz", suffix=".npz", reader=_npz_reader)
def _write_npz(path: Path, points, colors) -> None:
    import numpy as np

    arrays = {NPZ_POINTS_KEY: points}
    if colors is not None:
        arrays[NPZ_COLORS_KEY] = colors
    with open(path, "wb") as f:
        np.savez(f, **arrays)


@register_cloud_format("glb", suffix=".glb", reader=_gltf_reader, reads=(".gltf",))
def _write_glb(path: Path, points, colors) -> None:
    import trimesh

    scene = trimesh.Scene(trimesh.PointCloud(points @ _gltf_from_camera().T, colors=colors))
    write_bytes(path, scene.export(file_type="glb"))


def write_bytes(path: Path, data: bytes | str) -> None:
    """A library's exported bytes (or text, as UTF-8) into the writer's temporary file."""
    Path(path).write_bytes(data.encode("utf-8") if isinstance(data, str) else data)


# --- readers ----------------------------------------------------------------------------------


def read_npz(p: Path):
    """points from key 'points', else 'vertices' (trimesh's name), else the only array; colours from 'colors'."""
    import numpy as np

    from pc_from_image.io.errors import CloudFileError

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
        raise CloudFileError(p, f"cannot be read as NPZ ({type(exc).__name__}: {exc})", FIX_REEXPORT) from exc


def read_with_trimesh(p: Path, mesh_vertices: bool):
    """``trimesh.load(p, process=False)`` (every point, in order): points and per-vertex colours of
    its point clouds (a scene flattened); a mesh is refused unless mesh_vertices."""
    import numpy as np
    import trimesh

    from pc_from_image.io.errors import CloudFileError

    try:
        # process=False: keep every point and its order (no merging of duplicates).
        loaded = trimesh.load(p, process=False)
    except NotImplementedError as exc:
        raise CloudFileError(p, f"unsupported file type {p.suffix or '(no suffix)'!r}", FIX_REEXPORT) from exc
    except Exception as exc:  # trimesh's readers raise many types for malformed files
        raise CloudFileError(p, f"cannot be read as a point cloud ({type(exc).__name__}: {exc})", FIX_REEXPORT) from exc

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
            raise CloudFileError(p, f"holds a {type(geom).__name__}, not a point cloud", FIX_REEXPORT)
        parts.append(np.asarray(geom.vertices, dtype=np.float64))
        colors.append(_vertex_colors(geom))
    points = np.concatenate(parts, axis=0)
    if any(c is None for c in colors):
        return points, None
    return points, np.concatenate(colors, axis=0)


def _vertex_colors(geom):
    """(V, 4) uint8 per-vertex colours of a trimesh geometry, None when it has none."""
    import numpy as np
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
