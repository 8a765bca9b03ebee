"""Typed configuration of one evaluation (`pcfi evaluate`); imports no torch.

Every CLI option is one field. ``validate`` checks values only; files are checked when the
evaluation opens them (evaluation.sources, training.checkpoint).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from pc_from_image.data.sources import parse_data_spec
from pc_from_image.devices import DEVICES
from pc_from_image.evaluation.sources import eval_data_kinds

DEPTH_SOURCES = ("predicted", "gt", "gt-center", "gt-depth")


@dataclass
class EvalConfig:
    """One evaluation: which checkpoints, on which data, measured how."""

    weights: tuple[str, ...] = ()  # checkpoint files (pcfi train), one table row each, in this order
    data: str = ""  # --data: "DIR" / "synth:DIR" (a rendered data set) or "pix3d:ROOT" (Pix3D chair subset): the data.sources kinds that provide ground_truth
    split: str = "test"  # split to evaluate: train | val | test (Pix3D: train | test)
    protocol: str = "object"  # normalisation protocol of the metrics (metrics.normalize): object | pix3d | none
    limit: int = 0  # evaluate this many evenly spaced views of the split; 0 = all
    batch_size: int = 8  # views per forward pass
    device: str = "auto"  # auto (cuda when present) | cpu | cuda
    seed: int = 0  # torch seed and the seed of the EMD resampling (metrics.report.resample)
    gt_points: int = 0  # ground-truth points per view for CD / F-score / IoU; 0 = all stored (16384 for synth)
    fscore_tau: float = 0.01  # F-score threshold in the protocol's unit (0.01 = 1 %)
    emd_points: int = 1024  # points per cloud for the exact EMD (each cloud resampled to this, seeded)
    iou_resolution: int = 32  # voxels per axis of the GAL IoU grid (paper: 32)
    workers: int = 0  # threads computing per-view metrics next to the forward passes; 0 = one per CPU core
    categories: tuple[str, ...] = field(default_factory=tuple)  # categories to keep (synth only); empty = all
    pix3d_train_count: int = 3000  # Pix3D: the first this many chair records (JSON order) are train, the rest test (paper)
    depth_noise_psnr: float | None = None  # add Gaussian noise at this PSNR (dB) to the predicted depth (evaluation.perturb); None = clean
    depth_source: str = "predicted"  # predicted (the full pipeline) | gt (oracle: complete the GT partial cloud, GT centre; isolates the completion) | gt-center (predicted relative depth, GT centre) | gt-depth (GT relative depth, predicted centre)
    focal_scale: float = 1.0  # give the pipeline fx, fy times this (1.2 = focal 20 % too long; evaluation.perturb); 1 = true focal

    def validate(self) -> "EvalConfig":
        """Check every field; returns self. ValueError names the field and the value."""
        if not self.weights:
            raise ValueError("weights: give at least one checkpoint (--weights FILE)")
        parse_data_spec(self.data, eval_data_kinds())
        from pc_from_image.metrics.normalize import PROTOCOLS  # the metrics package imports torch

        if self.protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {tuple(PROTOCOLS)}, got {self.protocol!r}")
        if self.device not in DEVICES:
            raise ValueError(f"device must be one of {DEVICES}, got {self.device!r}")
        for name in ("batch_size", "emd_points", "iou_resolution"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("limit", "gt_points", "workers", "pix3d_train_count"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        if not (isinstance(self.fscore_tau, (int, float)) and math.isfinite(self.fscore_tau) and self.fscore_tau > 0):
            raise ValueError(f"fscore_tau must be a positive distance, got {self.fscore_tau!r}")
        if self.depth_noise_psnr is not None and not (
            isinstance(self.depth_noise_psnr, (int, float)) and math.isfinite(self.depth_noise_psnr)
        ):
            raise ValueError(f"depth_noise_psnr must be a finite number of dB (or None = no noise), got {self.depth_noise_psnr!r}")
        if not (isinstance(self.focal_scale, (int, float)) and math.isfinite(self.focal_scale) and self.focal_scale > 0):
            raise ValueError(f"focal_scale must be a positive number (1 = the true focal length), got {self.focal_scale!r}")
        if self.depth_source not in DEPTH_SOURCES:
            raise ValueError(f"depth_source must be one of {DEPTH_SOURCES}, got {self.depth_source!r}")
        if self.depth_source != "predicted" and self.perturbed():
            raise ValueError(f"depth_source {self.depth_source!r} uses ground-truth depth or centre: it cannot be combined with depth noise or a focal error")
        self.weights = tuple(str(w) for w in self.weights)
        self.categories = tuple(self.categories)
        return self

    def perturbed(self) -> bool:
        """True when depth noise or a focal error is applied (evaluation.perturb)."""
        return self.depth_noise_psnr is not None or self.focal_scale != 1.0

    def to_dict(self) -> dict:
        """Plain JSON-ready dict of every field."""
        d = dataclasses.asdict(self)
        d["weights"] = list(self.weights)
        d["categories"] = list(self.categories)
        return d
