"""All metrics for one (prediction, ground truth) pair, the only place where numbers get table scaling.

Raw values are in the protocol's unit (metrics.normalize). Published tables (PSGN, Pixel2Mesh,
GraphX, and the paper's Table 1) print CD and EMD multiplied by 1000; ``scaled`` holds exactly those
two numbers, nothing else is ever scaled.
"""

from __future__ import annotations

import numpy as np
import torch

from pc_from_image.metrics.chamfer import chamfer_distance
from pc_from_image.metrics.emd import emd_exact
from pc_from_image.metrics.fscore import precision_recall
from pc_from_image.metrics.iou import voxel_iou
from pc_from_image.metrics.normalize import get_protocol, normalize_pair

TABLE_SCALE = 1000.0
"""Factor applied to CD and EMD in published tables (and in ``scaled``)."""


def resample(points: np.ndarray, n: int, seed: int) -> np.ndarray:
    """points: (M, 3) -> (n, 3): a seeded subset without replacement if M > n, else all M points
    plus n - M seeded draws with replacement (duplicates), in a seeded order; unchanged if M == n."""
    m = points.shape[0]
    if m == n:
        return points
    rng = np.random.default_rng(seed)
    if m > n:
        idx = rng.choice(m, size=n, replace=False)
    else:
        idx = rng.permutation(np.concatenate([np.arange(m), rng.choice(m, size=n - m, replace=True)]))
    return points[idx]


def compare_clouds(
    pred,
    gt,
    protocol: str = "object",
    fscore_tau: float = 0.01,
    n_emd: int = 1024,
    seed: int = 0,
    iou_resolution: int = 32,
) -> dict:
    """pred: (N, 3), gt: (M, 3) arrays -> dict of metrics (plain Python numbers, JSON-ready).

    protocol: "object" | "pix3d" | "none" (metrics.normalize). fscore_tau: F-score threshold in the
    protocol's unit (0.01 = 1 % of the GT bounding-sphere radius for `object`, of the longest bbox side
    for `pix3d`). EMD needs equal sizes: if N == M <= n_emd both clouds are used as they are, otherwise
    each cloud whose size differs from n_emd is resampled to n_emd (see ``resample``; seeds seed and
    seed + 1 for pred and gt), so the result is deterministic.
    """
    proto = get_protocol(protocol)
    if not isinstance(n_emd, (int, np.integer)) or n_emd < 1:
        raise ValueError(f"n_emd must be a positive integer, got {n_emd!r}")
    p, g = normalize_pair(pred, gt, proto.name)
    pt = torch.from_numpy(p)[None]
    gtt = torch.from_numpy(g)[None]
    with torch.no_grad():
        cd_l2 = float(chamfer_distance(pt, gtt, squared=True)[0])
        cd_l1 = float(chamfer_distance(pt, gtt, squared=False)[0])
    prec, rec = (float(x[0]) for x in precision_recall(pt, gtt, fscore_tau))
    f = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0

    if p.shape[0] == g.shape[0] and p.shape[0] <= n_emd:
        p_emd, g_emd = p, g
    else:
        p_emd, g_emd = resample(p, int(n_emd), seed), resample(g, int(n_emd), seed + 1)
    emd = emd_exact(p_emd, g_emd)
    iou = voxel_iou(p, g, proto.grid_lo, proto.grid_hi, iou_resolution)

    tau = f"{fscore_tau:g}"
    iou_key = f"iou_{iou_resolution}"
    return {
        "protocol": proto.name,
        "unit": proto.unit,
        "n_pred": int(p.shape[0]),
        "n_gt": int(g.shape[0]),
        "chamfer_l2": cd_l2,
        "chamfer_l1": cd_l1,
        f"precision@{tau}": prec,
        f"recall@{tau}": rec,
        f"fscore@{tau}": f,
        "emd": emd,
        "emd_points": int(p_emd.shape[0]),
        iou_key: iou,
        "scaled": {"CD x1000": cd_l2 * TABLE_SCALE, "EMD x1000": emd * TABLE_SCALE},
        "conventions": {
            "chamfer_l2": "paper eq. 4: mean squared NN distance, both directions summed",
            "chamfer_l1": "mean Euclidean NN distance, both directions summed (PCN); PoinTr halves it",
            f"precision@{tau}": f"share of pred points with a GT point closer than {tau} (Tatarchenko et al. 2019)",
            f"recall@{tau}": f"share of GT points with a pred point closer than {tau}",
            f"fscore@{tau}": "2PR/(P+R)",
            "emd": "paper eq. 5: mean squared distance, exact optimal bijection",
            "emd_points": "points per cloud used for EMD (seeded resampling when sizes differ)",
            iou_key: f"GAL voxel IoU on [{proto.grid_lo:g}, {proto.grid_hi:g}]^3, {iou_resolution}^3 voxels",
            "CD x1000": "chamfer_l2 x 1000, as in published tables",
            "EMD x1000": "emd x 1000, as in published tables",
        },
    }
