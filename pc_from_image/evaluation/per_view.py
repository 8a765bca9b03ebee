"""The numbers measured on one evaluated view: point-cloud metrics and depth errors (raw units).

Point metrics come from metrics.report.compare_clouds (paper eq. 4-6, F-score), renamed to
stable keys; nothing here scales a number (the x1000 / x10 of tables live in evaluation.tables).
Depth errors are measured on the depth map the network predicts, against the rendered GT depth,
over the GT mask pixels that hold a GT depth (every mask pixel for synth; Pix3D masks can cover
pixels its posed model misses).
"""

from __future__ import annotations

import numpy as np
import torch

POINT_KEYS = ("chamfer_l2", "chamfer_l1", "emd", "iou", "fscore", "precision", "recall")
DEPTH_KEYS = ("depth_mae", "depth_rel_mae")
ALL_KEYS = POINT_KEYS + DEPTH_KEYS


def point_metrics(
    pred: np.ndarray, gt: np.ndarray, protocol: str, fscore_tau: float, emd_points: int, seed: int, iou_resolution: int
) -> dict[str, float]:
    """pred: (N, 3), gt: (M, 3) view-object-frame clouds -> {POINT_KEYS: raw value in the protocol's unit}.

    chamfer_l2 (eq. 4, squared), chamfer_l1, emd (eq. 5, exact, both clouds resampled to emd_points
    with seeds seed / seed + 1 unless already that size), iou (GAL, iou_resolution^3), fscore,
    precision, recall at fscore_tau.
    """
    from pc_from_image.metrics.report import compare_clouds

    r = compare_clouds(pred, gt, protocol=protocol, fscore_tau=fscore_tau, n_emd=emd_points, seed=seed, iou_resolution=iou_resolution)
    tau = f"{fscore_tau:g}"
    return {
        "chamfer_l2": r["chamfer_l2"],
        "chamfer_l1": r["chamfer_l1"],
        "emd": r["emd"],
        "iou": r[f"iou_{iou_resolution}"],
        "fscore": r[f"fscore@{tau}"],
        "precision": r[f"precision@{tau}"],
        "recall": r[f"recall@{tau}"],
    }


def depth_errors(
    pred_rel: torch.Tensor, pred_zc: torch.Tensor, gt_rel: torch.Tensor, gt_zc: torch.Tensor, mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean absolute depth errors per view, in object units (NaN where no pixel is measured).

    pred_rel, gt_rel: (B, 1, S, S) depth relative to the (predicted / GT) object centre;
    pred_zc, gt_zc: (B,) centre depths z_c; mask: (B, 1, S, S) bool GT silhouette.
    Measured pixels: mask and GT depth z = gt_rel + gt_zc > 0.
    Returns (mae (B,): mean |(pred_rel + pred_zc) - (gt_rel + gt_zc)|, the camera z-depth error,
    which includes the error of the centre depth; rel_mae (B,): mean |pred_rel - gt_rel|, the
    shape of the visible surface with the centre placement factored out).
    """
    if pred_rel.dim() != 4 or pred_rel.shape[1] != 1:
        raise ValueError(f"pred_rel must be (B, 1, S, S), got {tuple(pred_rel.shape)}")
    b = pred_rel.shape[0]
    if gt_rel.shape != pred_rel.shape or mask.shape != pred_rel.shape:
        raise ValueError(f"gt_rel and mask must be {tuple(pred_rel.shape)}, got {tuple(gt_rel.shape)} and {tuple(mask.shape)}")
    if pred_zc.shape != (b,) or gt_zc.shape != (b,):
        raise ValueError(f"pred_zc and gt_zc must be ({b},), got {tuple(pred_zc.shape)} and {tuple(gt_zc.shape)}")
    if mask.dtype != torch.bool:
        raise ValueError(f"mask must be bool, got {mask.dtype}")
    pred_rel, gt_rel = pred_rel.double(), gt_rel.double()
    pred_z = pred_rel + pred_zc.double().reshape(b, 1, 1, 1)
    gt_z = gt_rel + gt_zc.double().reshape(b, 1, 1, 1)
    valid = mask & (gt_z > 0)
    count = valid.sum(dim=(1, 2, 3)).double()
    zero = torch.zeros((), dtype=torch.float64, device=pred_rel.device)
    abs_sum = torch.where(valid, (pred_z - gt_z).abs(), zero).sum(dim=(1, 2, 3))
    rel_sum = torch.where(valid, (pred_rel - gt_rel).abs(), zero).sum(dim=(1, 2, 3))
    nan = torch.full_like(count, float("nan"))
    ok = count > 0
    return torch.where(ok, abs_sum / count.clamp(min=1), nan), torch.where(ok, rel_sum / count.clamp(min=1), nan)
