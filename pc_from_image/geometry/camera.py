"""Pinhole intrinsics that are carried exactly through crop, pad and resize.

Conventions (see docs/geometry.md): OpenCV camera frame (x right, y down, z forward);
continuous pixel coordinates in which pixel (u, v) covers [u, u+1) x [v, v+1), so its
centre is (u + 0.5, v + 0.5). With that convention crop and pad are pure shifts and a
resize is a pure scale of (fx, fy, cx, cy): no half-pixel corrections are needed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of one image, in pixels of that image.

    fx, fy: focal lengths in pixels. cx, cy: principal point in continuous pixel
    coordinates (image centre = (width/2, height/2)). width, height: image size in pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")

    @classmethod
    def from_focal(cls, focal_px: float, width: int, height: int) -> "Intrinsics":
        """Square pixels, principal point at the image centre."""
        return cls(float(focal_px), float(focal_px), width / 2.0, height / 2.0, int(width), int(height))

    def crop(self, x0: int, y0: int, width: int, height: int) -> "Intrinsics":
        """Intrinsics of the window [x0, x0+width) x [y0, y0+height); the window may leave the image."""
        return replace(self, cx=self.cx - x0, cy=self.cy - y0, width=int(width), height=int(height))

    def pad(self, left: int, top: int, right: int, bottom: int) -> "Intrinsics":
        """Intrinsics after adding borders of the given sizes (pixels)."""
        return replace(
            self,
            cx=self.cx + left,
            cy=self.cy + top,
            width=self.width + left + right,
            height=self.height + top + bottom,
        )

    def resize(self, width: int, height: int) -> "Intrinsics":
        """Intrinsics after resampling the whole image to width x height (any aspect change)."""
        sx = width / self.width
        sy = height / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, int(width), int(height))

    def matrix(self) -> np.ndarray:
        """K: (3, 3) float64."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def as_vector(self) -> np.ndarray:
        """(4,) float64 [fx, fy, cx, cy], the layout the batched torch functions take."""
        return np.array([self.fx, self.fy, self.cx, self.cy], dtype=np.float64)

    def fov_x_deg(self) -> float:
        """Horizontal field of view in degrees."""
        return float(np.degrees(2.0 * np.arctan(self.width / (2.0 * self.fx))))

    def to_dict(self) -> dict:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "width": self.width, "height": self.height}


@dataclass(frozen=True)
class CenterParams:
    """Where the object's centre sits in one image (the object-frame parametrisation, docs/geometry.md).

    u_c, v_c: continuous pixel coordinates of the projected bounding-sphere centre.
    z_c: depth of the centre in object units (bounding-sphere radius = 1), always > 0.
    The batched torch layout is a (B, 3) tensor of (u_c, v_c, z_c) rows.
    """

    u_c: float
    v_c: float
    z_c: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.u_c) and np.isfinite(self.v_c)):
            raise ValueError(f"u_c, v_c must be finite, got ({self.u_c}, {self.v_c})")
        if not (np.isfinite(self.z_c) and self.z_c > 0):
            raise ValueError(f"z_c must be finite and > 0 (centre in front of the camera), got {self.z_c}")

    @classmethod
    def from_camera_point(cls, c: np.ndarray, K: Intrinsics, radius: float = 1.0) -> "CenterParams":
        """From the camera-frame centre c (3,), in the units of radius."""
        x, y, z = (float(v) for v in np.asarray(c, dtype=np.float64).reshape(3))
        if not z > 0:
            raise ValueError(f"centre must be in front of the camera (z > 0), got z = {z}")
        if not radius > 0:
            raise ValueError(f"radius must be > 0, got {radius}")
        return cls(K.fx * x / z + K.cx, K.fy * y / z + K.cy, z / radius)

    def camera_position(self, K: Intrinsics) -> np.ndarray:
        """(3,) camera-frame centre in object units: ((u_c - cx) / fx * z_c, (v_c - cy) / fy * z_c, z_c)."""
        return np.array([(self.u_c - K.cx) / K.fx * self.z_c, (self.v_c - K.cy) / K.fy * self.z_c, self.z_c])

    def to_image(self, K_old: Intrinsics, K_new: Intrinsics) -> "CenterParams":
        """The same centre in an image derived by crop / pad / resize (K_old -> K_new); z_c is unchanged."""
        return CenterParams(
            K_new.cx + K_new.fx * (self.u_c - K_old.cx) / K_old.fx,
            K_new.cy + K_new.fy * (self.v_c - K_old.cy) / K_old.fy,
            self.z_c,
        )

    def as_vector(self) -> np.ndarray:
        """(3,) float64 (u_c, v_c, z_c), one row of the batched (B, 3) layout."""
        return np.array([self.u_c, self.v_c, self.z_c], dtype=np.float64)
