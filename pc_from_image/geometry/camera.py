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
