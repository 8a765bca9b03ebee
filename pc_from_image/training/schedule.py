"""The learning-rate schedule of a run: linear warm-up, then constant or cosine to 0."""

from __future__ import annotations

import math

from pc_from_image.training.config import TrainConfig


def learning_rate(cfg: TrainConfig, step: int) -> float:
    """Learning rate of the update that takes the run from ``step`` to ``step + 1``."""
    scale = min(1.0, (step + 1) / cfg.warmup_steps) if cfg.warmup_steps else 1.0
    if cfg.lr_schedule == "cosine":
        scale *= 0.5 * (1.0 + math.cos(math.pi * min(step, cfg.steps) / max(cfg.steps, 1)))
    return cfg.lr * scale
