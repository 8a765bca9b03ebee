"""Calibrating the centre head's depth on held-out views (`pcfi calibrate`).

The centre head reads z_c (the object's distance in bounding-sphere radii, which sets the lateral
scale of the back-projected partial cloud) from how much of its bounding sphere the silhouette
fills: a question of shape, answered noisily. The training cameras also carry a prior, their
distance range, which a silhouette-framed crop hides from the network. A least-squares fit in log
space,

    log z_c = a log z_head + b log(2 fx / S) + c,

blends the two; its three numbers are stored as ``depth.center_depth_fit`` (models.depth.
center_from_code), so the network's weights stay as trained. The fit is made on views the network
was not trained on (the val split by default): on train views the head is better than it is on new
objects (docs/results.md), and the fit would trust it too much.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class CenterDepthLogs:
    """Per view: log z_head (the head alone), log(2 fx / S), log of the true z_c; each (V,) float64."""

    head: np.ndarray
    focal: np.ndarray
    true: np.ndarray


def fit_center_depth(logs: CenterDepthLogs) -> tuple[float, float, float]:
    """(a, b, c) minimising sum (a head + b focal + c - true)^2 over the views.

    Raises ValueError for fewer than 3 views, non-finite values, a degenerate design (all views
    alike) or a fit with a <= 0 (the head carries no usable information on these views)."""
    head, focal, true = (np.asarray(x, dtype=np.float64) for x in (logs.head, logs.focal, logs.true))
    if not head.shape == focal.shape == true.shape or head.ndim != 1:
        raise ValueError(f"head, focal, true must be (V,) arrays of one length, got {head.shape}, {focal.shape}, {true.shape}")
    if head.shape[0] < 3:
        raise ValueError(f"the fit has 3 unknowns and needs at least 3 views, got {head.shape[0]}")
    if not (np.isfinite(head).all() and np.isfinite(focal).all() and np.isfinite(true).all()):
        raise ValueError("centre depths must be finite")
    # Conditioning of the centred, scaled columns: a head that only echoes the focal length (an
    # untrained one reads z_c = 2 fx / S) makes the fit arbitrary, not merely inexact.
    centred = np.stack([head - head.mean(), focal - focal.mean()], axis=1)
    spread = centred.std(axis=0)
    if not (spread > 1e-9).all() or np.linalg.cond(centred / spread) > 1e4:
        raise ValueError("the views do not vary enough in head depth and focal length to fit (a, b, c); use more or other views")
    design = np.stack([head, focal, np.ones_like(head)], axis=1)
    a, b, c = np.linalg.lstsq(design, true, rcond=None)[0]
    if not a > 0:
        raise ValueError(f"the fitted weight of the centre head is {a:.4f} <= 0: on these views it carries no information; keep the head alone")
    return float(a), float(b), float(c)


def relative_depth_error(logs: CenterDepthLogs, fit: tuple[float, float, float]) -> float:
    """Mean |z / z_true - 1| over the views when z_c comes from ``fit``."""
    a, b, c = fit
    z = np.exp(a * logs.head + b * logs.focal + c)
    return float(np.mean(np.abs(z / np.exp(logs.true) - 1.0)))


def center_depth_logs(model: Any, samples: Any, batch_size: int = 16) -> CenterDepthLogs:
    """The logs of one network over a TrainingSamples-like dataset: its centre head in eval mode
    (flip-averaged when the config says so), the identity fit, the crop intrinsics and true centres."""
    import torch
    from torch.utils.data import DataLoader

    from pc_from_image.models.depth import center_from_code

    size = model.config.depth.input_size
    head, focal, true = [], [], []
    model.eval()
    with torch.inference_mode():
        for batch in DataLoader(samples, batch_size=batch_size, shuffle=False):
            code = model.depth_net.center_code(batch["image"], batch["mask"])
            K = batch["K"].to(code.dtype)
            head.append(torch.log(center_from_code(code, K, size)[:, 2]).double().numpy())
            focal.append(torch.log(2.0 * K[:, 0] / size).double().numpy())
            true.append(torch.log(batch["gt_center"][:, 2]).double().numpy())
    return CenterDepthLogs(np.concatenate(head), np.concatenate(focal), np.concatenate(true))


def split_logs(model: Any, data: str | os.PathLike[str], split: str, items: int) -> CenterDepthLogs:
    """``center_depth_logs`` of ``model`` on ``items`` evenly spaced views (0 = all) of ``data``'s ``split``.
    Raises ValueError for a split without views."""
    from torch.utils.data import Subset

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.batches import evenly_spaced
    from pc_from_image.training.samples import TrainingSamples

    views = SynthDataset(data, split, preload=False, n_points=1)
    if len(views) == 0:
        raise ValueError(f"{data}: the {split!r} split has no views; pick another --split")
    return center_depth_logs(model, TrainingSamples(Subset(views, evenly_spaced(len(views), items)), model.config))


def calibrate(
    weights: str | os.PathLike[str], data: str | os.PathLike[str], out: str | os.PathLike[str],
    split: str = "val", items: int = 520, dtype: str = "float16",
) -> dict[str, Any]:
    """Fit ``depth.center_depth_fit`` of a depth-intermediation checkpoint on ``items`` evenly spaced
    views (0 = all) of ``data``'s ``split`` and write it, as a release file (training.export), to ``out``.

    Returns {"fit", "views", "error_head", "error_stored", "error_fit", "file": export info}: the
    mean relative error of z_c with the head alone, with the checkpoint's stored fit, with the new one."""
    import torch

    from pc_from_image.models.build import load_model
    from pc_from_image.models.depth import IDENTITY_FIT
    from pc_from_image.training.export import export_checkpoint

    if items != 0 and items < 3:
        raise ValueError(f"items must be 0 (all) or >= 3 (the fit has 3 unknowns), got {items}")
    model, ckpt = load_model(weights, torch.device("cpu"))
    if ckpt["model_kind"] != "pipeline":
        raise ValueError(f"{weights}: only a depth-intermediation checkpoint has a centre head to calibrate (this is {ckpt['model_kind']!r})")
    logs = split_logs(model, data, split, items)
    fit = fit_center_depth(logs)
    info = export_checkpoint(weights, out, dtype, {"depth.center_depth_fit": list(fit)})
    return {
        "fit": list(fit), "views": int(logs.head.shape[0]),
        "error_head": relative_depth_error(logs, IDENTITY_FIT),
        "error_stored": relative_depth_error(logs, tuple(model.config.depth.center_depth_fit)),
        "error_fit": relative_depth_error(logs, fit),
        "file": info,
    }
