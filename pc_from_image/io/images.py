"""Photos and masks as every reader of the project sees them: upright, RGB, decoded at a bounded size.

This is the one place photos and masks are decoded: `pcfi reconstruct` (preprocess.prepare), the
folder adapter (through prepare) and the Pix3D adapter all call it, so a photo gives the same
pixels and the same mask whichever way it comes in. Decoding is done by Pillow; EXIF orientation
by ``ImageOps.exif_transpose`` (``apply_orientation``: to turn a second image, a mask, the same
way as a photo, the photo's orientation value is set on it and exif_transpose does the rest, so
the table of the eight orientations lives in Pillow only).

Memory stays bounded on huge photos: ``load_upright(path, scale)`` decodes a JPEG directly at
1/scale (libjpeg DCT scaling through ``Image.draft``, scale 1, 2, 4 or 8), so an 8000 x 6000
photo never exists at full size. Pixel (i, j) of the result covers the full-size upright window
[x0 + s*i, x0 + s*(i+1)) x [y0 + s*j, y0 + s*(j+1)): a pure scale plus an integer shift, so the
intrinsics are carried exactly (``Upright.intrinsics``). libjpeg scales by whole 8/s blocks and
keeps a partial block at the stored right / bottom edge when the size is not divisible by s;
that partial column / row is dropped before orienting (it would otherwise break the pure scale
after a flip), which is where the shift (x0, y0) comes from.

Photo pixels (``rgb_array``): 8-bit modes as Pillow converts them to RGB; 16-bit samples keep
their high byte (v >> 8), the rule Pillow itself applies when it decodes a 16-bit RGB(A) PNG, so
a 16-bit grey photo and the same photo stored as 16-bit RGB give the same pixels; 32-bit float
grey in [0, 1] (or else [0, 65535]) is scaled to 0..255. The alpha channel of a photo
(``photo_alpha_mask``) is its mask where it is not fully opaque: object where alpha > 127.

Mask files (``mask_from_file``) become bool arrays by these rules:

| mask file | object pixels |
|---|---|
| 1-bit (mode "1") | value 1 |
| with a (not fully opaque) alpha channel | alpha > 127 |
| 8-bit grey, RGB, palette (lossless formats: PNG, BMP, TIFF, WebP) | grey value > 0 |
| 16-bit / 32-bit grey | value > 0 |
| JPEG (lossy: compression noise in the background) | grey value > 127 |

"> 0" accepts 0/1 label maps as well as 0/255 and 0/65535 masks; an anti-aliased edge counts
as object (at most one pixel of growth).
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.geometry.focal import ExifFocalTags, exif_focal_tags
from pc_from_image.io.errors import InputFileError

ALPHA_THRESHOLD = 127  # alpha channels: object where alpha > 127
LOSSY_MASK_THRESHOLD = 127  # JPEG masks: object where grey > 127
JPEG_SCALES = (8, 4, 2, 1)  # the DCT scalings libjpeg offers through Image.draft
_LOSSY_FORMATS = ("JPEG", "MPO")
ORIENTATION_TAG = 0x0112  # Exif 2.3 Orientation
SWAPPING_ORIENTATIONS = (5, 6, 7, 8)  # displayed image = stored image turned by 90 degrees
_SIXTEEN_BIT_MODES = ("I;16", "I;16L", "I;16B", "I;16N", "I")
_ALPHA_MODES = ("RGBA", "LA", "PA", "RGBa", "La")
_FIX_IMAGE = "give a JPEG, PNG, BMP, TIFF or WebP image"


class ImageFileError(InputFileError):
    """A photo or mask that cannot be used: missing, not an image, truncated, wrong size, empty mask."""


def orientation_of(image) -> int:
    """EXIF orientation (1..8) of an open PIL image; 1 when absent or invalid."""
    value = image.getexif().get(ORIENTATION_TAG, 1)
    try:
        value = int(value)
    except (TypeError, ValueError):
        return 1
    return value if 1 <= value <= 8 else 1


def apply_orientation(image, orientation: int):
    """A new PIL image: ``image`` turned as EXIF ``orientation`` prescribes (1 = unchanged copy)."""
    from PIL import ImageOps

    if not 1 <= int(orientation) <= 8:
        raise ValueError(f"orientation must be in 1..8, got {orientation!r}")
    out = image.copy()
    out.getexif()[ORIENTATION_TAG] = int(orientation)  # getexif() is cached, exif_transpose reads the same object
    return ImageOps.exif_transpose(out)


def oriented_size(width: int, height: int, orientation: int) -> tuple[int, int]:
    """(width, height) of an image stored as width x height after applying ``orientation``."""
    return (height, width) if orientation in SWAPPING_ORIENTATIONS else (width, height)


@dataclass(frozen=True)
class PhotoInfo:
    """What the header of an image file says, without decoding its pixels.

    stored_size: (W, H) as stored; orientation: EXIF orientation 1..8; size: (W, H) upright;
    format: Pillow's format name ("JPEG", "PNG", ...); mode: Pillow's mode; exif: the focal tags
    (geometry.focal.ExifFocalTags, read while the file is open, for resolve_focal);
    may_have_alpha: the mode or a transparency entry allows an alpha mask (decode to know).
    """

    path: Path
    stored_size: tuple[int, int]
    orientation: int
    size: tuple[int, int]
    format: str
    mode: str
    exif: object
    may_have_alpha: bool = False

    def as_stored(self) -> "PhotoInfo":
        """This header with its EXIF orientation ignored: load_upright then gives the stored pixels
        (for data sets whose annotations were made on them, e.g. Pix3D records of the stored size)."""
        return dataclasses.replace(self, orientation=1, size=self.stored_size)


@dataclass
class Upright:
    """An upright photo decoded at 1/scale: image (PIL) covers the full-size upright window
    [x0, x0 + scale * w) x [y0, y0 + scale * h), origin = (x0, y0), full_size = (W, H) upright."""

    image: object
    scale: int
    origin: tuple[int, int]
    full_size: tuple[int, int]

    def intrinsics(self, K_full: Intrinsics) -> Intrinsics:
        """K of this decoded image from K of the full-size upright photo (exact: shift, then 1/scale)."""
        if (K_full.width, K_full.height) != tuple(self.full_size):
            raise ValueError(f"K is for {K_full.width}x{K_full.height}, the photo is {self.full_size[0]}x{self.full_size[1]}")
        w, h = self.image.size
        s = self.scale
        return K_full.crop(self.origin[0], self.origin[1], w * s, h * s).resize(w, h)


def _open(path: Path):
    from PIL import Image, UnidentifiedImageError

    if not path.exists():
        raise ImageFileError(path, "no such file", "check the path")
    if path.is_dir():
        raise ImageFileError(path, "is a directory, not an image file", "give the path of an image")
    try:
        with warnings.catch_warnings():
            # Huge photos are fine here: they are decoded at 1/8 (JPEG) and never converted to floats.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            return Image.open(path)
    except UnidentifiedImageError:
        raise ImageFileError(path, "not an image Pillow can read (unknown or damaged header)", _FIX_IMAGE) from None
    except Image.DecompressionBombError as exc:
        raise ImageFileError(path, f"too many pixels ({exc})", "downscale the photo first") from None
    except PermissionError as exc:
        raise ImageFileError(path, f"cannot be opened ({exc.strerror})", "check the file's permissions") from None
    except (OSError, SyntaxError, ValueError) as exc:  # Pillow's readers raise these for a damaged header
        raise _decode_error(path, exc) from None


def probe_photo(path: str | os.PathLike[str]) -> PhotoInfo:
    """Header of an image file: sizes, orientation, format, mode and EXIF (pixels not decoded)."""
    path = Path(path)
    with _open(path) as im:
        try:
            exif = exif_focal_tags(im.getexif())
            orientation = orientation_of(im)
        except Exception:  # noqa: BLE001 - a damaged EXIF block must not hide the pixels
            exif, orientation = ExifFocalTags(), 1
        stored = (int(im.size[0]), int(im.size[1]))
        if stored[0] <= 0 or stored[1] <= 0:
            raise ImageFileError(path, f"has an empty size {stored[0]}x{stored[1]}", _FIX_IMAGE)
        alpha = im.mode in _ALPHA_MODES or "transparency" in im.info
        size = oriented_size(*stored, orientation)
        return PhotoInfo(path, stored, orientation, size, str(im.format), str(im.mode), exif, alpha)


def _kept_corner(orientation: int) -> tuple[bool, bool]:
    """Where the stored top-left corner ends up after orienting: (at the right?, at the bottom?).

    Read off Pillow's own transpose of a 2 x 2 image, so no orientation table is written here.
    """
    from PIL import Image

    probe = Image.fromarray(np.array([[255, 0], [0, 0]], dtype=np.uint8))
    turned = np.asarray(apply_orientation(probe, orientation))
    row, col = np.argwhere(turned == 255)[0]
    return bool(col == 1), bool(row == 1)


def _decode_error(path: Path, exc: Exception) -> ImageFileError:
    reason = str(exc) or type(exc).__name__
    return ImageFileError(path, f"cannot be decoded, truncated or corrupt ({reason})", "re-export or re-download the image")


def load_upright(info: PhotoInfo, scale: int = 1) -> Upright:
    """Decode the photo upright at 1/scale (see the module docstring).

    scale: 1, or 2, 4, 8 for a JPEG (DCT scaling); other formats are always decoded at scale 1.
    Raises ImageFileError for truncated / corrupt pixel data.
    """
    if scale not in JPEG_SCALES:
        raise ValueError(f"scale must be one of {JPEG_SCALES}, got {scale!r}")
    path = info.path
    with _open(path) as im:
        if scale > 1 and im.format != "JPEG":
            raise ValueError(f"{path}: only JPEG files can be decoded at 1/{scale}; use scale 1")
        try:
            if scale > 1:
                w, h = im.size
                im.draft(None, (w // scale, h // scale))
                got = im.decoderconfig[0] if im.decoderconfig else 1
                if got != scale or im.size != (-(-w // scale), -(-h // scale)):
                    raise RuntimeError(f"libjpeg gave scale {got} and size {im.size} for 1/{scale} of {w}x{h}")
            im.load()
            decoded = im.copy()
        except (OSError, SyntaxError, ValueError) as exc:
            raise _decode_error(path, exc) from None
    origin = (0, 0)
    if scale > 1:
        sw, sh = info.stored_size
        kw, kh = sw // scale, sh // scale  # whole blocks only
        if (kw, kh) != decoded.size:
            decoded = decoded.crop((0, 0, kw, kh))
        at_right, at_bottom = _kept_corner(info.orientation)
        fw, fh = info.size
        tw, th = oriented_size(kw * scale, kh * scale, info.orientation)
        origin = (fw - tw if at_right else 0, fh - th if at_bottom else 0)
    if info.orientation != 1:
        decoded = apply_orientation(decoded, info.orientation)
    return Upright(decoded, scale, origin, info.size)


def rgb_array(image) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a PIL image of any mode (module docstring: 16-bit keeps the high byte, alpha dropped)."""
    mode = image.mode
    if mode in _SIXTEEN_BIT_MODES:
        grey = np.asarray(image).astype(np.int64)
        grey = np.clip(grey >> 8, 0, 255).astype(np.uint8)
        return np.ascontiguousarray(np.repeat(grey[..., None], 3, axis=2))
    if mode == "F":
        grey = np.asarray(image).astype(np.float64)
        top = 1.0 if grey.size == 0 or np.nanmax(grey) <= 1.0 else 65535.0
        grey = np.clip(np.round(np.nan_to_num(grey) / top * 255.0), 0, 255).astype(np.uint8)
        return np.ascontiguousarray(np.repeat(grey[..., None], 3, axis=2))
    return np.ascontiguousarray(np.asarray(image.convert("RGB"), dtype=np.uint8))


