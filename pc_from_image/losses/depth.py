"""Stage-1 losses of the depth network: masked depth L2 / L1 and the centre-placement loss."""

from __future__ import annotations

import torch


def _masked_diff(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(pred - target zeroed outside the mask, masked pixel count >= 1); shapes as depth_loss."""
    if pred.shape != target.shape or pred.shape != mask.shape:
        raise ValueError(f"pred, target and mask must share a shape, got {tuple(pred.shape)}, {tuple(target.shape)}, {tuple(mask.shape)}")
    m = mask > 0.5 if mask.dtype != torch.bool else mask
    diff = torch.where(m, pred - torch.where(m, target, torch.zeros_like(target)), torch.zeros_like(pred))
    return diff, m.sum().clamp(min=1)


def depth_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Masked L2 on relative depth (paper §4: "trained with the L2 loss").

    pred, target: (B, 1, H, W) or (B, H, W), object units; mask: same shape, bool or {0, 1}.
    Returns the mean squared error over all masked pixels of the batch (scalar). Target values
    outside the mask are ignored (they may be inf / nan). A batch without masked pixels gives 0.
    """
    diff, count = _masked_diff(pred, target, mask)
    return diff.pow(2).sum() / count


def depth_l1_loss(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Masked L1 on relative depth: the mean absolute error over all masked pixels of the batch.

    Same shapes and rules as ``depth_loss``. It optimises the number `pcfi evaluate` reports
    (relative-depth MAE) and weighs the few large errors at depth discontinuities less than L2.
    """
    diff, count = _masked_diff(pred, target, mask)
    return diff.abs().sum() / count


def center_loss(pred: torch.Tensor, target: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """Error of the predicted centre (u_c, v_c, z_c), expressed as its effect on the object-frame cloud.

    pred, target: (B, 3); K: (B, 4). Per sample
        ((u_p - u_t) z_t / fx)^2 + ((v_p - v_t) z_t / fy)^2 + (log z_p - log z_t)^2:
    a pixel error of the centre shifts the back-projected cloud sideways by du z / fx object
    units; a relative depth error rescales its lateral extent by the same factor. Mean over B.
    """
    if pred.dim() != 2 or pred.shape[1] != 3 or target.shape != pred.shape or K.shape != (pred.shape[0], 4):
        raise ValueError(f"pred, target must be (B, 3) and K (B, 4), got {tuple(pred.shape)}, {tuple(target.shape)}, {tuple(K.shape)}")
    if not bool((pred[:, 2] > 0).all() and (target[:, 2] > 0).all()):
        raise ValueError("centre depths z_c must be positive")
    z_t = target[:, 2]
    du = (pred[:, 0] - target[:, 0]) * z_t / K[:, 0]
    dv = (pred[:, 1] - target[:, 1]) * z_t / K[:, 1]
    dz = torch.log(pred[:, 2]) - torch.log(z_t)
    return (du.pow(2) + dv.pow(2) + dz.pow(2)).mean()
