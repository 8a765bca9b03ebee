"""Stage-1 losses of the depth network: masked depth L2 / L1, the multi-scale gradient term and the centre-placement loss."""

from __future__ import annotations

import torch


def _bool_mask(mask: torch.Tensor) -> torch.Tensor:
    """A bool or {0, 1} mask as bool, same shape."""
    return mask > 0.5 if mask.dtype != torch.bool else mask


def _masked_diff(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(pred - target zeroed outside the mask, masked pixel count >= 1); shapes as depth_loss."""
    if pred.shape != target.shape or pred.shape != mask.shape:
        raise ValueError(f"pred, target and mask must share a shape, got {tuple(pred.shape)}, {tuple(target.shape)}, {tuple(mask.shape)}")
    m = _bool_mask(mask)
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


GRAD_SCALES = (1, 2, 4, 8)


def depth_grad_loss(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, scales: tuple[int, ...] = GRAD_SCALES
) -> torch.Tensor:
    """Multi-scale gradient matching on relative depth (MiDaS, Ranftl et al. 2020, eq. 11, on the residual).

    pred, target: (B, 1, H, W) or (B, H, W), object units; mask: same shape, bool or {0, 1}.
    r = pred - target. At each scale s the maps are subsampled with stride s and, for every pair of
    horizontally or vertically adjacent samples that both lie in the mask, |r_a - r_b| is summed;
    the loss is the mean over scales of that sum divided by the scale's number of pairs (0 where a
    scale has none). A residual that is constant over the object costs nothing: the term measures
    slope errors (a surface seen tilted the wrong way), which an L1 on depth counts only where they
    add up, and the coarse scales see the long-range ones. Targets outside the mask are ignored.
    """
    if not scales or any(int(s) != s or s < 1 for s in scales):
        raise ValueError(f"scales must be positive integers, got {scales}")
    diff, _ = _masked_diff(pred, target, mask)
    m = _bool_mask(mask)
    total = diff.new_zeros(())
    for s in scales:
        r, v = diff[..., ::s, ::s], m[..., ::s, ::s]
        pair_x, pair_y = v[..., :, 1:] & v[..., :, :-1], v[..., 1:, :] & v[..., :-1, :]
        summed = ((r[..., :, 1:] - r[..., :, :-1]).abs() * pair_x).sum() + ((r[..., 1:, :] - r[..., :-1, :]).abs() * pair_y).sum()
        total = total + summed / (pair_x.sum() + pair_y.sum()).clamp(min=1)
    return total / len(scales)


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