def photo_alpha_mask(image) -> np.ndarray | None:
    """(H, W) bool alpha > 127 of a PIL image with transparency; None without alpha or when fully opaque."""
    has_alpha = image.mode in _ALPHA_MODES or (image.mode in ("P", "L", "RGB") and "transparency" in image.info)
    if not has_alpha:
        return None
    alpha = np.asarray(image.convert("RGBA"))[..., 3]
    if alpha.min() == 255:
        return None
    return alpha > ALPHA_THRESHOLD


def mask_values(image, lossy: bool) -> np.ndarray:
    """(H, W) bool of a decoded mask picture by the module docstring's rules."""
    if image.mode == "1":
        return np.asarray(image, dtype=bool).copy()
    alpha = photo_alpha_mask(image)
    if alpha is not None:
        return alpha
    if image.mode in _SIXTEEN_BIT_MODES or image.mode == "F":
        return np.nan_to_num(np.asarray(image).astype(np.float64)) > 0
    grey = np.asarray(image if image.mode == "L" else image.convert("L"))
    return grey > (LOSSY_MASK_THRESHOLD if lossy else 0)


def mask_threshold_rule(info: PhotoInfo) -> str:
    """The rule mask_values applies to a mask file of this header (for the sidecar)."""
    if info.mode == "1":
        return "1-bit: value 1"
    if info.may_have_alpha:
        return f"alpha > {ALPHA_THRESHOLD} (grey > 0 if fully opaque)"
    if info.format in _LOSSY_FORMATS:
        return f"lossy {info.format}: grey > {LOSSY_MASK_THRESHOLD}"
    return "value > 0"


