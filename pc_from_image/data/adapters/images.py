"""Photo and mask decoding with Pillow, and EXIF orientation.

Orientation follows Exif 2.3 tag 0x0112 as Pillow's ImageOps.exif_transpose applies it; to turn
a second image (a mask) the same way as a photo, the photo's orientation value is set on the
mask and exif_transpose does the rest, so the table of the eight orientations lives in Pillow only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

ORIENTATION_TAG = 0x0112
SWAPPING_ORIENTATIONS = (5, 6, 7, 8)  # displayed image = stored image turned by 90 degrees


def orientation_of(image) -> int:
    """EXIF orientation (1..8) of an open PIL image; 1 when absent or invalid."""
    value = image.getexif().get(ORIENTATION_TAG, 1)
    try:
        value = int(value)
    except (TypeError, ValueError):
        return 1
    return value if 1 <= value <= 8 else 1


def apply_orientation(image, orientation: int):
    """A new PIL image: `image` turned as EXIF `orientation` prescribes (1 = unchanged copy)."""
    from PIL import ImageOps

    if not 1 <= int(orientation) <= 8:
        raise ValueError(f"orientation must be in 1..8, got {orientation!r}")
    out = image.copy()
    out.getexif()[ORIENTATION_TAG] = int(orientation)  # getexif() is cached, exif_transpose reads the same object
    return ImageOps.exif_transpose(out)


def oriented_size(width: int, height: int, orientation: int) -> tuple[int, int]:
    """(width, height) of an image stored as width x height after applying `orientation`."""
    return (height, width) if orientation in SWAPPING_ORIENTATIONS else (width, height)


def alpha_mask(image, threshold: int = 127) -> np.ndarray | None:
    """(H, W) bool alpha > threshold of a PIL image with transparency; None if it has none or is fully opaque."""
    has_alpha = image.mode in ("RGBA", "LA", "PA", "RGBa", "La") or (image.mode in ("P", "L", "RGB") and "transparency" in image.info)
    if not has_alpha:
        return None
    alpha = np.asarray(image.convert("RGBA"))[..., 3]
    if alpha.min() == 255:
        return None
    return alpha > threshold


def mask_from_image(image, threshold: int = 127) -> np.ndarray:
    """(H, W) bool of a mask picture: luminance > threshold (white object on black)."""
    return np.asarray(image.convert("L")) > threshold


def rgb_array(image) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a PIL image (alpha dropped, palettes and grey expanded)."""
    return np.ascontiguousarray(np.asarray(image.convert("RGB"), dtype=np.uint8))


@dataclass
class LoadedPhoto:
    """A decoded photo. image: the PIL image in the orientation used; exif: the original Exif
    (focal tags); orientation: its EXIF orientation; stored_size: (W, H) as stored in the file."""

    image: object
    exif: object
    orientation: int
    stored_size: tuple[int, int]


def open_photo(path: str | Path, apply_exif: bool = True) -> LoadedPhoto:
    """Decode an image file; apply_exif turns it upright by its EXIF orientation."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    try:
        with Image.open(path) as im:
            im.load()
            exif = im.getexif()
            orientation = orientation_of(im)
            stored = im.size
            image = ImageOps.exif_transpose(im) if apply_exif else im.copy()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such image") from None
    except (UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"{path}: Pillow cannot decode it ({exc})") from None
    return LoadedPhoto(image, exif, orientation, stored)
