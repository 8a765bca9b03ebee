"""Focal length in pixels from whatever the user or the photo provides (docs/geometry.md).

Every rule returns a `FocalEstimate(focal_px, source)`; `resolve_focal` applies the
project's order: explicit pixels; mm + sensor width; EXIF FocalLengthIn35mmFilm; EXIF
FocalLength + FocalPlaneXResolution; horizontal field of view; the default.
Pixels are assumed square (fx = fy = focal_px).

EXIF tag numbers and meanings are those of CIPA DC-008 (Exif 2.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from typing import Any, Mapping

# Exif 2.3 (CIPA DC-008) tag ids.
TAG_ORIENTATION = 0x0112  # IFD0
TAG_EXIF_IFD = 0x8769  # IFD0 pointer to the Exif IFD
TAG_FOCAL_LENGTH = 0x920A  # RATIONAL, mm
TAG_PIXEL_X_DIMENSION = 0xA002  # valid width of the recorded image
TAG_PIXEL_Y_DIMENSION = 0xA003
TAG_FOCAL_PLANE_X_RESOLUTION = 0xA20E  # pixels per unit along the recorded image width
TAG_FOCAL_PLANE_Y_RESOLUTION = 0xA20F
TAG_FOCAL_PLANE_RESOLUTION_UNIT = 0xA210  # 2 inch (default), 3 cm; TIFF/EP adds 4 mm, 5 um
TAG_FOCAL_LENGTH_35MM = 0xA405  # SHORT, mm, 0 = unknown

# Millimetres per FocalPlaneResolutionUnit. 2 and 3 are Exif 2.3; 4 and 5 are the
# TIFF/EP (ISO 12234-2) extensions some raw converters write. 1 ("no absolute unit")
# cannot give millimetres, so it is deliberately absent.
FOCAL_PLANE_UNIT_MM = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}
DEFAULT_FOCAL_PLANE_UNIT = 2  # Exif 2.3: default when the unit tag is absent

FILM_35MM_WIDTH_MM = 36.0
FILM_35MM_HEIGHT_MM = 24.0
FILM_35MM_DIAGONAL_MM = math.hypot(FILM_35MM_WIDTH_MM, FILM_35MM_HEIGHT_MM)  # 43.267 mm

# COLMAP's ImageReaderOptions.default_focal_length_factor: f = 1.2 * max(W, H) for a photo
# without focal EXIF, i.e. a field of view of 2*atan(1/2.4) = 45.2 degrees along the long side.
DEFAULT_FOCAL_FACTOR = 1.2

PIX3D_SENSOR_WIDTH_MM = 32.0

SOURCES = ("pixels", "mm+sensor", "exif:35mm", "exif:focal-plane", "fov", "default")


@dataclass(frozen=True)
class FocalEstimate:
    """A focal length and where it came from.

    focal_px: focal length in pixels of the image it was resolved for.
    source: one of SOURCES ("pixels", "mm+sensor", "exif:35mm", "exif:focal-plane", "fov", "default").
    """

    focal_px: float
    source: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.focal_px) and self.focal_px > 0):
            raise ValueError(f"focal_px must be finite and > 0, got {self.focal_px}")
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")


@dataclass(frozen=True)
class ExifFocalTags:
    """The EXIF fields the focal rules use; None where the photo lacks the tag (or it is 0).

    focal_35mm: FocalLengthIn35mmFilm, mm.
    focal_mm: FocalLength, mm.
    focal_plane_x_res: FocalPlaneXResolution, pixels per unit along the recorded width.
    focal_plane_unit: FocalPlaneResolutionUnit as stored (None = absent, i.e. inches).
    pixel_x_dimension: PixelXDimension, recorded image width in pixels.
    pixel_y_dimension: PixelYDimension, recorded image height in pixels.
    orientation: Orientation (1-8); 5-8 mean the displayed image is the stored one turned 90 degrees.
    """

    focal_35mm: float | None = None
    focal_mm: float | None = None
    focal_plane_x_res: float | None = None
    focal_plane_unit: int | None = None
    pixel_x_dimension: int | None = None
    pixel_y_dimension: int | None = None
    orientation: int | None = None


def _check_size(width: Any, height: Any) -> None:
    for name, value in (("width", width), ("height", height)):
        try:
            ok = float(value).is_integer() and value > 0 and not isinstance(value, bool)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")


def _check_positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def focal_from_pixels(focal_px: float) -> FocalEstimate:
    """An explicit focal length in pixels, validated."""
    return FocalEstimate(_check_positive("focal_px", focal_px), "pixels")


def focal_from_mm(focal_mm: float, sensor_mm: float, width: int) -> FocalEstimate:
    """f_px = focal_mm * width / sensor_mm.

    sensor_mm is the sensor extent along the image's x axis (the width of the image as
    given), so for a portrait photo from a landscape sensor it is the sensor's short side.
    """
    f = _check_positive("focal_mm", focal_mm)
    s = _check_positive("sensor_mm", sensor_mm)
    _check_size(width, 1)
    return FocalEstimate(f * width / s, "mm+sensor")


def pix3d_focal_px(focal_mm: float, width: int) -> float:
    """Pix3D's rule: `focal_length` is in mm on a 32 mm wide sensor, so f_px = f_mm * W / 32."""
    return focal_from_mm(focal_mm, PIX3D_SENSOR_WIDTH_MM, width).focal_px