def mask_from_file(path: str | os.PathLike[str], photo: PhotoInfo) -> np.ndarray:
    """The object mask (H, W) bool of a photo from a mask file, in the upright photo's grid.

    The mask's own EXIF orientation is applied first. Then it is turned like the photo when it
    is in the photo's stored grid; a mask of the upright size that differs from the stored size
    (orientations 5-8) is taken as already upright. With orientations that keep the size
    (2, 3, 4) the stored grid is assumed, i.e. a mask is turned alike with its photo.
    Raises ImageFileError naming the mask file (unreadable, or another size than the photo).
    """
    path = Path(path)
    info = probe_photo(path)
    own_size = oriented_size(*info.stored_size, info.orientation)
    if own_size == photo.size and photo.size != photo.stored_size:
        turn = 1  # already upright
    elif own_size == photo.stored_size:
        turn = photo.orientation
    else:
        raise ImageFileError(
            path,
            f"mask is {own_size[0]}x{own_size[1]} but the photo {photo.path.name} is {photo.size[0]}x{photo.size[1]}",
            "give a mask of the photo's size (same pixel grid)",
        )
    with _open(path) as im:
        try:
            im.load()
        except (OSError, SyntaxError, ValueError) as exc:
            raise _decode_error(path, exc) from None
        # Decide on the bool array of the stored grid, then turn it: one byte per pixel, few copies.
        values = mask_values(apply_orientation(im, info.orientation) if info.orientation != 1 else im, lossy=info.format in _LOSSY_FORMATS)
    if turn != 1:
        from PIL import Image

        values = np.asarray(apply_orientation(Image.fromarray(values), turn), dtype=bool)
    return values


