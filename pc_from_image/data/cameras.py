"""Camera sampling for the synthetic renders: where each of an object's views looks from.

A view's pose maps the canonical mesh frame (+y up, front +z, unit bounding sphere at the
origin) into that view's camera frame (OpenCV: x right, y down, z forward):

    X_obj = R @ X_canon            (the view-centred object frame: camera axes, origin at the
    X_cam = X_obj + c = R @ X_canon + c      object centre, unit = bounding-sphere radius)

so `c` is the object centre in camera coordinates and the camera sits at P = -R.T @ c in the
canonical frame. Azimuth 0 looks at the front (+z) of the object; elevation > 0 looks down on it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pc_from_image.geometry.camera import Intrinsics


@dataclass(frozen=True)
class CameraConfig:
    """Ranges the per-view cameras are drawn from (uniformly unless noted)."""

    views: int = 12  # views per object (the paper renders 12)
    azimuth_range_deg: tuple[float, float] = (0.0, 360.0)  # azimuth about +y; 0 = front (+z)
    stratified_azimuth: bool = True  # one azimuth per equal sector (all-round coverage) instead of i.i.d.
    elevation_range_deg: tuple[float, float] = (-10.0, 40.0)  # camera height angle above the object's equator
    distance_range: tuple[float, float] = (2.6, 3.4)  # camera-to-centre distance in bounding-sphere radii
    fov_range_deg: tuple[float, float] = (48.0, 58.0)  # horizontal (= vertical, square image) field of view
    look_at_jitter: float = 0.05  # the camera looks at a point uniform in a ball of this radius (radii) around the centre
    require_fit: bool = True  # reject ranges for which the bounding sphere could leave the frame
    min_mask_pixels: int = 20  # a view whose silhouette has fewer pixels gets a new camera from these ranges (thin models seen edge-on); 0 = keep every draw
    max_redraws: int = 10  # new cameras tried for such a view; the one with the largest silhouette is kept

    def __post_init__(self) -> None:
        if self.views < 1:
            raise ValueError(f"views must be >= 1, got {self.views}")
        for name in ("azimuth_range_deg", "elevation_range_deg", "distance_range", "fov_range_deg"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name} must be (low, high) with low <= high, got ({lo}, {hi})")
        el_lo, el_hi = self.elevation_range_deg
        if el_lo <= -85.0 or el_hi >= 85.0:
            raise ValueError(f"elevation_range_deg must lie inside (-85, 85) (the up vector degenerates at the poles), got {self.elevation_range_deg}")
        fov_lo, fov_hi = self.fov_range_deg
        if fov_lo <= 1.0 or fov_hi >= 170.0:
            raise ValueError(f"fov_range_deg must lie inside (1, 170), got {self.fov_range_deg}")
        if self.min_mask_pixels < 0 or self.max_redraws < 0:
            raise ValueError(f"min_mask_pixels and max_redraws must be >= 0, got {self.min_mask_pixels} and {self.max_redraws}")
        if self.look_at_jitter < 0:
            raise ValueError(f"look_at_jitter must be >= 0, got {self.look_at_jitter}")
        d_lo = self.distance_range[0]
        if d_lo <= 1.0 + self.look_at_jitter:
            raise ValueError(f"distance_range must start beyond 1 + look_at_jitter (camera outside the bounding sphere), got {self.distance_range}")
        if self.require_fit:
            # Worst case: nearest camera, narrowest FOV. The sphere's cone (half-angle asin(1/d)),
            # tilted by at most asin(jitter/d), must fit the frustum's inscribed cone (half-FOV).
            need = math.degrees(math.asin(1.0 / d_lo) + math.asin(self.look_at_jitter / d_lo))
            if need > fov_lo / 2.0:
                raise ValueError(
                    f"the bounding sphere may leave the frame: at distance {d_lo} it needs a FOV of at least "
                    f"{2 * need:.2f} deg but fov_range_deg starts at {fov_lo}; raise the distance or the FOV, "
                    "or set require_fit=False"
                )


@dataclass(frozen=True)
class ViewCamera:
    """One view: intrinsics of the S x S render and the canonical -> camera pose.

    R: (3, 3) float64, rows are the camera axes in canonical coordinates. c: (3,) float64, the
    object centre in camera coordinates. X_cam = R @ X_canon + c.
    """

    intrinsics: Intrinsics
    R: np.ndarray
    c: np.ndarray
    azimuth_deg: float
    elevation_deg: float
    distance: float
    fov_deg: float

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the canonical frame: (3,) float64."""
        return -self.R.T @ self.c