def focal_from_35mm(focal_35mm: float, width: int, height: int, rule: str = "diagonal") -> FocalEstimate:
    """f_px from a 35 mm-equivalent focal length.

    rule "diagonal" (used by resolve_focal): equal diagonal angle of view, the definition of
    CIPA DCG-001 that camera makers follow: f_px = f35 * hypot(W, H) / hypot(36, 24).
    rule "long-side": equal angle of view along the long side: f_px = f35 * max(W, H) / 36.
    The two agree for 3:2 images; for 4:3 the long-side rule is 3.9 % shorter.
    """
    f35 = _check_positive("focal_35mm", focal_35mm)
    _check_size(width, height)
    if rule == "diagonal":
        return FocalEstimate(f35 * math.hypot(width, height) / FILM_35MM_DIAGONAL_MM, "exif:35mm")
    if rule == "long-side":
        return FocalEstimate(f35 * max(width, height) / FILM_35MM_WIDTH_MM, "exif:35mm")
    raise ValueError(f"rule must be 'diagonal' or 'long-side', got {rule!r}")


def focal_from_focal_plane(
    focal_mm: float,
    focal_plane_x_res: float,
    unit: int | None,
    width: int,
    height: int,
    pixel_x_dimension: int | None = None,
    orientation: int | None = None,
) -> FocalEstimate:
    """f_px = FocalLength * FocalPlaneXResolution / (mm per unit), rescaled to the present image.

    FocalPlaneXResolution counts pixels of the *recorded* image per unit along its stored
    width. If PixelXDimension (recorded width) is known and the present image has been
    resampled since, f_px is scaled by present stored width / PixelXDimension. width, height
    are of the image as used (after EXIF orientation); orientations 5-8 swap the axes back.
    """
    f = _check_positive("focal_mm", focal_mm)
    res = _check_positive("focal_plane_x_res", focal_plane_x_res)
    _check_size(width, height)
    unit = DEFAULT_FOCAL_PLANE_UNIT if unit is None else int(unit)
    if unit not in FOCAL_PLANE_UNIT_MM:
        raise ValueError(
            f"FocalPlaneResolutionUnit {unit} has no length in mm (known: {sorted(FOCAL_PLANE_UNIT_MM)})"
        )
    focal_px = f * res / FOCAL_PLANE_UNIT_MM[unit]
    if pixel_x_dimension is not None:
        recorded = _check_positive("pixel_x_dimension", pixel_x_dimension)
        stored_width = height if orientation in (5, 6, 7, 8) else width
        focal_px *= stored_width / recorded
    return FocalEstimate(focal_px, "exif:focal-plane")


def focal_from_fov(fov_deg: float, width: int) -> FocalEstimate:
    """f_px from the horizontal (along the image width) field of view: f = W / 2 / tan(fov / 2)."""
    fov = _check_positive("fov_deg", fov_deg)
    if fov >= 180.0:
        raise ValueError(f"fov_deg must be < 180 for a pinhole camera, got {fov_deg!r}")
    _check_size(width, 1)
    return FocalEstimate(width / 2.0 / math.tan(math.radians(fov) / 2.0), "fov")


def default_focal(width: int, height: int) -> FocalEstimate:
    """The fallback: f = 1.2 * max(W, H) (COLMAP's default; 45.2 degrees along the long side)."""
    _check_size(width, height)
    return FocalEstimate(DEFAULT_FOCAL_FACTOR * max(width, height), "default")


def _positive_or_none(value: Any) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    # Exif uses 0 for "unknown"; a rational with a zero denominator reads as nan.
    return v if math.isfinite(v) and v > 0 else None


def _int_or_none(value: Any) -> int | None:
    v = _positive_or_none(value)
    return None if v is None else int(v)


