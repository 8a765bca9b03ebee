"""A plain folder of photos with object masks (unlabeled): FolderDataset.

Pairing, for a photo DIR/x.jpg (any of IMAGE_EXTENSIONS, searched recursively):
    1. DIR/masks/x.png          2. DIR/x_mask.png          3. the photo's own alpha channel
(the first that exists wins; an alpha channel that is fully opaque is no mask). Files inside a
`masks` folder and `*_mask.png` files are never photos themselves. Photos without any mask are
an error listing them (FolderConfig.missing_mask = "error") or skipped with a warning ("skip").

Orientation: the photo is turned upright by its EXIF orientation (ImageOps.exif_transpose). A
mask file is turned the same way as its photo when it is in the photo's stored pixel grid;
mask_grid = "auto" decides by size (a mask of the upright size is already upright; for
orientations that keep the size it assumes the stored grid, i.e. the same turn as the photo),
"stored" / "displayed" force either reading. Focal length: geometry.focal.resolve_focal with
the config's overrides and the photo's EXIF, for the upright size.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.data.adapters.images import (
    alpha_mask,
    apply_orientation,
    mask_from_image,
    open_photo,
    orientation_of,
    rgb_array,
)
from pc_from_image.data.adapters.view_crop import CropConfig, crop_to_mask, view_tensors
from pc_from_image.geometry.camera import Intrinsics
from pc_from_image.geometry.focal import resolve_focal

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
MASK_DIR = "masks"
MASK_SUFFIX = "_mask"
MISSING_MASK_RULES = ("error", "skip")
MASK_GRIDS = ("auto", "stored", "displayed")


@dataclass(frozen=True)
class FolderConfig:
    """How a folder of photos becomes items."""

    crop: CropConfig = field(default_factory=CropConfig)  # square crop around the mask, resized to S
    recursive: bool = True  # search sub-folders too
    missing_mask: str = "error"  # photos without a mask: "error" (listing them) or "skip" (with a warning)
    mask_threshold: int = 127  # mask-file pixel is object if its grey value > threshold
    alpha_threshold: int = 127  # alpha-channel pixel is object if alpha > threshold
    mask_grid: str = "auto"  # mask files in the photo's "stored" or "displayed" (upright) grid, or "auto" by size
    focal_px: float | None = None  # focal length in pixels of the upright photo, for every photo
    focal_mm: float | None = None  # focal length in mm (with sensor_mm), for every photo
    sensor_mm: float | None = None  # sensor extent along the upright photo's width, mm
    fov_deg: float | None = None  # horizontal field of view, used when EXIF gives no focal length

    def __post_init__(self) -> None:
        if self.missing_mask not in MISSING_MASK_RULES:
            raise ValueError(f"missing_mask must be one of {MISSING_MASK_RULES}, got {self.missing_mask!r}")
        if self.mask_grid not in MASK_GRIDS:
            raise ValueError(f"mask_grid must be one of {MASK_GRIDS}, got {self.mask_grid!r}")
        for name in ("mask_threshold", "alpha_threshold"):
            if not 0 <= getattr(self, name) < 255:
                raise ValueError(f"{name} must be in 0..254, got {getattr(self, name)}")
        if (self.focal_mm is None) != (self.sensor_mm is None):
            raise ValueError("focal_mm and sensor_mm must be given together")


@dataclass(frozen=True)
class FolderEntry:
    """One photo and where its mask comes from: mask = a file, or None for the alpha channel."""

    image: Path
    mask: Path | None


def _is_mask_file(path: Path, root: Path) -> bool:
    rel = path.relative_to(root)
    return MASK_DIR in rel.parts[:-1] or path.stem.endswith(MASK_SUFFIX)


def find_photos(root: str | Path, recursive: bool = True) -> list[Path]:
    """Photos under root (sorted, POSIX order of relative paths), excluding mask files."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    files = root.rglob("*") if recursive else root.glob("*")
    photos = [p for p in files if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS and not _is_mask_file(p, root)]
    return sorted(photos, key=lambda p: p.relative_to(root).as_posix())


