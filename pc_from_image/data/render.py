"""CPU ray-casting renderer (trimesh + embreex) for the synthetic data set.

One ray per pixel through the pixel centre (u + 0.5, v + 0.5) of OUR intrinsics (trimesh's
`scene.camera_rays()` counts rows from the bottom, so it is not used). Embree (float32) only
says which triangle each ray hits first; the hit itself is recomputed in float64 as the
ray / triangle-plane intersection, so back-projecting the depth map with K lands on the mesh
to ~1e-7 object units. Outputs per view:

- rgb (S, S, 3) uint8: ambient + Lambert + Blinn-Phong, per-part albedo, optional procedural
  texture (a sum of 3D sinusoids of the canonical hit point, so it sticks to the surface) -- or,
  for a mesh with its own materials (data.surface), the MTL / glTF diffuse colour or UV texture
  at the hit and the mesh's interpolated vertex normals --, one random directional light,
  composited over a random background;
- depth (S, S) float32: camera-frame z of the hit (object units), 0 where nothing is hit;
- mask (S, S) bool; normals (S, S, 3) float32: camera-frame unit shading normals facing the camera
  (face normals; the interpolated vertex normals for a mesh with its own surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import trimesh

from pc_from_image.data.cameras import ViewCamera
from pc_from_image.data.surface import SurfaceMaterials

BACKGROUNDS = ("plain", "gradient", "noise", "clutter")


@dataclass(frozen=True)
class RenderConfig:
    """Shading and background ranges; every value is drawn uniformly from its range."""

    background_kinds: tuple[str, ...] = BACKGROUNDS  # kinds a view's background is drawn from
    background_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 2.0)  # relative frequency of each kind
    ambient_range: tuple[float, float] = (0.2, 0.45)  # ambient term (fraction of albedo)
    diffuse_range: tuple[float, float] = (0.55, 0.9)  # Lambert coefficient
    specular_range: tuple[float, float] = (0.0, 0.45)  # Blinn-Phong coefficient (white highlights)
    shininess_range: tuple[float, float] = (8.0, 64.0)  # Blinn-Phong exponent
    saturation_range: tuple[float, float] = (0.1, 0.85)  # HSV saturation of the part colours
    value_range: tuple[float, float] = (0.35, 0.95)  # HSV value (brightness) of the part colours
    part_color_spread: float = 0.5  # probability that a part gets its own hue instead of the object's
    texture_probability: float = 0.5  # chance that an object carries procedural texture noise
    texture_amplitude_range: tuple[float, float] = (0.05, 0.3)  # relative albedo modulation of the texture
    texture_frequency_range: tuple[float, float] = (2.0, 14.0)  # angular frequencies of the texture (rad per radius)
    light_cone_deg: float = 60.0  # light direction within this angle of the camera's line of sight

    def __post_init__(self) -> None:
        if not self.background_kinds or set(self.background_kinds) - set(BACKGROUNDS):
            raise ValueError(f"background_kinds must be a non-empty subset of {BACKGROUNDS}, got {self.background_kinds}")
        if len(self.background_weights) != len(self.background_kinds) or min(self.background_weights) < 0 or sum(self.background_weights) <= 0:
            raise ValueError(
                f"background_weights must be one non-negative weight per kind with a positive sum, got {self.background_weights}"
            )
        for name in ("ambient_range", "diffuse_range", "specular_range", "shininess_range", "saturation_range",
                     "value_range", "texture_amplitude_range", "texture_frequency_range"):
            lo, hi = getattr(self, name)
            if not (0.0 <= lo <= hi):
                raise ValueError(f"{name} must be (low, high) with 0 <= low <= high, got ({lo}, {hi})")
        if not 0.0 <= self.texture_probability <= 1.0 or not 0.0 <= self.part_color_spread <= 1.0:
            raise ValueError("texture_probability and part_color_spread must be probabilities in [0, 1]")
        if not 0.0 <= self.light_cone_deg < 90.0:
            raise ValueError(f"light_cone_deg must be in [0, 90), got {self.light_cone_deg}")


@dataclass(frozen=True)
class Appearance:
    """Per-object material. part_colors: (P, 3) float64 linear RGB in [0, 1];
    texture_freqs: (T, 3) angular frequencies; texture_phases: (T,)."""

    part_colors: np.ndarray
    ambient: float
    diffuse: float
    specular: float
    shininess: float
    texture_amplitude: float
    texture_freqs: np.ndarray
    texture_phases: np.ndarray


@dataclass(frozen=True)
class RayHits:
    """First hits of one view. depth: (H, W) float32; mask: (H, W) bool; face: (H, W) int64 (-1 = miss);
    points: (M, 3) float64 canonical hit points of the M masked pixels in row-major order;
    bary: (M, 3) float64 barycentric weights of the hit in its face's corners (same order)."""

    depth: np.ndarray
    mask: np.ndarray
    face: np.ndarray
    points: np.ndarray
    bary: np.ndarray