def exif_focal_tags(exif: Any) -> ExifFocalTags:
    """Extract the focal fields from a Pillow `Image.Exif` (IFD0 + Exif IFD), an open PIL image or a tag-id mapping.

    Tags are looked up in the Exif IFD first and in IFD0 second (some writers put them there).
    """
    if isinstance(exif, ExifFocalTags):
        return exif
    if hasattr(exif, "getexif"):  # an open PIL image
        exif = exif.getexif()
    if not isinstance(exif, Mapping) and not hasattr(exif, "get"):
        raise ValueError(f"exif must be a PIL Image.Exif, a mapping of tag ids or ExifFocalTags, got {type(exif)}")
    sub: Mapping = {}
    if hasattr(exif, "get_ifd"):
        sub = exif.get_ifd(TAG_EXIF_IFD) or {}
    elif isinstance(exif.get(TAG_EXIF_IFD), Mapping):
        sub = exif[TAG_EXIF_IFD]

    def tag(tid: int) -> Any:
        v = sub.get(tid)
        return exif.get(tid) if v is None else v

    return ExifFocalTags(
        focal_35mm=_positive_or_none(tag(TAG_FOCAL_LENGTH_35MM)),
        focal_mm=_positive_or_none(tag(TAG_FOCAL_LENGTH)),
        focal_plane_x_res=_positive_or_none(tag(TAG_FOCAL_PLANE_X_RESOLUTION)),
        focal_plane_unit=_int_or_none(tag(TAG_FOCAL_PLANE_RESOLUTION_UNIT)),
        pixel_x_dimension=_int_or_none(tag(TAG_PIXEL_X_DIMENSION)),
        pixel_y_dimension=_int_or_none(tag(TAG_PIXEL_Y_DIMENSION)),
        orientation=_int_or_none(tag(TAG_ORIENTATION)),
    )


def read_exif_focal_tags(image: Any) -> ExifFocalTags:
    """Focal EXIF fields of an image file (path) or an open PIL image, read with Pillow."""
    from PIL import Image

    if isinstance(image, (str, PathLike)):
        with Image.open(image) as im:
            return exif_focal_tags(im.getexif())
    if isinstance(image, Image.Image):
        return exif_focal_tags(image.getexif())
    raise ValueError(f"image must be a path or a PIL image, got {type(image)}")


def resolve_focal(
    width: int,
    height: int,
    focal_px: float | None = None,
    focal_mm: float | None = None,
    sensor_mm: float | None = None,
    fov_deg: float | None = None,
    exif: Any = None,
) -> FocalEstimate:
    """The focal length of a width x height image (as used, i.e. after EXIF orientation).

    Order: focal_px; focal_mm + sensor_mm; EXIF FocalLengthIn35mmFilm (diagonal rule);
    EXIF FocalLength + FocalPlaneXResolution; fov_deg (horizontal); default_focal.
    User-given values are validated even when a higher-priority source wins; EXIF fields
    that are missing, zero or unusable (unit "none") fall through to the next source.
    exif: PIL Image.Exif, an open PIL image, a mapping of tag ids, ExifFocalTags, or None.
    """
    _check_size(width, height)
    width, height = int(width), int(height)
    if (focal_mm is None) != (sensor_mm is None):
        raise ValueError(
            f"focal_mm and sensor_mm must be given together, got focal_mm={focal_mm!r}, sensor_mm={sensor_mm!r}"
        )
    # Validate every user value up front so a typo is reported even when another source wins.
    explicit = focal_from_pixels(focal_px) if focal_px is not None else None
    from_mm = focal_from_mm(focal_mm, sensor_mm, width) if focal_mm is not None else None
    from_fov = focal_from_fov(fov_deg, width) if fov_deg is not None else None
    if explicit is not None:
        return explicit
    if from_mm is not None:
        return from_mm
    if exif is not None:
        tags = exif_focal_tags(exif)
        if tags.focal_35mm is not None:
            return focal_from_35mm(tags.focal_35mm, width, height, rule="diagonal")
        if (
            tags.focal_mm is not None
            and tags.focal_plane_x_res is not None
            and (tags.focal_plane_unit is None or tags.focal_plane_unit in FOCAL_PLANE_UNIT_MM)
        ):
            return focal_from_focal_plane(
                tags.focal_mm,
                tags.focal_plane_x_res,
                tags.focal_plane_unit,
                width,
                height,
                pixel_x_dimension=tags.pixel_x_dimension,
                orientation=tags.orientation,
            )
    if from_fov is not None:
        return from_fov
    return default_focal(width, height)
