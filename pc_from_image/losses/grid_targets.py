"""Targets and losses of the grid completion heads, from the ground-truth full cloud.

- delta target: the BPS encoding of the ground-truth cloud, i.e. for every grid point b_j the
  vector to its nearest ground-truth point (paper eq. 1 applied to the complete cloud);
- confidence target: exp(-d_j^2 / (2 sigma^2)), d_j = |delta target_j| = distance from b_j to the
  nearest ground-truth point, sigma = one grid cell (2 / k). The paper only says "higher
  confidence = closer"; a Gaussian of the distance is 1 on the surface and ~0 two cells away,
  so the top-m grid points lie on the surface. Trained as soft labels with BCE on logits.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from pc_from_image.encoding.bps import bps_encode


def grid_targets(gt: torch.Tensor, k: int, sigma: float | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """gt: (B, M, 3) ground-truth cloud (object frame) -> (delta (B, k^3, 3), confidence (B, k^3) in (0, 1]).

    sigma: Gaussian width in object units; None = one grid cell, 2 / k. No gradient.
    """
    if gt.dim() != 3 or gt.shape[2] != 3 or gt.shape[1] == 0:
        raise ValueError(f"gt must be a non-empty (B, M, 3) cloud, got {tuple(gt.shape)}")
    s = 2.0 / k if sigma is None else float(sigma)
    if not s > 0:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    with torch.no_grad():
        delta = bps_encode(gt.detach(), k, None)
        conf = torch.exp(-delta.pow(2).sum(-1) / (2.0 * s * s))
    return delta, conf


def delta_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over batch and grid points of the squared vector error: (B, K, 3), (B, K, 3) -> scalar."""
    if pred.shape != target.shape or pred.dim() != 3 or pred.shape[2] != 3:
        raise ValueError(f"pred and target must both be (B, K, 3), got {tuple(pred.shape)}, {tuple(target.shape)}")
    return (pred - target).pow(2).sum(-1).mean()


def confidence_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy of confidence logits (B, K) against soft targets (B, K) in [0, 1]; mean."""
    if logits.shape != target.shape or logits.dim() != 2:
        raise ValueError(f"logits and target must both be (B, K), got {tuple(logits.shape)}, {tuple(target.shape)}")
    return F.binary_cross_entropy_with_logits(logits, target)
