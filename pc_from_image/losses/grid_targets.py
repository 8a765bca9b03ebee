"""Targets and losses of the grid completion heads, from the ground-truth full cloud.

- delta target: the BPS encoding of the ground-truth cloud, i.e. for every grid point b_j the
  vector to its nearest ground-truth point (paper eq. 1 applied to the complete cloud);
- confidence target, one of ``CONFIDENCE_TARGETS`` (the paper only says "higher confidence =
  closer"):
  - ``gaussian``: exp(-d_j^2 / (2 sigma^2)), d_j = |delta target_j|, sigma = one grid cell (2 / k)
    by default; soft labels, 1 on the surface and ~0 two cells away;
  - ``surface``: 1 where the cell holds a ground-truth sample (|delta target_j|_inf <= half a
    cell), else 0. Only ~4 % of the cells of a 32^3 grid hold surface, so the BCE weighs the
    positives by ``pos_weight``. Measured on the first shipped model: the Gaussian target left the
    head flat (max sigmoid 0.46) and 46 % of its key points more than a cell off the surface.
- delta loss: squared vector error, optionally weighted towards cells near the surface
  (``far_weight`` < 1 on cells more than ``near_cells`` cells from it): key points come from
  near-surface cells, and with uniform weights 97.9 % of the loss came from the far ones.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from pc_from_image.encoding.bps import bps_encode

CONFIDENCE_TARGETS = ("gaussian", "surface")


def confidence_target(delta: torch.Tensor, k: int, rule: str = "gaussian", sigma: float | None = None) -> torch.Tensor:
    """Confidence target (B, K) in [0, 1] from the GT cloud's BPS encoding delta (B, K, 3) on a k^3 grid.

    rule: "gaussian" (sigma in object units, None = 2 / k) or "surface" (module docstring).
    """
    if delta.dim() != 3 or delta.shape[2] != 3:
        raise ValueError(f"delta must be (B, K, 3), got {tuple(delta.shape)}")
    if rule not in CONFIDENCE_TARGETS:
        raise ValueError(f"confidence target must be one of {CONFIDENCE_TARGETS}, got {rule!r}")
    if rule == "surface":
        return (delta.abs().amax(-1) <= 1.0 / k).to(delta.dtype)
    s = 2.0 / k if sigma is None else float(sigma)
    if not s > 0:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    return torch.exp(-delta.pow(2).sum(-1) / (2.0 * s * s))


def grid_targets(
    gt: torch.Tensor, k: int, sigma: float | None = None, rule: str = "gaussian"
) -> tuple[torch.Tensor, torch.Tensor]:
    """gt: (B, M, 3) ground-truth cloud (object frame) -> (delta (B, k^3, 3), confidence (B, k^3) in [0, 1]).

    rule, sigma: as in ``confidence_target``. No gradient.
    """
    if gt.dim() != 3 or gt.shape[2] != 3 or gt.shape[1] == 0:
        raise ValueError(f"gt must be a non-empty (B, M, 3) cloud, got {tuple(gt.shape)}")
    if sigma is not None and not float(sigma) > 0:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    with torch.no_grad():
        delta = bps_encode(gt.detach(), k, None)
        conf = confidence_target(delta, k, rule, sigma)
    return delta, conf


def delta_loss(pred: torch.Tensor, target: torch.Tensor, far_weight: float = 1.0, near_cells: float = 2.0) -> torch.Tensor:
    """Weighted mean over batch and grid points of the squared vector error: (B, K, 3), (B, K, 3) -> scalar.

    Cells whose target vector is longer than ``near_cells`` grid cells (cell = 2 / k, k = K^(1/3))
    weigh ``far_weight``, the others 1; the mean divides by the summed weights. far_weight = 1 is
    the plain mean.
    """
    if pred.shape != target.shape or pred.dim() != 3 or pred.shape[2] != 3:
        raise ValueError(f"pred and target must both be (B, K, 3), got {tuple(pred.shape)}, {tuple(target.shape)}")
    if far_weight < 0:
        raise ValueError(f"far_weight must be >= 0, got {far_weight}")
    err = (pred - target).pow(2).sum(-1)
    if far_weight == 1.0:
        return err.mean()
    k = round(pred.shape[1] ** (1 / 3))
    near = target.detach().norm(dim=-1) <= near_cells * 2.0 / k
    w = torch.where(near, torch.ones_like(err), torch.full_like(err, far_weight))
    return (w * err).sum() / w.sum().clamp(min=1e-12)


def confidence_loss(logits: torch.Tensor, target: torch.Tensor, pos_weight: float = 1.0) -> torch.Tensor:
    """Binary cross-entropy of confidence logits (B, K) against targets (B, K) in [0, 1]; mean.

    pos_weight multiplies the positive part of the loss (torch's ``pos_weight``); 1 = plain BCE.
    """
    if logits.shape != target.shape or logits.dim() != 2:
        raise ValueError(f"logits and target must both be (B, K), got {tuple(logits.shape)}, {tuple(target.shape)}")
    if not pos_weight > 0:
        raise ValueError(f"pos_weight must be > 0, got {pos_weight}")
    if pos_weight == 1.0:
        return F.binary_cross_entropy_with_logits(logits, target)
    pw = torch.tensor(pos_weight, dtype=logits.dtype, device=logits.device)
    return F.binary_cross_entropy_with_logits(logits, target, pos_weight=pw)
