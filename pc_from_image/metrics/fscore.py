"""F-score at a distance threshold (Tatarchenko et al. 2019, "What do single-view 3D reconstruction
networks learn?", §4; Knapitsch et al. 2017, Tanks and Temples).

precision(tau) = fraction of predicted points whose nearest ground-truth point is closer than tau,
recall(tau)    = fraction of ground-truth points whose nearest predicted point is closer than tau,
F(tau)         = 2 P R / (P + R), and 0 when P + R = 0.

The comparison is strict (distance < tau) as in the paper and its reference code
(lmb-freiburg/what3d, util.calculate_fscore; note that code's variable names swap precision and
recall, which leaves F unchanged). tau is in the units of the clouds, i.e. of the normalisation
protocol (metrics.normalize): 0.01 = 1 % of the bounding-sphere radius for `object`, 1 % of the
longest bounding-box side for `pix3d`.
"""

from __future__ import annotations

import math

import torch

from pc_from_image.metrics.chamfer import _masked_mean, _safe_sqrt, nearest_sq_dists


def precision_recall(
    pred: torch.Tensor,
    gt: torch.Tensor,
    tau: float,
    valid_pred: torch.Tensor | None = None,
    valid_gt: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """pred: (B, N, 3), gt: (B, M, 3), tau > 0 -> (precision (B,), recall (B,)) in [0, 1], no gradient."""
    if not (isinstance(tau, (int, float)) and math.isfinite(tau) and tau > 0):
        raise ValueError(f"tau must be a positive finite distance, got {tau!r}")
    with torch.no_grad():
        d_pg = _safe_sqrt(nearest_sq_dists(pred, gt, valid_pred, valid_gt))
        d_gp = _safe_sqrt(nearest_sq_dists(gt, pred, valid_gt, valid_pred))
        hit_p = (d_pg < tau).to(pred.dtype)
        hit_g = (d_gp < tau).to(pred.dtype)
        if valid_pred is not None:
            hit_p = hit_p * valid_pred.to(pred.dtype)
        if valid_gt is not None:
            hit_g = hit_g * valid_gt.to(pred.dtype)
        return _masked_mean(hit_p, valid_pred), _masked_mean(hit_g, valid_gt)


def fscore(
    pred: torch.Tensor,
    gt: torch.Tensor,
    tau: float,
    valid_pred: torch.Tensor | None = None,
    valid_gt: torch.Tensor | None = None,
) -> torch.Tensor:
    """pred: (B, N, 3), gt: (B, M, 3), tau > 0 -> F-score (B,) in [0, 1] (0 where P + R = 0)."""
    p, r = precision_recall(pred, gt, tau, valid_pred, valid_gt)
    denom = p + r
    return torch.where(denom > 0, 2 * p * r / denom.clamp_min(torch.finfo(denom.dtype).tiny), torch.zeros_like(denom))
