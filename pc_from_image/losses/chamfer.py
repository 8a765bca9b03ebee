"""Chamfer training loss: the metric of paper eq. 4 (mean squared NN distance, both directions)."""

from __future__ import annotations

import torch

from pc_from_image.metrics.chamfer import chamfer_distance


def chamfer_loss(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """pred: (B, N, 3), gt: (B, M, 3) -> scalar batch mean of the squared Chamfer distance."""
    if pred.dim() != 3 or gt.dim() != 3 or pred.shape[0] != gt.shape[0] or pred.shape[2] != 3 or gt.shape[2] != 3:
        raise ValueError(f"pred must be (B, N, 3) and gt (B, M, 3), got {tuple(pred.shape)}, {tuple(gt.shape)}")
    return chamfer_distance(pred, gt, squared=True).mean()
