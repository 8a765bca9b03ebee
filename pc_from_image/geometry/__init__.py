"""Camera model and the geometry conventions every other module calls (docs/geometry.md)."""

from pc_from_image.geometry.camera import Intrinsics

__all__ = ["Intrinsics"]
