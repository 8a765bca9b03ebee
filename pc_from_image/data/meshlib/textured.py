"""Textured model geometry: load (OBJ + MTL / GLB via trimesh), turn, normalise, de-dup digest, GLB out.

A model is kept as its list of geometries (one per material group) with their trimesh visuals
(UVs + material with its diffuse colour and texture), never re-meshed; the library stores it as
one GLB (binary glTF, textures embedded, UVs outside [0, 1] kept), written by trimesh.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from pc_from_image.data.adapters.meshes import scene_triangle_geometries
from pc_from_image.data.shapes.bounding_sphere import normalise_vertices


def load_geometries(path: Path, file_type: str | None = None) -> list[trimesh.Trimesh]:
    """The triangle geometries of a model file with their scene transforms applied (lines, points
    and empty geometries dropped; ordered by name so part ids do not depend on dict order)."""
    out = []
    for g in scene_triangle_geometries(path, file_type=file_type):
        g.remove_unreferenced_vertices()  # unused vertices must not widen the bounding sphere
        if not np.all(np.isfinite(g.vertices)):
            raise ValueError(f"{path}: vertices contain NaN or inf")
        out.append(g)
    return out


def share_materials(geoms: list[trimesh.Trimesh]) -> int:
    """Give geometries whose materials look the same (same colour, same texture pixels) one
    material object, in place; returns the number of distinct materials. An AC3D model converted
    by assimp carries one material (and one copy of the texture) per object, which the GLB would
    otherwise store dozens of times."""
    shared: dict[tuple, object] = {}
    for g in geoms:
        material = getattr(g.visual, "material", None)
        if material is None:
            continue
        pbr = isinstance(material, trimesh.visual.material.PBRMaterial)
        image = material.baseColorTexture if pbr else getattr(material, "image", None)
        color = material.baseColorFactor if pbr else getattr(material, "diffuse", None)
        pixels = hashlib.sha256(image.tobytes()).hexdigest() + str(image.size) if image is not None else None
        key = (type(material).__name__, pixels, None if color is None else tuple(np.asarray(color).tolist()))
        g.visual.material = shared.setdefault(key, material)
    return len(shared)


def turn(geoms: list[trimesh.Trimesh], rotation: np.ndarray) -> list[trimesh.Trimesh]:
    """Apply v -> rotation @ v (3, 3) in place to every geometry; returns them."""
    rot = np.asarray(rotation, dtype=np.float64)
    if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-2):
        raise ValueError(f"rotation must be a (3, 3) orthonormal matrix, got {np.asarray(rotation).tolist()}")
    # catalogs print their matrices with ~7 digits: snap to the nearest orthonormal matrix
    u, _, vt = np.linalg.svd(rot)
    rot = u @ vt
    matrix = np.eye(4)
    matrix[:3, :3] = rot
    for g in geoms:
        g.apply_transform(matrix)
    return geoms


def normalise(geoms: list[trimesh.Trimesh]) -> tuple[np.ndarray, float]:
    """Scale and move all geometries together so their exact minimum bounding ball is the unit
    sphere at the origin (in place). Returns (centre (3,), radius) in the input units."""
    counts = [len(g.vertices) for g in geoms]
    _, centre, radius = normalise_vertices(np.concatenate([np.asarray(g.vertices) for g in geoms]))
    if not radius > 0:
        raise ValueError("the model is a single point (bounding radius 0)")
    matrix = np.eye(4) / radius
    matrix[3, 3] = 1.0
    matrix[:3, 3] = -np.asarray(centre) / radius
    for g, _n in zip(geoms, counts):
        g.apply_transform(matrix)
    return np.asarray(centre, dtype=np.float64), float(radius)


def shrink_textures(geoms: list[trimesh.Trimesh], max_size: int) -> None:
    """Downscale textures whose longer side exceeds max_size (area filter), in place: at 128 px
    renders the extra texels are filtered away anyway, and they would make the library huge."""
    done: set[int] = set()
    for g in geoms:
        material = getattr(g.visual, "material", None)
        if material is None or id(material) in done:
            continue
        done.add(id(material))
        attr = "baseColorTexture" if isinstance(material, trimesh.visual.material.PBRMaterial) else "image"
        image = getattr(material, attr, None)
        if image is None or max(image.size) <= max_size:
            continue
        scale = max_size / max(image.size)
        size = (max(1, round(image.size[0] * scale)), max(1, round(image.size[1] * scale)))
        setattr(material, attr, image.convert("RGB").resize(size, Image.Resampling.BOX))


def geometry_digest(geoms: list[trimesh.Trimesh], decimals: int = 4) -> str:
    """sha256 of the normalised shape: vertex rows rounded and sorted, plus the face count, so
    identical meshes (re-exported, other vertex order, other textures or liveries) collide."""
    vertices = np.concatenate([np.asarray(g.vertices) for g in geoms])
    rows = np.round(vertices, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    rows = rows[np.lexsort(rows.T[::-1])]
    faces = sum(len(g.faces) for g in geoms)
    h = hashlib.sha256(np.ascontiguousarray(rows).tobytes())
    h.update(str(faces).encode())
    return h.hexdigest()


def glb_bytes(geoms: list[trimesh.Trimesh]) -> bytes:
    """One GLB holding every geometry with its material and texture (trimesh's exporter)."""
    scene = trimesh.Scene()
    for i, g in enumerate(geoms):
        scene.add_geometry(g, geom_name=f"part{i:03d}")
    # normals travel with the mesh: the artist's smoothing groups (hard edges stay hard) shade the renders
    return scene.export(file_type="glb", include_normals=True)


def read_glb(data: bytes) -> list[trimesh.Trimesh]:
    """Geometries of a library GLB in part order."""
    scene = trimesh.load(io.BytesIO(data), file_type="glb", force="scene")
    geoms = [g for g in scene.dump(concatenate=False) if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    return sorted(geoms, key=lambda g: str(g.metadata.get("name", "")))