def upsample_mask(mask: np.ndarray, upright: Upright) -> np.ndarray:
    """A mask (h, w) in the grid of ``upright`` -> (H, W) bool in the full-size upright grid.

    Every pixel becomes its scale x scale block (exact); pixels outside the decoded window are False.
    """
    s = upright.scale
    w, h = upright.image.size
    if mask.shape != (h, w):
        raise ValueError(f"mask must be ({h}, {w}), got {mask.shape}")
    full_w, full_h = upright.full_size
    out = np.zeros((full_h, full_w), dtype=bool)
    x0, y0 = upright.origin
    out[y0 : y0 + h * s, x0 : x0 + w * s] = np.repeat(np.repeat(mask.astype(bool), s, axis=0), s, axis=1)
    return out


def save_mask_png(path: str | os.PathLike[str], mask: np.ndarray) -> Path:
    """Write a (H, W) bool mask as an 8-bit grey PNG (object 255, background 0), atomically.

    Read back by ``mask_from_file`` (grey > 0) to exactly the same mask."""
    from PIL import Image

    from pc_from_image.io.atomic import atomic_path

    values = np.asarray(mask)
    if values.ndim != 2 or values.dtype != np.bool_:
        raise ValueError(f"mask must be a (H, W) bool array, got shape {values.shape}, dtype {values.dtype}")
    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"masks are written as PNG; {path} should end in .png")
    with atomic_path(path) as tmp:
        Image.fromarray(values.astype(np.uint8) * 255, mode="L").save(tmp, format="PNG")
    return Path(path)