def look_at(position: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 1.0, 0.0])) -> np.ndarray:
    """Rotation whose rows are OpenCV camera axes (x right, y down, z forward) in world coordinates.

    position, target, up: (3,). Returns R: (3, 3) float64 with X_cam = R @ (X_world - position).
    """
    position = np.asarray(position, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    up = np.asarray(up, dtype=np.float64)
    if position.shape != (3,) or target.shape != (3,) or up.shape != (3,):
        raise ValueError(f"position, target and up must have shape (3,), got {position.shape}, {target.shape}, {up.shape}")
    forward = target - position
    norm = np.linalg.norm(forward)
    if norm < 1e-12:
        raise ValueError("look_at: position and target coincide")
    z = forward / norm
    x = np.cross(z, up)
    xn = np.linalg.norm(x)
    if xn < 1e-9:
        raise ValueError("look_at: viewing direction is parallel to the up vector")
    x /= xn
    y = np.cross(z, x)  # points down in the image when `up` is the world's up
    return np.stack([x, y, z])


def spherical_position(azimuth_deg: float, elevation_deg: float, distance: float) -> np.ndarray:
    """Camera position in the canonical frame: (3,). Azimuth 0 -> on +z; elevation 90 -> on +y."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return distance * np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])


def make_view(
    size: int,
    azimuth_deg: float,
    elevation_deg: float,
    distance: float,
    fov_deg: float,
    target: np.ndarray = np.zeros(3),
) -> ViewCamera:
    """A square S x S pinhole view with its principal point at the image centre."""
    if size < 1:
        raise ValueError(f"size must be >= 1, got {size}")
    focal = (size / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
    intr = Intrinsics.from_focal(focal, size, size)
    position = spherical_position(azimuth_deg, elevation_deg, distance)
    R = look_at(position, np.asarray(target, dtype=np.float64))
    c = -R @ position
    return ViewCamera(intr, R, c, float(azimuth_deg), float(elevation_deg), float(distance), float(fov_deg))


def sample_views(cfg: CameraConfig, size: int, rng: np.random.Generator) -> list[ViewCamera]:
    """cfg.views cameras for one object, drawn from `rng` (the only source of randomness)."""
    n = cfg.views
    az_lo, az_hi = cfg.azimuth_range_deg
    if cfg.stratified_azimuth:
        az = az_lo + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * (az_hi - az_lo) / n
    else:
        az = rng.uniform(az_lo, az_hi, n)
    el = rng.uniform(*cfg.elevation_range_deg, n)
    dist = rng.uniform(*cfg.distance_range, n)
    fov = rng.uniform(*cfg.fov_range_deg, n)
    # uniform in the ball: random direction, radius ~ r_max * U^(1/3)
    dirs = rng.normal(size=(n, 3))
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
    radii = cfg.look_at_jitter * rng.uniform(0.0, 1.0, n) ** (1.0 / 3.0)
    targets = dirs * radii[:, None]
    return [make_view(size, az[i] % 360.0, el[i], dist[i], fov[i], targets[i]) for i in range(n)]


def crop_to_object(
    camera: ViewCamera, vertices: np.ndarray, size: int, margin: float, oversample: int = 4
) -> ViewCamera:
    """The view re-framed as the square crop around the object's silhouette, at size x size.

    vertices: (V, 3) canonical mesh vertices. The silhouette's bounding box is the box of the
    projected vertices (self-occlusion never shrinks a silhouette), taken in a virtual frame
    `oversample` times finer than `size` so the integer crop box is not coarser than a final
    pixel. The crop follows geometry.crop.square_crop_box, the rule preprocessing applies to
    photos, so synthetic and real inputs are framed alike.
    """
    from pc_from_image.geometry.crop import square_crop_box

    virtual = camera.intrinsics.resize(size * oversample, size * oversample)
    x_cam = np.asarray(vertices, dtype=np.float64) @ camera.R.T + camera.c
    if np.any(x_cam[:, 2] <= 0):
        raise ValueError("crop_to_object: part of the mesh is behind the camera")
    u = virtual.fx * x_cam[:, 0] / x_cam[:, 2] + virtual.cx
    v = virtual.fy * x_cam[:, 1] / x_cam[:, 2] + virtual.cy
    bbox = (
        max(int(math.floor(u.min())), 0),
        max(int(math.floor(v.min())), 0),
        min(int(math.ceil(u.max())), virtual.width),
        min(int(math.ceil(v.max())), virtual.height),
    )
    x0, y0, side = square_crop_box(bbox, virtual.width, virtual.height, margin)
    intr = virtual.crop(x0, y0, side, side).resize(size, size)
    return dataclasses.replace(camera, intrinsics=intr)
