"""Camera model and the geometry conventions every other module calls (docs/geometry.md).

torch is imported lazily: `from pc_from_image.geometry import backproject` loads
projection.py (and torch) on first access only, so light callers (CLI, focal rules) stay fast.
"""

from pc_from_image.geometry.camera import CenterParams, Intrinsics
from pc_from_image.geometry.crop import crop_and_resize, crop_box_with_padding, mask_bbox, square_crop_box
from pc_from_image.geometry.focal import (
    DEFAULT_FOCAL_FACTOR,
    ExifFocalTags,
    FocalEstimate,
    default_focal,
    exif_focal_tags,
    focal_from_35mm,
    focal_from_focal_plane,
    focal_from_fov,
    focal_from_mm,
    focal_from_pixels,
    pix3d_focal_px,
    read_exif_focal_tags,
    resolve_focal,
)

_PROJECTION_NAMES = (
    "backproject",
    "backproject_list",
    "backproject_object",
    "camera_to_object",
    "center_camera_position",
    "center_from_camera_point",
    "object_to_camera",
    "pixel_centers",
    "project",
    "project_object",
    "stack_intrinsics",
)


def __getattr__(name: str):
    if name in _PROJECTION_NAMES:
        from pc_from_image.geometry import projection

        return getattr(projection, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CenterParams",
    "DEFAULT_FOCAL_FACTOR",
    "ExifFocalTags",
    "FocalEstimate",
    "Intrinsics",
    "crop_and_resize",
    "crop_box_with_padding",
    "default_focal",
    "exif_focal_tags",
    "focal_from_35mm",
    "focal_from_focal_plane",
    "focal_from_fov",
    "focal_from_mm",
    "focal_from_pixels",
    "mask_bbox",
    "pix3d_focal_px",
    "read_exif_focal_tags",
    "resolve_focal",
    "square_crop_box",
    *_PROJECTION_NAMES,
]
