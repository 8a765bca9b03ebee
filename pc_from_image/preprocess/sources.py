"""Where a photo and its mask come from: a file, a PIL image, or a numpy array.

``prepare`` works on a PhotoSource, so a photo given in memory goes through exactly the steps a
file does. The rules for in-memory inputs (docs/reconstruct.md, "Python"):

- a PIL image is treated like the file it was opened from: its EXIF orientation is applied and
  its EXIF focal tags are read; an RGBA / LA / PA / transparent-palette image has an alpha mask.
- an array is (H, W, 3) uint8 RGB or (H, W, 4) uint8 RGBA, already upright.
- an in-memory photo is always decoded at full size (there is no file to decode at 1/8).

Masks given in memory must be of the upright photo's size. A PIL mask follows the mask-file
rules of ``io.images.mask_values`` (after its own EXIF orientation); an array mask is (H, W):
bool as given, integers > 0 (like 8-bit mask files: 0/1 and 0/255 both work), floats > 0.5
(probability maps).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_from_image.io.images import (
    ImageFileError,
    PhotoInfo,
    Upright,
    apply_orientation,
    load_upright,
    mask_values,
    orientation_of,
    probe_photo,
)

ARRAY_LABEL = Path("<array>")  # what messages and the sidecar call an in-memory photo
PIL_LABEL = Path("<PIL image>")
MASK_ARRAY_LABEL = Path("<mask array>")
FLOAT_MASK_THRESHOLD = 0.5


def is_path(value: object) -> bool:
    """A file path (str or os.PathLike), as opposed to an in-memory image."""
    return isinstance(value, (str, os.PathLike))


def _is_pil(value: object) -> bool:
    from PIL import Image

    return isinstance(value, Image.Image)


@dataclass
class PhotoSource:
    """A photo to reconstruct. info: its header (sizes, orientation, EXIF focal tags); image: the
    upright PIL image when the photo is in memory, None for a file (decoded on demand)."""

    info: PhotoInfo
    image: object | None = None

    @property
    def in_memory(self) -> bool:
        return self.image is not None

    def upright(self, scale: int = 1) -> Upright:
        """The upright photo decoded at 1/scale (in-memory photos: always the whole image, scale 1)."""
        if self.image is None:
            return load_upright(self.info, scale)
        return Upright(self.image, 1, (0, 0), self.info.size)


def open_photo(image: object) -> PhotoSource:
    """A path, a PIL image or an (H, W, 3|4) uint8 array -> PhotoSource.

    Raises ImageFileError for unusable files and ValueError for arrays of another shape / dtype.
    """
    if is_path(image):
        return PhotoSource(probe_photo(Path(image)))
    if _is_pil(image):
        return _from_pil(image, PIL_LABEL)
    if isinstance(image, np.ndarray):
        return _from_pil(_array_image(image), ARRAY_LABEL)
    raise TypeError(f"image must be a file path, a PIL image or an (H, W, 3) uint8 array, got {type(image).__name__}")


def _array_image(array: np.ndarray):
    from PIL import Image

    if array.ndim != 3 or array.shape[2] not in (3, 4) or array.shape[0] < 1 or array.shape[1] < 1:
        raise ValueError(f"image array must be (H, W, 3) RGB or (H, W, 4) RGBA, got shape {array.shape}")
    if array.dtype != np.uint8:
        raise ValueError(f"image array must be uint8 (0..255), got dtype {array.dtype}; convert with (x * 255).round().astype(np.uint8) for floats in [0, 1]")
    return Image.fromarray(np.ascontiguousarray(array), mode="RGB" if array.shape[2] == 3 else "RGBA")


def _from_pil(image, label: Path) -> PhotoSource:
    from pc_from_image.geometry.focal import ExifFocalTags, exif_focal_tags

    try:
        orientation = orientation_of(image)
        exif = exif_focal_tags(image.getexif())
    except Exception:  # noqa: BLE001 - a damaged EXIF block must not hide the pixels (as for files)
        orientation, exif = 1, ExifFocalTags()
    stored = (int(image.size[0]), int(image.size[1]))
    upright = apply_orientation(image, orientation) if orientation != 1 else image
    alpha = image.mode in ("RGBA", "LA", "PA", "RGBa", "La") or "transparency" in image.info
    info = PhotoInfo(label, stored, orientation, (int(upright.size[0]), int(upright.size[1])), str(image.format or "in-memory"), str(image.mode), exif, alpha)
    return PhotoSource(info, upright)


def mask_from_memory(mask: object, size: tuple[int, int]) -> tuple[np.ndarray, str, Path]:
    """An in-memory mask (PIL image or array) -> ((H, W) bool, the rule used, its label for messages).

    size: (W, H) of the upright photo. Raises ImageFileError naming the mask when its size differs.
    """
    if _is_pil(mask):
        orientation = orientation_of(mask)
        turned = apply_orientation(mask, orientation) if orientation != 1 else mask
        values = mask_values(turned, lossy=mask.format in ("JPEG", "MPO"))
        label, rule = PIL_LABEL, "PIL mask: the mask-file rules"
    elif isinstance(mask, np.ndarray):
        label = MASK_ARRAY_LABEL
        if mask.ndim != 2:
            raise ValueError(f"mask array must be (H, W), got shape {mask.shape}")
        if mask.dtype == np.bool_:
            values, rule = mask.copy(), "bool array"
        elif np.issubdtype(mask.dtype, np.integer):
            values, rule = mask > 0, "array > 0"
        elif np.issubdtype(mask.dtype, np.floating):
            values, rule = np.nan_to_num(mask) > FLOAT_MASK_THRESHOLD, f"array > {FLOAT_MASK_THRESHOLD}"
        else:
            raise ValueError(f"mask array must be bool, integer or float, got dtype {mask.dtype}")
    else:
        raise TypeError(f"mask must be a file path, a PIL image, an (H, W) array, 'auto' or None, got {type(mask).__name__}")
    if values.shape != (size[1], size[0]):
        raise ImageFileError(label, f"mask is {values.shape[1]}x{values.shape[0]}, photo is {size[0]}x{size[1]}", "give a mask of the photo's size")
    return np.ascontiguousarray(values, dtype=bool), rule, label
