"""A plain folder of photos with object masks (unlabeled): FolderDataset.

Pairing (io.photo_files, the rules `pcfi reconstruct FOLDER` uses too), for a photo DIR/x.jpg
(any of IMAGE_EXTENSIONS, searched recursively):
    1. DIR/masks/x.png          2. DIR/x_mask.png          3. the photo's own alpha channel
(the first that exists wins; an alpha channel that is fully opaque is no mask). Files inside a
`masks` folder and `*_mask.png` files are never photos themselves. Photos without any mask are
an error listing them (FolderConfig.missing_mask = "error"), skipped with a warning ("skip"), or
given the GrabCut mask `pcfi reconstruct --mask auto` guesses ("auto": preprocess.prepare.auto_mask,
the same function, so both commands see the same mask).

Everything after the pairing is `pcfi reconstruct`'s own code, so an item is exactly what the
reconstruction feeds the network: ``preprocess.prepare.prepare`` (EXIF orientation, the mask
rules of ``io.images`` — alpha > 127, lossless grey > 0, JPEG grey > 127 — the mask's grid
decided by size as ``io.images.mask_from_file`` documents, the focal length by
``geometry.focal.resolve_focal`` with the config's overrides and the photo's EXIF, the square
crop with its margin, the resize and the normalisation).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.io.images import ImageFileError, load_upright, mask_from_file, photo_alpha_mask, probe_photo, rgb_array
from pc_from_image.io.photo_files import IMAGE_EXTENSIONS, MASK_DIR, MASK_SUFFIX, find_photos, mask_file_for  # noqa: F401 - the first three re-exported
from pc_from_image.preprocess.prepare import AUTO, FocalOptions, Preprocessing, auto_mask, prepare
from pc_from_image.preprocess.sources import open_photo

MISSING_MASK_RULES = ("error", "skip", "auto")


def _unit_preprocessing() -> Preprocessing:
    return Preprocessing(128, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


@dataclass(frozen=True)
class FolderConfig:
    """How a folder of photos becomes items."""

    preprocessing: Preprocessing = field(default_factory=_unit_preprocessing)  # S, mean / std, crop margin (mean 0, std 1: images in [0, 1])
    recursive: bool = True  # search sub-folders too
    missing_mask: str = "error"  # photos without a mask: "error" (listing them), "skip" (with a warning) or "auto" (GrabCut, as reconstruct --mask auto)
    focal_px: float | None = None  # focal length in pixels of the upright photo, for every photo
    focal_mm: float | None = None  # focal length in mm (with sensor_mm), for every photo
    sensor_mm: float | None = None  # sensor extent along the upright photo's width, mm
    fov_deg: float | None = None  # horizontal field of view, used when EXIF gives no focal length

    def __post_init__(self) -> None:
        if self.missing_mask not in MISSING_MASK_RULES:
            raise ValueError(f"missing_mask must be one of {MISSING_MASK_RULES}, got {self.missing_mask!r}")
        if not isinstance(self.preprocessing, Preprocessing):
            raise ValueError(f"preprocessing must be a preprocess.prepare.Preprocessing, got {type(self.preprocessing).__name__}")
        self.focal().validate()

    def focal(self) -> FocalOptions:
        """The focal options `prepare` gets (the same for every photo)."""
        return FocalOptions(self.focal_px, self.focal_mm, self.sensor_mm, self.fov_deg)


@dataclass(frozen=True)
class FolderEntry:
    """One photo and where its mask comes from."""

    image: Path  # the photo file
    mask: Path | str | None  # its mask file, None for its alpha channel, or AUTO for GrabCut (missing_mask "auto")


def _has_alpha_mask(photo: Path) -> bool:
    try:
        info = probe_photo(photo)
        return info.may_have_alpha and photo_alpha_mask(load_upright(info, 1).image) is not None
    except ImageFileError:
        return False


class FolderDataset(Dataset):
    """Unlabeled items of a folder of photos + masks (module docstring).

    Item: image (3, S, S) float32 normalised with the config's mean / std ([0, 1] by default),
    mask (1, S, S) bool, K (4,) float32 of the crop, crop_box (3,) int64 (x0, y0, size) in the
    upright photo, K_full (4,) float32 and image_size (2,) int64 (W, H) of the upright photo,
    focal_px (float), focal_source (str, see geometry.focal.SOURCES), path (str, relative to
    root), index (int64). Unusable photos and masks raise io.images.ImageFileError (a ValueError).
    """

    def __init__(self, root: str | Path, config: FolderConfig | None = None) -> None:
        self.root = Path(root)
        self.config = config or FolderConfig()
        entries: list[FolderEntry] = []
        unmasked: list[Path] = []
        for photo in find_photos(self.root, self.config.recursive):
            mask = mask_file_for(photo)
            if mask is not None:
                entries.append(FolderEntry(photo, mask))
            elif _has_alpha_mask(photo):
                entries.append(FolderEntry(photo, None))
            elif self.config.missing_mask == "auto":
                entries.append(FolderEntry(photo, AUTO))
            else:
                unmasked.append(photo)
        self.unmasked = unmasked
        if unmasked:
            listed = ", ".join(p.relative_to(self.root).as_posix() for p in unmasked[:20])
            more = f" and {len(unmasked) - 20} more" if len(unmasked) > 20 else ""
            msg = (
                f"{len(unmasked)} photos under {self.root} have no mask (masks/<name>.png, <name>_mask.png "
                f"or an alpha channel): {listed}{more}"
            )
            if self.config.missing_mask == "error":
                # The fixes a command-line user can apply (`pcfi finetune --mask auto` sets missing_mask="auto").
                raise ValueError(msg + "; add a mask for each, move them out of the folder, or pass --mask auto (GrabCut guesses one)")
            warnings.warn(msg + "; skipped", stacklevel=2)
        if not entries:
            raise ValueError(f"{self.root}: no photo with a mask found")
        self.entries = entries

    def __len__(self) -> int:
        return len(self.entries)

    def load_view(self, index: int) -> tuple[np.ndarray, np.ndarray, Intrinsics, str]:
        """Full-size upright rgb (H, W, 3) uint8, mask (H, W) bool, K of the upright photo, focal source
        (the io.images readers prepare uses, before its crop)."""
        entry = self.entries[index]
        info = probe_photo(entry.image)
        up = load_upright(info, 1)
        if entry.mask is None:
            mask = photo_alpha_mask(up.image)
            if mask is None:
                raise ImageFileError(entry.image, "alpha channel is fully opaque (no mask)", "give a mask file")
        elif entry.mask == AUTO:
            mask = auto_mask(open_photo(entry.image), up)
        else:
            mask = mask_from_file(entry.mask, info)
        w, h = info.size
        focal = self.config.focal().resolve(w, h, info.exif)
        return rgb_array(up.image), mask, Intrinsics.from_focal(focal.focal_px, w, h), focal.source

    def __getitem__(self, index: int) -> dict:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        i = int(index) % len(self)
        entry = self.entries[i]
        p = prepare(entry.image, entry.mask, self.config.focal(), self.config.preprocessing)
        return {
            "image": torch.from_numpy(p.image),
            "mask": torch.from_numpy(p.mask.copy())[None],
            "K": torch.from_numpy(p.K.as_vector().astype(np.float32)),
            "crop_box": torch.tensor(p.crop_box, dtype=torch.int64),
            "K_full": torch.from_numpy(p.K_full.as_vector().astype(np.float32)),
            "image_size": torch.tensor([p.K_full.width, p.K_full.height], dtype=torch.int64),
            "focal_px": float(p.focal.focal_px),
            "focal_source": p.focal.source,
            "path": entry.image.relative_to(self.root).as_posix(),
            "index": torch.tensor(i, dtype=torch.int64),
        }
