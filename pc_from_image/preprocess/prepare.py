"""A photo + mask -> the network's input: the square crop around the mask, at S x S, with K.

The photo is a file, a PIL image or an array, the mask a file, a PIL image, an array, the alpha
channel or GrabCut (preprocess.sources: in-memory inputs take the same steps, decoded whole).

Steps (docs/reconstruct.md): read the header (size, EXIF orientation and focal tags); resolve
the focal length of the full-size upright photo (geometry.focal.resolve_focal, the source is
recorded); get the mask (a file, the alpha channel, or GrabCut) in the full-size upright grid;
take the square around its bbox with DEFAULT_CROP_MARGIN (the margin the synthetic views are
rendered with, geometry.crop); decode the photo at the coarsest scale that still gives the crop
at least S pixels (JPEG DCT scaling, io.images.load_upright), so a huge photo never exists at
full size; cut and resize to S (OpenCV INTER_AREA / exact nearest for the mask), carrying K
exactly; normalise with the checkpoint's mean / std.

The crop box is computed on the decoded grid (for scale 1 exactly the full-size rule; for
scale s > 1 the bbox rounded outwards to whole s x s blocks, at most s - 1 pixels more margin).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN, crop_and_resize, mask_bbox, square_crop_box
from pc_from_image.geometry.focal import FocalEstimate, resolve_focal
from pc_from_image.io.images import (
    JPEG_SCALES,
    ImageFileError,
    PhotoInfo,
    Upright,
    mask_from_file,
    mask_threshold_rule,
    photo_alpha_mask,
    probe_photo,
    rgb_array,
    upsample_mask,
)
from pc_from_image.preprocess.sources import PhotoSource, is_path, mask_from_memory, open_photo

AUTO = "auto"
"""``prepare(mask=AUTO)``: the alpha channel if the photo has one, else GrabCut (best effort)."""

AUTO_MASK_SIDE = 512  # GrabCut input: the photo decoded so its longer side is at least this
MASK_SOURCES = ("file", "alpha", "auto", "memory")  # Prepared.mask_source
BORDER = "border"  # Note.kind: the mask touches the photo's edge
SMALL = "small"  # Note.kind: the object is under S / 2 pixels across


@dataclass(frozen=True)
class Note:
    """A remark about one input that does not stop it: kind (BORDER, SMALL: stable, for grouping
    many photos into one line) and text (for people; the sidecar lists these)."""

    kind: str
    text: str


@dataclass(frozen=True)
class FocalOptions:
    """User focal-length options; each is for the full-size upright photo (after EXIF orientation)."""

    focal_px: float | None = None  # focal length in pixels
    focal_mm: float | None = None  # focal length in mm, with sensor_mm
    sensor_mm: float | None = None  # sensor extent along the upright photo's width, mm
    fov_deg: float | None = None  # horizontal field of view in degrees (used when EXIF has no focal)

    def validate(self) -> "FocalOptions":
        """ValueError naming the bad option (resolve_focal checks every given value)."""
        resolve_focal(100, 100, self.focal_px, self.focal_mm, self.sensor_mm, self.fov_deg)
        return self

    def resolve(self, width: int, height: int, exif: Any) -> FocalEstimate:
        return resolve_focal(width, height, self.focal_px, self.focal_mm, self.sensor_mm, self.fov_deg, exif=exif)


@dataclass(frozen=True)
class Preprocessing:
    """What the network expects (from its checkpoint) and how the photo is framed."""

    input_size: int  # S
    mean: tuple[float, float, float]  # per-channel RGB mean subtracted from [0, 1] images
    std: tuple[float, float, float]  # per-channel RGB std the centred image is divided by
    margin: float = DEFAULT_CROP_MARGIN  # free border around the mask bbox, fraction of its longer side

    def __post_init__(self) -> None:
        if isinstance(self.input_size, bool) or int(self.input_size) != self.input_size or self.input_size < 8:
            raise ValueError(f"input_size must be an integer >= 8, got {self.input_size!r}")
        if len(self.mean) != 3 or len(self.std) != 3 or min(self.std) <= 0:
            raise ValueError(f"mean / std must be 3 values with std > 0, got {self.mean}, {self.std}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ValueError(f"margin must be finite and >= 0, got {self.margin!r}")

    @classmethod
    def from_checkpoint(cls, pre: dict, margin: float = DEFAULT_CROP_MARGIN) -> "Preprocessing":
        """From a checkpoint's ``preprocessing`` dict ({input_size, mean, std, mask_channel})."""
        return cls(int(pre["input_size"]), tuple(float(v) for v in pre["mean"]), tuple(float(v) for v in pre["std"]), margin)


