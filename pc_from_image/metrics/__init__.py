"""Reconstruction metrics: Chamfer (eq. 4), F-score, EMD (eq. 5), GAL voxel IoU (eq. 6), the named
normalisation protocols and the reporting layer (the only place that applies the x1000 of tables).
Definitions, scales and citations: docs/metrics.md."""

from pc_from_image.metrics.chamfer import chamfer_distance, nearest_indices, nearest_sq_dists
from pc_from_image.metrics.emd import approx_matching, emd_approx, emd_exact, emd_exact_batch, exact_matching
from pc_from_image.metrics.fscore import fscore, precision_recall
from pc_from_image.metrics.iou import voxel_iou, voxel_occupancy
from pc_from_image.metrics.normalize import PROTOCOLS, Protocol, bbox_normalize, get_protocol, normalize_pair
from pc_from_image.metrics.report import TABLE_SCALE, compare_clouds, resample

__all__ = [
    "PROTOCOLS",
    "Protocol",
    "TABLE_SCALE",
    "approx_matching",
    "bbox_normalize",
    "chamfer_distance",
    "compare_clouds",
    "emd_approx",
    "emd_exact",
    "emd_exact_batch",
    "exact_matching",
    "fscore",
    "get_protocol",
    "nearest_indices",
    "nearest_sq_dists",
    "normalize_pair",
    "precision_recall",
    "resample",
    "voxel_iou",
    "voxel_occupancy",
]
