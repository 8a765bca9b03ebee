"""Which files of a folder are photos, and which mask file belongs to a photo.

Shared by `pcfi reconstruct FOLDER` (inference.inputs) and the folder data set
(data.adapters.folder), so both see the same photos and pair them with the same masks:

- a photo is a file with one of IMAGE_EXTENSIONS (any case), searched recursively by default;
  files inside a `masks` folder (MASK_DIR) and `*_mask.png` files (MASK_SUFFIX) are never photos;
- the mask file of a photo DIR/x.<ext> is DIR/masks/x.png, else DIR/x_mask.png (mask_file_for).

How a mask file is read is io.images' business (mask_from_file).
"""

from __future__ import annotations

from pathlib import Path

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
MASK_DIR = "masks"
MASK_SUFFIX = "_mask"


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