@dataclass
class Prepared:
    """One photo ready for the network.

    image (3, S, S) float32 normalised; mask (S, S) bool; rgb (S, S, 3) uint8 (the crop, for
    colours and previews); K: intrinsics of the S x S crop; K_full: of the full-size upright photo;
    focal: the focal length used and its source; crop_box (x0, y0, size) and mask_bbox
    (x0, y0, x1, y1) in full-size upright pixels; object_mask (y1 - y0, x1 - x0) bool: the mask
    used, inside mask_bbox (the rest of the photo is background; ``photo_mask()`` is the whole);
    mask_source one of MASK_SOURCES; working_scale: the photo was decoded at 1/working_scale;
    seconds: time spent here; notes: remarks (border, small object) that did not stop it.
    """

    path: Path
    image: np.ndarray
    mask: np.ndarray
    rgb: np.ndarray
    K: Intrinsics
    K_full: Intrinsics
    focal: FocalEstimate
    crop_box: tuple[int, int, int]
    mask_bbox: tuple[int, int, int, int]
    object_mask: np.ndarray
    mask_source: str
    mask_file: Path | None
    mask_rule: str
    info: PhotoInfo
    working_scale: int
    margin: float
    seconds: float = 0.0
    notes: list[Note] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """The notes' texts (what the sidecar lists)."""
        return [n.text for n in self.notes]

    def photo_mask(self) -> np.ndarray:
        """(H, W) bool: the mask that was used, in the full-size upright photo's grid."""
        width, height = self.info.size
        out = np.zeros((height, width), dtype=bool)
        x0, y0, x1, y1 = self.mask_bbox
        out[y0:y1, x0:x1] = self.object_mask
        return out


def working_scale(info: PhotoInfo, crop_size: int, input_size: int) -> int:
    """The coarsest decoding scale that keeps a crop of crop_size full-size pixels >= input_size
    pixels: 1, 2, 4 or 8 for a JPEG (DCT scaling), always 1 for other formats."""
    if info.format != "JPEG":
        return 1
    for s in JPEG_SCALES:
        if crop_size // s >= input_size and info.stored_size[0] // s >= 1 and info.stored_size[1] // s >= 1:
            return s
    return 1