@dataclass(frozen=True)
class RenderedView:
    """rgb (S, S, 3) uint8, depth (S, S) float32, mask (S, S) bool, normals (S, S, 3) float32 (camera frame)."""

    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    normals: np.ndarray
    background: str


def pixel_ray_directions(fx: float, fy: float, cx: float, cy: float, width: int, height: int) -> np.ndarray:
    """Camera-frame ray directions with z = 1 through every pixel centre: (H, W, 3) float64.

    Pixel (u, v) (column u, row v from the top) has its centre at (u + 0.5, v + 0.5), so a hit at
    distance z along this ray is the camera point z * d, i.e. X = (u + 0.5 - cx) z / fx.
    """
    u = (np.arange(width, dtype=np.float64) + 0.5 - cx) / fx
    v = (np.arange(height, dtype=np.float64) + 0.5 - cy) / fy
    d = np.empty((height, width, 3))
    d[..., 0] = u[None, :]
    d[..., 1] = v[:, None]
    d[..., 2] = 1.0
    return d


class MeshRenderer:
    """Ray caster for one mesh in its canonical frame; build once, render any number of views.

    mesh: trimesh.Trimesh; part_ids: (F,) int per face (None = one part); surface: the mesh's own
    materials (colours / UV textures) and vertex normals, used instead of the appearance's part
    colours and flat face normals (None = procedural look).
    """

    def __init__(self, mesh: trimesh.Trimesh, part_ids: np.ndarray | None = None, surface: SurfaceMaterials | None = None) -> None:
        from trimesh.ray.ray_pyembree import RayMeshIntersector  # ImportError here = embreex missing

        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise ValueError("MeshRenderer needs a non-empty trimesh.Trimesh")
        self.mesh = mesh
        self.intersector = mesh.ray
        if not isinstance(self.intersector, RayMeshIntersector):
            raise RuntimeError(
                f"mesh.ray is {type(self.intersector).__name__}, not embree's RayMeshIntersector: "
                "install embreex (the pure-Python ray tracer is ~100x slower)"
            )
        self.triangles = np.asarray(mesh.triangles, dtype=np.float64)  # (F, 3, 3)
        self.face_normals = np.asarray(mesh.face_normals, dtype=np.float64)  # (F, 3)
        faces = len(mesh.faces)
        if part_ids is None:
            part_ids = np.zeros(faces, dtype=np.int64)
        part_ids = np.asarray(part_ids)
        if part_ids.shape != (faces,):
            raise ValueError(f"part_ids must have shape ({faces},) (one per face), got {part_ids.shape}")
        self.part_ids = part_ids.astype(np.int64)
        if surface is not None and len(surface.face_material) != faces:
            raise ValueError(f"surface covers {len(surface.face_material)} faces, the mesh has {faces}")
        self.surface = surface
        self.corner_normals = None
        if surface is not None:
            # (F, 3, 3): the vertex normals at each face's corners, interpolated at the hit
            self.corner_normals = np.asarray(mesh.vertex_normals, dtype=np.float64)[np.asarray(mesh.faces)]
        e1 = self.triangles[:, 1] - self.triangles[:, 0]
        e2 = self.triangles[:, 2] - self.triangles[:, 0]
        self._e1, self._e2 = e1, e2
        self._d00 = np.einsum("ij,ij->i", e1, e1)
        self._d01 = np.einsum("ij,ij->i", e1, e2)
        self._d11 = np.einsum("ij,ij->i", e2, e2)

    def cast(self, camera: ViewCamera, barycentric_tolerance: float = 1e-3) -> RayHits:
        """First-hit depth, mask and faces of one view.

        A hit whose float64 plane intersection falls outside its triangle by more than
        `barycentric_tolerance` (a grazing ray where embree's float32 pick is unreliable) counts as a miss.
        """
        k = camera.intrinsics
        h, w = k.height, k.width
        dirs_cam = pixel_ray_directions(k.fx, k.fy, k.cx, k.cy, w, h).reshape(-1, 3)
        dirs = dirs_cam @ camera.R  # canonical frame: R.T @ d for every row
        origin = camera.position
        face = self.intersector.intersects_first(np.broadcast_to(origin, dirs.shape), dirs)
        hit = np.flatnonzero(face >= 0)
        f = face[hit]
        d = dirs[hit]
        v0 = self.triangles[f, 0]
        n = self.face_normals[f]
        denom = np.einsum("ij,ij->i", n, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", n, v0 - origin) / denom  # = camera z, since d has camera z = 1
        points = origin + t[:, None] * d
        wv = points - v0
        d20 = np.einsum("ij,ij->i", wv, self._e1[f])
        d21 = np.einsum("ij,ij->i", wv, self._e2[f])
        d00, d01, d11 = self._d00[f], self._d01[f], self._d11[f]
        with np.errstate(divide="ignore", invalid="ignore"):
            den = d00 * d11 - d01 * d01
            b1 = (d11 * d20 - d01 * d21) / den
            b2 = (d00 * d21 - d01 * d20) / den
        b0 = 1.0 - b1 - b2
        ok = np.isfinite(t) & (t > 0) & (np.minimum(np.minimum(b0, b1), b2) >= -barycentric_tolerance)
        hit, f, t, points = hit[ok], f[ok], t[ok], points[ok]
        bary = np.stack([b0[ok], b1[ok], b2[ok]], axis=1)
        depth = np.zeros(h * w, dtype=np.float32)
        depth[hit] = t
        mask = np.zeros(h * w, dtype=bool)
        mask[hit] = True
        face_map = np.full(h * w, -1, dtype=np.int64)
        face_map[hit] = f
        return RayHits(depth.reshape(h, w), mask.reshape(h, w), face_map.reshape(h, w), points, bary)

    def render(
        self,
        camera: ViewCamera,
        appearance: Appearance,
        light_dir: np.ndarray,
        background: np.ndarray,
        background_kind: str = "",
    ) -> RenderedView:
        """Shade one view. light_dir: (3,) camera-frame unit vector towards the light;
        background: (S, S, 3) uint8 shown where no surface is hit."""
        k = camera.intrinsics
        if background.shape != (k.height, k.width, 3) or background.dtype != np.uint8:
            raise ValueError(f"background must be ({k.height}, {k.width}, 3) uint8, got {background.shape} {background.dtype}")
        light = np.asarray(light_dir, dtype=np.float64)
        if light.shape != (3,) or not np.isclose(np.linalg.norm(light), 1.0):
            raise ValueError(f"light_dir must be a (3,) unit vector, got {light_dir}")
        hits = self.cast(camera)
        flat_mask = hits.mask.reshape(-1)
        f = hits.face.reshape(-1)[flat_mask]
        x_cam = hits.points @ camera.R.T + camera.c  # (M, 3)
        n_cam = self.face_normals[f] @ camera.R.T
        facing = np.einsum("ij,ij->i", n_cam, x_cam) > 0  # normal points away from the camera: flip it
        n_cam[facing] *= -1.0
        albedo = None
        if self.surface is not None:
            smooth = np.einsum("kc,kcd->kd", hits.bary, self.corner_normals[f]) @ camera.R.T
            smooth /= np.maximum(np.linalg.norm(smooth, axis=1, keepdims=True), 1e-12)
            smooth[facing] *= -1.0  # the same side as the face normal (two-sided surfaces)
            # a vertex normal tilted past the silhouette would light the face from behind
            ok = np.einsum("ij,ij->i", smooth, n_cam) > 0.2
            n_cam[ok] = smooth[ok]
            # a pixel's footprint on the surface, in object units: depth / f, stretched by obliquity
            cos = np.abs(np.einsum("ij,ij->i", n_cam, x_cam)) / np.linalg.norm(x_cam, axis=1)
            footprint = hits.depth.reshape(-1)[flat_mask] / k.fx / np.maximum(cos, 0.25)
            albedo = self.surface.albedo(f, hits.bary, footprint)
        shade = shade_points(hits.points, x_cam, n_cam, self.part_ids[f], appearance, light, albedo)
        rgb = background.reshape(-1, 3).copy()
        rgb[flat_mask] = np.clip(np.rint(shade * 255.0), 0, 255).astype(np.uint8)
        normals = np.zeros((k.height * k.width, 3), dtype=np.float32)
        normals[flat_mask] = n_cam
        return RenderedView(
            rgb.reshape(k.height, k.width, 3),
            hits.depth,
            hits.mask,
            normals.reshape(k.height, k.width, 3),
            background_kind,
        )


def shade_points(
    x_canon: np.ndarray,
    x_cam: np.ndarray,
    n_cam: np.ndarray,
    parts: np.ndarray,
    app: Appearance,
    light: np.ndarray,
    albedo: np.ndarray | None = None,
) -> np.ndarray:
    """Ambient + Lambert + Blinn-Phong colour of M surface points: (M, 3) float64 in [0, 1].

    x_canon, x_cam: (M, 3) hit points (canonical / camera frame); n_cam: (M, 3) unit normals facing
    the camera; parts: (M,) part index into app.part_colors; light: (3,) unit vector to the light;
    albedo: (M, 3) the surface's own colours (a textured mesh), replacing the part colours and
    the procedural texture.
    """
    own = albedo is not None
    if not own:
        n_parts = len(app.part_colors)
        albedo = app.part_colors[np.clip(parts, 0, n_parts - 1)]
    if not own and app.texture_amplitude > 0 and len(app.texture_freqs):
        noise = np.sin(x_canon @ app.texture_freqs.T + app.texture_phases).mean(axis=1)
        albedo = albedo * (1.0 + app.texture_amplitude * noise)[:, None]
    view = -x_cam / np.linalg.norm(x_cam, axis=1, keepdims=True)
    ndotl = n_cam @ light
    lit = ndotl > 0
    half = view + light
    half /= np.maximum(np.linalg.norm(half, axis=1, keepdims=True), 1e-12)
    spec = np.where(lit, np.maximum(np.einsum("ij,ij->i", n_cam, half), 0.0) ** app.shininess, 0.0)
    color = albedo * (app.ambient + app.diffuse * np.maximum(ndotl, 0.0))[:, None] + app.specular * spec[:, None]
    return np.clip(color, 0.0, 1.0)


def hsv_to_rgb(hsv: np.ndarray) -> np.ndarray:
    """hsv: (N, 3) with h, s, v in [0, 1] -> (N, 3) RGB in [0, 1]."""
    img = np.asarray(hsv, dtype=np.float32).reshape(1, -1, 3) * np.array([360.0, 1.0, 1.0], dtype=np.float32)
    return cv2.cvtColor(img, cv2.COLOR_HSV2RGB).reshape(-1, 3).astype(np.float64)


def sample_appearance(n_parts: int, cfg: RenderConfig, rng: np.random.Generator) -> Appearance:
    """Random material for an object with n_parts parts."""
    if n_parts < 1:
        raise ValueError(f"n_parts must be >= 1, got {n_parts}")
    base_hue = rng.uniform()
    own = rng.uniform(size=n_parts) < cfg.part_color_spread
    hues = np.where(own, rng.uniform(size=n_parts), (base_hue + rng.normal(0.0, 0.03, n_parts)) % 1.0)
    sat = rng.uniform(*cfg.saturation_range, n_parts)
    val = rng.uniform(*cfg.value_range, n_parts)
    colors = hsv_to_rgb(np.stack([hues, sat, val], axis=1))
    textured = rng.uniform() < cfg.texture_probability
    n_tex = 6
    dirs = rng.normal(size=(n_tex, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    freqs = dirs * rng.uniform(*cfg.texture_frequency_range, n_tex)[:, None]
    return Appearance(
        part_colors=colors,
        ambient=float(rng.uniform(*cfg.ambient_range)),
        diffuse=float(rng.uniform(*cfg.diffuse_range)),
        specular=float(rng.uniform(*cfg.specular_range)),
        shininess=float(rng.uniform(*cfg.shininess_range)),
        texture_amplitude=float(rng.uniform(*cfg.texture_amplitude_range)) if textured else 0.0,
        texture_freqs=freqs,
        texture_phases=rng.uniform(0.0, 2.0 * math.pi, n_tex),
    )


def sample_light(cfg: RenderConfig, rng: np.random.Generator) -> np.ndarray:
    """Camera-frame unit vector towards a directional light, within light_cone_deg of the
    direction back to the camera (-z), uniform over the cap's solid angle: (3,) float64."""
    cos_max = math.cos(math.radians(cfg.light_cone_deg))
    cos_t = rng.uniform(cos_max, 1.0)
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    phi = rng.uniform(0.0, 2.0 * math.pi)
    return np.array([sin_t * math.cos(phi), sin_t * math.sin(phi), -cos_t])


def _random_color(rng: np.random.Generator) -> np.ndarray:
    return hsv_to_rgb(np.array([[rng.uniform(), rng.uniform(0.0, 0.7), rng.uniform(0.15, 1.0)]]))[0]


def _gradient(size: int, rng: np.random.Generator) -> np.ndarray:
    a, b = _random_color(rng), _random_color(rng)
    theta = rng.uniform(0.0, 2.0 * math.pi)
    coords = (np.arange(size) + 0.5) / size - 0.5
    s = math.cos(theta) * coords[None, :] + math.sin(theta) * coords[:, None]
    s = (s - s.min()) / max(s.max() - s.min(), 1e-9)
    return a * (1.0 - s[..., None]) + b * s[..., None]


def _smooth_noise(size: int, rng: np.random.Generator) -> np.ndarray:
    """Two octaves of bicubically upsampled value noise, (S, S) in about [0, 1]."""
    out = np.zeros((size, size), dtype=np.float32)
    for cells, weight in ((int(rng.integers(3, 8)), 0.65), (int(rng.integers(10, 24)), 0.35)):
        grid = rng.uniform(size=(cells, cells)).astype(np.float32)
        out += weight * cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
    return np.clip(out, 0.0, 1.0)


def make_background(kind: str, size: int, rng: np.random.Generator) -> np.ndarray:
    """A random S x S background of one kind: (S, S, 3) uint8.

    plain: one colour. gradient: a linear ramp between two colours. noise: smooth value noise
    between two colours. clutter: a photo-like stand-in (a gradient with random blurred,
    shaded rectangles, ellipses and bars, as out-of-focus objects behind the subject).
    """
    if kind not in BACKGROUNDS:
        raise ValueError(f"unknown background kind {kind!r}; expected one of {BACKGROUNDS}")
    if kind == "plain":
        img = np.broadcast_to(_random_color(rng), (size, size, 3))
    elif kind == "gradient":
        img = _gradient(size, rng)
    elif kind == "noise":
        a, b = _random_color(rng), _random_color(rng)
        s = _smooth_noise(size, rng)[..., None]
        img = a * (1.0 - s) + b * s
    else:
        img = _gradient(size, rng).astype(np.float32)
        for _ in range(int(rng.integers(4, 12))):
            color = tuple(float(x) for x in _random_color(rng))
            shape = rng.integers(0, 3)
            cx, cy = (int(v) for v in rng.integers(-size // 8, size + size // 8, 2))
            ext = max(2, int(rng.uniform(0.05, 0.45) * size))
            if shape == 0:
                x1, y1 = cx + int(rng.integers(2, ext + 1)), cy + int(rng.integers(2, ext + 1))
                cv2.rectangle(img, (cx, cy), (x1, y1), color, thickness=-1)
            elif shape == 1:
                axes = (ext // 2 + 1, int(rng.integers(1, ext // 2 + 2)))
                cv2.ellipse(img, (cx, cy), axes, float(rng.uniform(0, 180)), 0, 360, color, thickness=-1)
            else:
                end = (cx + int(rng.integers(-ext, ext + 1)), cy + int(rng.integers(-ext, ext + 1)))
                cv2.line(img, (cx, cy), end, color, thickness=max(1, ext // 8))
        shading = 0.75 + 0.5 * _smooth_noise(size, rng)[..., None]
        sigma = rng.uniform(0.5, 2.5) * size / 128.0
        img = cv2.GaussianBlur(img * shading, (0, 0), sigmaX=sigma)
        img += rng.normal(0.0, 0.015, img.shape).astype(np.float32)
    return np.clip(np.rint(np.asarray(img) * 255.0), 0, 255).astype(np.uint8)


def sample_background(cfg: RenderConfig, size: int, rng: np.random.Generator) -> tuple[str, np.ndarray]:
    """Draw a background kind by cfg.background_weights and render it: (kind, (S, S, 3) uint8)."""
    p = np.asarray(cfg.background_weights, dtype=np.float64)
    kind = cfg.background_kinds[int(rng.choice(len(p), p=p / p.sum()))]
    return kind, make_background(kind, size, rng)
