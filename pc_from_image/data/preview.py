"""Contact sheet of a rendered data set: per category a few RGB views and their depth maps."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from pc_from_image.data.format import read_manifest, read_object
from pc_from_image.io.atomic import atomic_path

_LABEL_WIDTH = 110
_PAD = 2


def colorize_depth(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Depth (H, W) float + mask (H, W) bool -> (H, W, 3) uint8 RGB, near = warm, off-mask dark grey.

    The colour range is the masked depth range of this map alone (each tile is self-scaled).
    """
    if depth.shape != mask.shape or depth.ndim != 2:
        raise ValueError(f"depth and mask must be the same (H, W) shape, got {depth.shape} and {mask.shape}")
    out = np.full(depth.shape + (3,), 40, dtype=np.uint8)
    if mask.any():
        d = depth[mask]
        lo, hi = float(d.min()), float(d.max())
        scaled = np.zeros(depth.shape, dtype=np.uint8)
        scaled[mask] = np.clip(np.rint((hi - d) / max(hi - lo, 1e-9) * 255.0), 0, 255).astype(np.uint8)
        colored = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)[..., ::-1]
        out[mask] = colored[mask]
    return out


def contact_sheet(root: str | Path, views: int = 4, tile: int = 96) -> np.ndarray:
    """(H, W, 3) uint8 RGB sheet: one row per category (its first object), `views` RGB tiles then
    their depth tiles, each tile resized to tile x tile."""
    if views < 1 or tile < 8:
        raise ValueError(f"views must be >= 1 and tile >= 8, got views={views}, tile={tile}")
    root = Path(root)
    manifest = read_manifest(root)
    first: dict[str, dict] = {}
    for entry in manifest["objects"]:
        first.setdefault(entry["category"], entry)
    if not first:
        raise ValueError(f"{root}: the data set has no objects to preview")
    rows = []
    for category in manifest["categories"]:
        if category not in first:
            continue
        rec = read_object(root / first[category]["file"])
        n = min(views, rec.views)
        tiles = [cv2.resize(rec.rgb[i], (tile, tile), interpolation=cv2.INTER_AREA) for i in range(n)]
        tiles += [
            cv2.resize(colorize_depth(rec.depth[i], rec.mask[i]), (tile, tile), interpolation=cv2.INTER_NEAREST)
            for i in range(n)
        ]
        row = np.full((tile + 2 * _PAD, _LABEL_WIDTH + 2 * views * (tile + _PAD) + _PAD, 3), 255, dtype=np.uint8)
        cv2.putText(row, category, (6, tile // 2 + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(row, rec.object_id.split("-")[-1], (6, tile // 2 + 22), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                    (90, 90, 90), 1, cv2.LINE_AA)
        for j, t in enumerate(tiles):
            # depth tiles start after all RGB slots, so columns line up even when n < views
            slot = j if j < n else views + (j - n)
            x = _LABEL_WIDTH + _PAD + slot * (tile + _PAD)
            row[_PAD : _PAD + tile, x : x + tile] = t
        rows.append(row)
    return np.concatenate(rows, axis=0)


def write_preview(root: str | Path, path: str | Path | None = None, views: int = 4, tile: int = 96) -> Path:
    """Write the contact sheet as a PNG (default root/preview.png) atomically; returns its path."""
    root = Path(root)
    path = Path(path) if path is not None else root / "preview.png"
    sheet = contact_sheet(root, views, tile)
    ok, png = cv2.imencode(".png", sheet[..., ::-1])
    if not ok:
        raise RuntimeError("OpenCV failed to encode the preview PNG")
    with atomic_path(path) as tmp:
        tmp.write_bytes(png.tobytes())
    return path


def gallery(root: str | Path, columns: int = 8, rows: int = 6, tile: int = 128, view: int = 0, split: str | None = None) -> np.ndarray:
    """(H, W, 3) uint8 RGB grid of one view of columns x rows objects, one tile each, taken
    round-robin over the categories (so small categories show), labelled with the category.

    view: which view of each object; -1 = a different view per tile (tile number mod views).
    split: only objects of this split (None = all).
    """
    if columns < 1 or rows < 1 or tile < 16:
        raise ValueError(f"columns and rows must be >= 1 and tile >= 16, got {columns}, {rows}, {tile}")
    root = Path(root)
    manifest = read_manifest(root)
    by_cat: dict[str, list[dict]] = {}
    for entry in manifest["objects"]:
        if split is None or entry["split"] == split:
            by_cat.setdefault(entry["category"], []).append(entry)
    if not by_cat:
        raise ValueError(f"{root}: the data set has no objects to show")
    picked: list[dict] = []
    depth = 0
    while len(picked) < columns * rows and any(depth < len(v) for v in by_cat.values()):
        picked += [v[depth] for v in by_cat.values() if depth < len(v)]
        depth += 1
    picked = picked[: columns * rows]
    sheet = np.full((rows * (tile + _PAD) + _PAD, columns * (tile + _PAD) + _PAD, 3), 255, dtype=np.uint8)
    for k, entry in enumerate(picked):
        rec = read_object(root / entry["file"])
        v = (k % rec.views) if view < 0 else min(view, rec.views - 1)
        img = cv2.resize(rec.rgb[v], (tile, tile), interpolation=cv2.INTER_AREA) if rec.rgb.shape[1] != tile else rec.rgb[v].copy()
        cv2.putText(img, entry["category"], (3, tile - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 0, 0), 2, cv2.LINE_AA)
        cv2.putText(img, entry["category"], (3, tile - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (255, 255, 255), 1, cv2.LINE_AA)
        r, c = divmod(k, columns)
        y, x = _PAD + r * (tile + _PAD), _PAD + c * (tile + _PAD)
        sheet[y : y + tile, x : x + tile] = img
    return sheet


def write_png(image: np.ndarray, path: str | Path, palette: bool = False) -> Path:
    """An (H, W, 3) uint8 RGB image as a PNG, written atomically. palette: 256 adaptive colours
    (Pillow's median cut, dithered) -- a third of the bytes, for sheets kept in the docs."""
    from PIL import Image

    path = Path(path)
    img = Image.fromarray(np.ascontiguousarray(image))
    if palette:
        img = img.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.FLOYDSTEINBERG)
    with atomic_path(path) as tmp:
        img.save(tmp, format="PNG", optimize=True)
    return path
