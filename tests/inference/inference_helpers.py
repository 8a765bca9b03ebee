"""Shared builders for the inference and reconstruct-CLI tests (no fixtures: plain functions)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tiny_model import TINY_OVERRIDES

# the depth + grid-completion part: the reconstruct path builds no baseline
TINY = {k: v for k, v in TINY_OVERRIDES.items() if k.startswith(("depth.", "completion."))}
TINY_S = 32
TINY_N = 64


def tiny_config(overrides: dict | None = None):
    from pc_from_image.config import get_preset
    from pc_from_image.training.config import apply_overrides

    return apply_overrides(get_preset("cpu"), {**TINY, **(overrides or {})})


def make_checkpoint(path: Path, kind: str = "pipeline", overrides: dict | None = None, seed: int = 0, state_from=None) -> Path:
    """A random-init checkpoint written by training.checkpoint.save_checkpoint.

    state_from: another ModelConfig whose (random) weights are stored instead, to build a file
    whose weights do not fit its own config.
    """
    import torch

    from pc_from_image.training.checkpoint import build_model, save_checkpoint

    torch.manual_seed(seed)
    cfg = tiny_config(overrides)
    model = build_model(kind, state_from if state_from is not None else cfg)
    payload = {
        "model_kind": kind,
        "stage": "joint",
        "config": {"model": cfg.to_dict(), "train": {"preset": "cpu"}},
        "preprocessing": cfg.preprocessing(),
        "model": model.state_dict(),
        "optimizer": {},
        "scaler": None,
        "step": 0,
        "rng": {},
        "metrics": {},
    }
    return save_checkpoint(path, payload)


def l_shape_photo(width: int = 160, height: int = 120, fg=(230, 40, 30), bg=(20, 60, 200)):
    """(rgb (H, W, 3) uint8, mask (H, W) bool): an asymmetric L (a bar on top-left and a stem down the left)."""
    mask = np.zeros((height, width), dtype=bool)
    x0, y0 = width // 4, height // 5
    mask[y0 : y0 + height // 8, x0 : x0 + width // 2] = True  # the bar, to the right
    mask[y0 : y0 + (3 * height) // 5, x0 : x0 + width // 10] = True  # the stem, downwards
    rgb = np.empty((height, width, 3), dtype=np.uint8)
    rgb[:] = bg
    rgb[mask] = fg
    return rgb, mask


def save_pair(folder: Path, name: str = "photo", width: int = 160, height: int = 120, ext: str = ".png", **save) -> tuple[Path, Path]:
    """Write an L-shape photo and its mask (name.png beside it as name_mask.png); returns both paths."""
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    rgb, mask = l_shape_photo(width, height)
    photo = folder / f"{name}{ext}"
    Image.fromarray(rgb).save(photo, **save)
    mask_path = folder / f"{name}_mask.png"
    Image.fromarray(mask.astype(np.uint8) * 255).save(mask_path)
    return photo, mask_path
