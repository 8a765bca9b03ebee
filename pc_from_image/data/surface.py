"""A mesh's own look for the renderer: per-face materials with MTL / glTF diffuse colours and UV textures.

At a hit on face f with barycentric weights (b0, b1, b2) the texture coordinate is
uv = b0 uv0 + b1 uv1 + b2 uv2 (the face's corner UVs), looked up with wrap-around (artists tile
textures with UVs far outside [0, 1]) and bilinear filtering, at the mip level whose texel
matches the pixel's footprint (a 512-texel wood grain squeezed into 20 pixels would otherwise
alias into noise). Texel centres follow OpenGL / glTF: texel (i, j) of a W x H image covers
u in [i/W, (i+1)/W), and v = 1 is the image's top row. A material with a texture takes its colour
from the texture alone (as OBJ viewers and Blender's importer do; MTL's Kd under a texture is
often a left-over grey), one without from its diffuse colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import trimesh


@dataclass(frozen=True)
class MipTexture:
    """levels[k]: (H_k, W_k, 3) float32 RGB in [0, 1], each half the previous size (level 0 = full)."""

    levels: tuple[np.ndarray, ...]

    @classmethod
    def from_image(cls, rgb: np.ndarray) -> "MipTexture":
        """rgb: (H, W, 3) uint8."""
        img = np.asarray(rgb)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8 or min(img.shape[:2]) < 1:
            raise ValueError(f"texture must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
        levels = [img.astype(np.float32) / 255.0]
        while min(levels[-1].shape[:2]) > 1:
            h, w = levels[-1].shape[:2]
            levels.append(cv2.resize(levels[-1], (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_AREA))
        return cls(tuple(levels))

    @property
    def size(self) -> tuple[int, int]:
        """(W, H) of level 0."""
        h, w = self.levels[0].shape[:2]
        return w, h

    def sample(self, uv: np.ndarray, lod: np.ndarray | float = 0.0) -> np.ndarray:
        """Bilinear, wrapping lookup: uv (K, 2), lod (K,) or scalar mip level -> (K, 3) float64."""
        uv = np.asarray(uv, dtype=np.float64)
        level = np.clip(np.rint(np.broadcast_to(np.asarray(lod, dtype=np.float64), (len(uv),))), 0, len(self.levels) - 1).astype(int)
        out = np.empty((len(uv), 3))
        for k in np.unique(level):
            sel = np.flatnonzero(level == k)
            img = self.levels[k]
            h, w = img.shape[:2]
            x = uv[sel, 0] * w - 0.5
            y = (1.0 - uv[sel, 1]) * h - 0.5
            x0, y0 = np.floor(x), np.floor(y)
            fx, fy = (x - x0)[:, None], (y - y0)[:, None]
            x0i, y0i = x0.astype(np.int64) % w, y0.astype(np.int64) % h
            x1i, y1i = (x0i + 1) % w, (y0i + 1) % h
            top = img[y0i, x0i] * (1 - fx) + img[y0i, x1i] * fx
            bottom = img[y1i, x0i] * (1 - fx) + img[y1i, x1i] * fx
            out[sel] = top * (1 - fy) + bottom * fy
        return out


@dataclass(frozen=True)
class SurfaceMaterials:
    """face_material (F,) int64 in 0..M-1; corner_uv (F, 3, 2) float64, NaN where a face has no UVs;
    colors (M, 3) float64 diffuse RGB in [0, 1]; textures: M entries, a MipTexture or None;
    texel_density (F,) float64: level-0 texels per object unit along the face (0 without texture)."""

    face_material: np.ndarray
    corner_uv: np.ndarray
    colors: np.ndarray
    textures: tuple[MipTexture | None, ...]
    texel_density: np.ndarray

    def __post_init__(self) -> None:
        f = len(self.face_material)
        m = len(self.colors)
        if self.corner_uv.shape != (f, 3, 2) or self.texel_density.shape != (f,):
            raise ValueError(f"corner_uv must be ({f}, 3, 2) and texel_density ({f},), got {self.corner_uv.shape} and {self.texel_density.shape}")
        if self.colors.shape != (m, 3) or len(self.textures) != m:
            raise ValueError(f"colors must be (M, 3) with one texture slot per material, got {self.colors.shape} and {len(self.textures)}")
        if f and (self.face_material.min() < 0 or self.face_material.max() >= m):
            raise ValueError(f"face_material must index the {m} materials")

    def albedo(self, faces: np.ndarray, bary: np.ndarray, footprint: np.ndarray | float = 0.0) -> np.ndarray:
        """Surface colour at K hits: faces (K,), bary (K, 3) weights of the face's corners,
        footprint (K,) or scalar: the pixel's size on the surface in object units -> (K, 3) in [0, 1]."""
        faces = np.asarray(faces, dtype=np.int64)
        mats = self.face_material[faces]
        out = self.colors[mats].copy()
        foot = np.broadcast_to(np.asarray(footprint, dtype=np.float64), (len(faces),))
        for m, tex in enumerate(self.textures):
            if tex is None:
                continue
            sel = np.flatnonzero(mats == m)
            uv = np.einsum("kc,kcd->kd", bary[sel], self.corner_uv[faces[sel]])
            ok = np.isfinite(uv).all(axis=1)
            sel, uv = sel[ok], uv[ok]
            texels = self.texel_density[faces[sel]] * foot[sel]
            lod = np.log2(np.maximum(texels, 1.0))
            out[sel] = tex.sample(uv, lod)
        return out


