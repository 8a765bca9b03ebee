"""OBJ meshes with part ids, loaded with trimesh, and their normalisation to the unit bounding sphere.

trimesh loads an OBJ as a Scene with one geometry per material (`usemtl`) group, optionally split
further by `o` objects or `g` groups; the geometries, with their scene-graph transforms applied,
are concatenated into one mesh and each face keeps the index of the geometry it came from as its
part id. The concatenation has exactly the faces `trimesh.load(path, force="mesh")` returns.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

PART_SPLITS = ("material", "object", "group", "none")


@dataclass(frozen=True)
class PartMesh:
    """mesh: trimesh.Trimesh with F faces; part_ids: (F,) int64 in 0..P-1; part_names: P names."""

    mesh: trimesh.Trimesh
    part_ids: np.ndarray
    part_names: list[str]


def scene_triangle_geometries(path: Path, **load_options) -> list[trimesh.Trimesh]:
    """The triangle geometries of a model file, scene transforms applied, ordered by geometry name
    (ties: file order) so that part ids do not depend on dict order. Lines, points and empty
    geometries are dropped. load_options go to ``trimesh.load``. A file trimesh cannot read, or one
    without a triangle, is a ValueError naming it."""
    try:
        scene = trimesh.load(path, force="scene", **load_options)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types for broken files
        raise ValueError(f"{path}: trimesh cannot read it ({type(exc).__name__}: {exc})") from None
    geoms = [g for g in scene.dump(concatenate=False) if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not geoms:
        raise ValueError(f"{path}: the file holds no triangles")
    order = sorted(range(len(geoms)), key=lambda i: (str(geoms[i].metadata.get("name", "")), i))
    return [geoms[i] for i in order]


def load_part_mesh(path: str | Path, part_split: str = "material") -> PartMesh:
    """Load a mesh file; part ids from its material groups ("material"), `o` objects ("object"),
    `g` groups ("group") or a single part ("none").

    Materials are not parsed (skip_materials): textures are never needed and ShapeNet's are large;
    faces are still grouped by their `usemtl` names. Geometries without faces (lines, points) are
    dropped. Parts are ordered by geometry name, so the ids do not depend on dict order.
    """
    if part_split not in PART_SPLITS:
        raise ValueError(f"part_split must be one of {PART_SPLITS}, got {part_split!r}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such mesh file")
    geoms = scene_triangle_geometries(
        path, skip_materials=True, split_objects=part_split == "object", split_groups=part_split == "group"
    )
    if part_split == "none":
        names = ["mesh"]
        ids = np.zeros(sum(len(g.faces) for g in geoms), dtype=np.int64)
    else:
        names = [str(g.metadata.get("name", f"part{i}")) for i, g in enumerate(geoms)]
        ids = np.concatenate([np.full(len(g.faces), i, dtype=np.int64) for i, g in enumerate(geoms)])
    vertices = []
    faces = []
    offset = 0
    for g in geoms:
        vertices.append(np.asarray(g.vertices, dtype=np.float64))
        faces.append(np.asarray(g.faces, dtype=np.int64) + offset)
        offset += len(g.vertices)
    mesh = trimesh.Trimesh(np.concatenate(vertices), np.concatenate(faces), process=False)
    # OBJ files may list vertices no face uses; they must not widen the bounding sphere.
    mesh.remove_unreferenced_vertices()
    if not np.all(np.isfinite(mesh.vertices)):
        raise ValueError(f"{path}: vertices contain NaN or inf")
    return PartMesh(mesh, ids, names)


def transform_mesh(part_mesh: PartMesh, rotation: np.ndarray) -> PartMesh:
    """The same mesh with vertices v -> rotation @ v; rotation: (3, 3) proper rotation (det +1,
    so faces keep their winding)."""
    rot = np.asarray(rotation, dtype=np.float64)
    if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise ValueError(f"rotation must be a (3, 3) proper rotation matrix, got {rotation!r}")
    mesh = trimesh.Trimesh(part_mesh.mesh.vertices @ rot.T, part_mesh.mesh.faces, process=False)
    return PartMesh(mesh, part_mesh.part_ids, part_mesh.part_names)


def normalise_to_unit_sphere(part_mesh: PartMesh) -> tuple[PartMesh, np.ndarray, float]:
    """Move the exact minimum bounding ball's centre to the origin and its radius to 1.

    Returns (normalised mesh, centre (3,), radius) in the input's units, so that
    v_normalised = (v - centre) / radius. Uses the data set's exact (Welzl) ball.
    """
    from pc_from_image.data.shapes.bounding_sphere import normalise_vertices

    vertices, centre, radius = normalise_vertices(np.asarray(part_mesh.mesh.vertices))
    mesh = trimesh.Trimesh(vertices, part_mesh.mesh.faces, process=False)
    return PartMesh(mesh, part_mesh.part_ids, part_mesh.part_names), centre, radius