def _to_grid(bbox: tuple[int, int, int, int], up: Upright) -> tuple[int, int, int, int]:
    """A full-size bbox (x0, y0, x1, y1) in the decoded grid of ``up``, rounded outwards, clipped."""
    s = up.scale
    ox, oy = up.origin
    w, h = up.image.size
    x0 = min(max((bbox[0] - ox) // s, 0), w - 1)
    y0 = min(max((bbox[1] - oy) // s, 0), h - 1)
    x1 = max(min(-(-(bbox[2] - ox) // s), w), x0 + 1)
    y1 = max(min(-(-(bbox[3] - oy) // s), h), y0 + 1)
    return int(x0), int(y0), int(x1), int(y1)


def auto_mask(photo: PhotoSource, decoded: Upright | None = None) -> np.ndarray:
    """The GrabCut mask of ``--mask auto`` for a photo without a mask: (H, W) bool in the full-size
    upright grid (may be all False). A JPEG file is decoded at the coarsest scale that keeps its
    longer side >= AUTO_MASK_SIDE; decoded: the photo already decoded at scale 1, if at hand.
    `pcfi finetune --mask auto` calls this too, so both commands guess the same mask."""
    from pc_from_image.preprocess.grabcut import grabcut_mask

    info = photo.info
    s = 1
    if info.format == "JPEG" and not photo.in_memory:
        longest = max(info.stored_size)
        s = next(d for d in JPEG_SCALES if longest // d >= AUTO_MASK_SIDE or d == 1)
    up = decoded if (decoded is not None and s == 1) else photo.upright(s)
    return upsample_mask(grabcut_mask(rgb_array(up.image)), up)


def _inside(box: tuple[int, int, int], w: int, h: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): the part of the square box inside a w x h image."""
    bx, by, side = box
    return max(bx, 0), max(by, 0), min(bx + side, w), min(by + side, h)


def _crop_image(up: Upright, K_work: Intrinsics, box: tuple[int, int, int], size: int) -> tuple[np.ndarray, Intrinsics]:
    """The square box of the decoded photo at size x size; only the part inside the image is converted."""
    ix0, iy0, ix1, iy1 = _inside(box, *up.image.size)
    inside = rgb_array(up.image.crop((ix0, iy0, ix1, iy1)))
    K_inside = K_work.crop(ix0, iy0, ix1 - ix0, iy1 - iy0)
    return crop_and_resize(inside, K_inside, (box[0] - ix0, box[1] - iy0, box[2]), size)


def _crop_mask(mask: np.ndarray, K_full: Intrinsics, box: tuple[int, int, int], size: int) -> tuple[np.ndarray, Intrinsics]:
    """crop_and_resize of the full-size mask, without copying the whole of it."""
    ix0, iy0, ix1, iy1 = _inside(box, mask.shape[1], mask.shape[0])
    K_inside = K_full.crop(ix0, iy0, ix1 - ix0, iy1 - iy0)
    return crop_and_resize(mask[iy0:iy1, ix0:ix1], K_inside, (box[0] - ix0, box[1] - iy0, box[2]), size)


def prepare(
    image: str | os.PathLike[str] | Any,
    mask: str | os.PathLike[str] | Any | None = None,
    focal: FocalOptions | None = None,
    preprocessing: Preprocessing | None = None,
) -> Prepared:
    """Load, orient, mask, crop, resize and normalise one photo (module docstring).

    image: a file path, a PIL image or an (H, W, 3|4) uint8 array (preprocess.sources). mask: a
    mask file, a PIL image or an (H, W) array; None = the photo's alpha channel; AUTO = the alpha
    channel if any, else GrabCut. preprocessing: what the network expects (Reconstructor
    .preprocessing); required, because the crop size and normalisation belong to the weights.
    Raises ImageFileError (one line naming the file) for unusable photos and masks; ValueError
    for bad focal options, arrays or a missing preprocessing.
    """
    t0 = time.perf_counter()
    focal = focal or FocalOptions()
    if preprocessing is None:
        raise ValueError(
            "prepare() needs the network's preprocessing (input size, mean, std): pass "
            "Reconstructor.preprocessing, or Preprocessing.from_checkpoint(checkpoint['preprocessing'])"
        )
    photo = open_photo(image)
    info = photo.info
    path = info.path
    width, height = info.size
    estimate = focal.resolve(width, height, info.exif)
    K_full = Intrinsics.from_focal(estimate.focal_px, width, height)

    decoded: Upright | None = None
    mask_file: Path | None = None
    if mask is not None and is_path(mask) and str(mask) != AUTO:
        mask_file = Path(mask)
        full_mask = mask_from_file(mask_file, info)
        source, rule = "file", mask_threshold_rule(probe_photo(mask_file))
        where = mask_file
    elif mask is not None and not is_path(mask):
        full_mask, rule, where = mask_from_memory(mask, info.size)
        source = "memory"
    else:
        alpha = None
        if info.may_have_alpha:
            decoded = photo.upright(1)
            alpha = photo_alpha_mask(decoded.image)
        if alpha is not None:
            full_mask, source, rule = alpha, "alpha", "alpha > 127"
        elif mask is not None:
            full_mask, source, rule = auto_mask(photo, decoded), "auto", "GrabCut from a centred rectangle"
        else:
            if photo.in_memory:
                raise ImageFileError(path, "no mask: the image has no alpha channel", "pass mask= a mask file, PIL image or (H, W) array, or mask='auto'")
            raise ImageFileError(
                path,
                "no mask: no mask file was found and the image has no alpha channel",
                "pass --mask FILE or --masks DIR, put masks/<name>.png or <name>_mask.png beside it, or use --mask auto",
            )
        where = path
    if full_mask.shape != (height, width):
        raise ImageFileError(where, f"mask is {full_mask.shape[1]}x{full_mask.shape[0]}, photo is {width}x{height}", "give a mask of the photo's size")
    count = int(full_mask.sum())
    if count == 0:
        what = "GrabCut found no object" if source == "auto" else f"mask is empty (no object pixel; rule: {rule})"
        raise ImageFileError(where, what, "check the mask (white object on black) or give one with --mask FILE")
    if count == full_mask.size:
        raise ImageFileError(
            where,
            f"mask covers the whole {width}x{height} image (no background pixel; rule: {rule})",
            "a mask marks the object only: check it is not inverted or blank white",
        )

    S = preprocessing.input_size
    bbox = mask_bbox(full_mask)
    full_box = square_crop_box(bbox, width, height, preprocessing.margin)
    scale = 1 if photo.in_memory else working_scale(info, full_box[2], S)
    up = decoded if (decoded is not None and scale == 1) else photo.upright(scale)
    decoded = None
    K_work = up.intrinsics(K_full)
    box = square_crop_box(_to_grid(bbox, up), up.image.size[0], up.image.size[1], preprocessing.margin)
    s, (ox, oy) = up.scale, up.origin
    crop_box = (ox + s * box[0], oy + s * box[1], s * box[2])
    rgb, K = _crop_image(up, K_work, box, S)
    up = None
    crop_mask, K_mask = _crop_mask(full_mask, K_full, crop_box, S)
    if not np.allclose(K.as_vector(), K_mask.as_vector(), rtol=1e-9, atol=1e-9):
        raise RuntimeError(f"{path}: image and mask crops disagree on K ({K} vs {K_mask}); this is a bug")
    if not crop_mask.any():
        raise ImageFileError(where, f"the object ({count} pixels) vanishes when the crop is resized to {S}x{S}", "give a mask of a larger object")

    mean = np.asarray(preprocessing.mean, dtype=np.float32).reshape(3, 1, 1)
    std = np.asarray(preprocessing.std, dtype=np.float32).reshape(3, 1, 1)
    image = (rgb.transpose(2, 0, 1).astype(np.float32) / np.float32(255.0) - mean) / std

    notes = []
    if touches_border(bbox, width, height):
        notes.append(Note(BORDER, "the object touches the image border (it may be cut off); the crop is padded with black"))
    across = max(bbox[2] - bbox[0], bbox[3] - bbox[1])
    if across < S // 2:
        notes.append(Note(SMALL, f"the object is only {across} px across; the crop is enlarged to {S} px"))
    return Prepared(
        path=path,
        image=np.ascontiguousarray(image),
        mask=crop_mask,
        rgb=rgb,
        K=K,
        K_full=K_full,
        focal=estimate,
        crop_box=tuple(int(v) for v in crop_box),
        mask_bbox=tuple(int(v) for v in bbox),
        object_mask=np.ascontiguousarray(full_mask[bbox[1] : bbox[3], bbox[0] : bbox[2]]),
        mask_source=source,
        mask_file=mask_file,
        mask_rule=rule,
        info=info,
        working_scale=scale,
        margin=preprocessing.margin,
        seconds=time.perf_counter() - t0,
        notes=notes,
    )


def touches_border(bbox: tuple[int, int, int, int], width: int, height: int) -> bool:
    """Whether a mask bbox (x0, y0, x1, y1, ends exclusive) has an object pixel in the photo's
    first / last row or column (a mask one pixel inside the edge does not touch it)."""
    x0, y0, x1, y1 = bbox
    return x0 <= 0 or y0 <= 0 or x1 >= width or y1 >= height