def mask_file_for(photo: Path) -> Path | None:
    """DIR/masks/x.png, else DIR/x_mask.png, else None."""
    for candidate in (photo.parent / MASK_DIR / f"{photo.stem}.png", photo.parent / f"{photo.stem}{MASK_SUFFIX}.png"):
        if candidate.is_file():
            return candidate
    return None


def _has_alpha_mask(photo: Path, threshold: int) -> bool:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(photo) as im:
            return alpha_mask(im, threshold) is not None
    except (UnidentifiedImageError, OSError):
        return False


class FolderDataset(Dataset):
    """Unlabeled items of a folder of photos + masks.

    Item: image (3, S, S) float32 in [0, 1], mask (1, S, S) bool, K (4,) float32 of the crop,
    crop_box (3,) int64 (x0, y0, size) in the upright photo, K_full (4,) float32 and image_size
    (2,) int64 (W, H) of the upright photo, focal_px (float), focal_source (str, see
    geometry.focal.SOURCES), path (str, relative to root), index (int64).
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
            elif _has_alpha_mask(photo, self.config.alpha_threshold):
                entries.append(FolderEntry(photo, None))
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
                raise ValueError(msg + " (FolderConfig.missing_mask='skip' skips them)")
            warnings.warn(msg + "; skipped", stacklevel=2)
        if not entries:
            raise ValueError(f"{self.root}: no photo with a mask found")
        self.entries = entries

    def __len__(self) -> int:
        return len(self.entries)

    def load_view(self, index: int) -> tuple[np.ndarray, np.ndarray, Intrinsics, str]:
        """Upright rgb (H, W, 3) uint8, mask (H, W) bool, K of the upright photo, focal source."""
        from PIL import Image

        cfg = self.config
        entry = self.entries[index]
        photo = open_photo(entry.image, apply_exif=True)
        w, h = photo.image.size
        if entry.mask is None:
            mask = alpha_mask(photo.image, cfg.alpha_threshold)
            if mask is None:
                raise ValueError(f"{entry.image}: alpha channel is fully opaque")
        else:
            with Image.open(entry.mask) as m:
                m.load()
                own = apply_orientation(m, orientation_of(m)) if orientation_of(m) != 1 else m.copy()
            grid = cfg.mask_grid
            if grid == "auto":
                grid = "displayed" if own.size == (w, h) and own.size != photo.stored_size else "stored"
            mask_img = apply_orientation(own, photo.orientation) if grid == "stored" and photo.orientation != 1 else own
            if mask_img.size != (w, h):
                raise ValueError(
                    f"{entry.mask}: mask is {mask_img.size[0]}x{mask_img.size[1]} but the upright photo "
                    f"{entry.image.name} is {w}x{h} (mask_grid={cfg.mask_grid!r})"
                )
            mask = mask_from_image(mask_img, cfg.mask_threshold)
        focal = resolve_focal(
            w, h, focal_px=cfg.focal_px, focal_mm=cfg.focal_mm, sensor_mm=cfg.sensor_mm, fov_deg=cfg.fov_deg, exif=photo.exif
        )
        return rgb_array(photo.image), mask, Intrinsics.from_focal(focal.focal_px, w, h), focal.source

    def __getitem__(self, index: int) -> dict:
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        i = int(index) % len(self)
        rgb, mask, K, source = self.load_view(i)
        if not mask.any():
            raise ValueError(f"{self.entries[i].mask or self.entries[i].image}: mask is empty")
        view = crop_to_mask(rgb, mask, K, self.config.crop)
        item = view_tensors(view)
        item.update(
            {
                "K_full": torch.from_numpy(K.as_vector().astype(np.float32)),
                "image_size": torch.tensor([K.width, K.height], dtype=torch.int64),
                "focal_px": float(K.fx),
                "focal_source": source,
                "path": self.entries[i].image.relative_to(self.root).as_posix(),
                "index": torch.tensor(i, dtype=torch.int64),
            }
        )
        return item