def _material_look(material) -> tuple[np.ndarray, np.ndarray | None]:
    """(diffuse RGB (3,) in [0, 1], texture (H, W, 3) uint8 or None) of a trimesh material."""
    image = None
    if isinstance(material, trimesh.visual.material.PBRMaterial):
        color = material.baseColorFactor if material.baseColorFactor is not None else (255, 255, 255, 255)
        image = material.baseColorTexture
    else:
        color = getattr(material, "diffuse", None)
        image = getattr(material, "image", None)
        if color is None:
            color = (200, 200, 200, 255)
    rgb = np.asarray(color, dtype=np.float64)[:3] / 255.0
    tex = None
    if image is not None:
        tex = np.asarray(image.convert("RGB"))
    return rgb, tex


def surface_from_geometries(geoms: list[trimesh.Trimesh]) -> tuple[trimesh.Trimesh, np.ndarray, SurfaceMaterials]:
    """Concatenate geometries into one mesh with one material (= part) per geometry.

    Returns (mesh, part_ids (F,), materials). Per-vertex UVs become per-corner UVs; a geometry
    with vertex / face colours (no material) takes the mean face colour as its diffuse colour.
    """
    vertices, faces, corner_uv, colors, textures, parts = [], [], [], [], [], []
    offset = 0
    tex_cache: dict[int, MipTexture] = {}
    for i, g in enumerate(geoms):
        v = np.asarray(g.vertices, dtype=np.float64)
        f = np.asarray(g.faces, dtype=np.int64)
        visual = g.visual
        uv = getattr(visual, "uv", None)
        tex = None
        if isinstance(visual, trimesh.visual.TextureVisuals) and visual.material is not None:
            rgb, image = _material_look(visual.material)
            if image is not None and uv is not None and len(uv) == len(v):
                key = id(visual.material)
                if key not in tex_cache:
                    tex_cache[key] = MipTexture.from_image(image)
                tex = tex_cache[key]
        else:
            rgb = np.asarray(visual.face_colors, dtype=np.float64)[:, :3].mean(axis=0) / 255.0 if len(f) else np.full(3, 0.8)
        cuv = np.asarray(uv, dtype=np.float64)[f] if tex is not None else np.full((len(f), 3, 2), np.nan)
        vertices.append(v)
        faces.append(f + offset)
        corner_uv.append(cuv)
        colors.append(rgb)
        textures.append(tex)
        parts.append(np.full(len(f), i, dtype=np.int64))
        offset += len(v)
    mesh = trimesh.Trimesh(np.concatenate(vertices), np.concatenate(faces), process=False)
    part_ids = np.concatenate(parts)
    cuv = np.concatenate(corner_uv)
    density = np.zeros(len(part_ids))
    world_area = np.asarray(mesh.area_faces)
    for m, tex in enumerate(textures):
        if tex is None:
            continue
        sel = np.flatnonzero(part_ids == m)
        w, h = tex.size
        e1 = (cuv[sel, 1] - cuv[sel, 0]) * (w, h)
        e2 = (cuv[sel, 2] - cuv[sel, 0]) * (w, h)
        uv_area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            density[sel] = np.where(world_area[sel] > 0, np.sqrt(uv_area / world_area[sel]), 0.0)
    materials = SurfaceMaterials(part_ids, cuv, np.array(colors).reshape(-1, 3), tuple(textures), np.nan_to_num(density))
    return mesh, part_ids, materials
