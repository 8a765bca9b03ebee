"""Controlled corruptions of the pipeline at evaluation time (paper §4.4 ablations).

Two knobs, each applied between the depth network and the back-projection, so that everything
downstream (encoding, completion, folding) sees exactly what a worse depth estimate or a wrong
camera would give it:

- depth noise: i.i.d. Gaussian noise on the *predicted* relative depth of the masked pixels, at a
  requested PSNR. The paper does not define the peak; here it is the range (max - min) of the clean
  predicted depth inside the mask of each view, so PSNR = 20 log10(range / sigma) per view.
- focal error: the intrinsics the pipeline is given have fx and fy multiplied by ``focal_scale``
  (1.2 = a focal length 20 % too long), the principal point unchanged, as when a user passes a wrong
  ``--focal-px``. The centre head's depth z_c is tied to fx (models.depth.center_from_code), so
  the error moves the object along its ray and changes the perspective of the back-projection.

The ground truth is never touched: the error is measured against the true object frame.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def noise_sigma_for_psnr(depth_rel: torch.Tensor, mask: torch.Tensor, psnr_db: float) -> torch.Tensor:
    """Per-view noise standard deviation giving ``psnr_db`` against the clean depth.

    depth_rel: (B, 1, H, W). mask: (B, 1, H, W) bool or {0, 1}. Returns sigma (B,) =
    (max - min of depth_rel inside the mask) / 10^(psnr_db / 20); 0 for a view with an empty mask.
    """
    if depth_rel.dim() != 4 or depth_rel.shape[1] != 1:
        raise ValueError(f"depth_rel must be (B, 1, H, W), got {tuple(depth_rel.shape)}")
    if mask.shape != depth_rel.shape:
        raise ValueError(f"mask must match depth_rel {tuple(depth_rel.shape)}, got {tuple(mask.shape)}")
    if not math.isfinite(psnr_db):
        raise ValueError(f"psnr_db must be finite, got {psnr_db}")
    inside = mask.bool().flatten(1)
    d = depth_rel.flatten(1)
    big = torch.finfo(d.dtype).max
    hi = torch.where(inside, d, torch.full_like(d, -big)).amax(dim=1)
    lo = torch.where(inside, d, torch.full_like(d, big)).amin(dim=1)
    peak = torch.where(inside.any(dim=1), hi - lo, torch.zeros_like(hi))
    return peak / (10.0 ** (psnr_db / 20.0))


def add_depth_noise(
    depth_rel: torch.Tensor, mask: torch.Tensor, psnr_db: float, generator: torch.Generator | None = None
) -> torch.Tensor:
    """depth_rel plus Gaussian noise of noise_sigma_for_psnr inside the mask (unchanged outside).

    depth_rel, mask: (B, 1, H, W). The noise is drawn from ``generator`` (seeded by the caller for
    a reproducible evaluation). Returns a new (B, 1, H, W) tensor.
    """
    sigma = noise_sigma_for_psnr(depth_rel, mask, psnr_db)
    noise = torch.randn(depth_rel.shape, generator=generator, dtype=depth_rel.dtype, device="cpu").to(depth_rel.device)
    return depth_rel + noise * sigma.view(-1, 1, 1, 1) * mask.to(depth_rel.dtype)


def scale_focal(K: torch.Tensor, focal_scale: float) -> torch.Tensor:
    """K (B, 4) = [fx, fy, cx, cy] with fx, fy multiplied by focal_scale (> 0); a new tensor."""
    if K.dim() != 2 or K.shape[1] != 4:
        raise ValueError(f"K must be (B, 4), got {tuple(K.shape)}")
    if not (math.isfinite(focal_scale) and focal_scale > 0):
        raise ValueError(f"focal_scale must be a positive number, got {focal_scale}")
    out = K.clone()
    out[:, :2] = out[:, :2] * focal_scale
    return out


class PerturbedForward(nn.Module):
    """forward(batch) -> the pipeline's outputs with the depth noise / focal error applied.

    model: a DepthIntermediationNet (grid or PCN completion). batch: collated TrainingSamples
    (image, mask, K). psnr_db None = no noise; focal_scale 1.0 = the true focal length.
    """

    def __init__(self, model: nn.Module, psnr_db: float | None = None, focal_scale: float = 1.0, seed: int = 0) -> None:
        super().__init__()
        if not hasattr(model, "depth_net") or not hasattr(model, "forward_from_depth"):
            raise ValueError("depth noise and focal errors apply to the depth-intermediation pipeline only (this model predicts no depth map)")
        scale_focal(torch.zeros(1, 4), focal_scale)  # validates focal_scale early
        self.model = model
        self.psnr_db = psnr_db
        self.focal_scale = float(focal_scale)
        self.generator = torch.Generator().manual_seed(int(seed))

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        m = self.model
        mask = batch["mask"]
        depth, code = m.depth_net(batch["image"], mask)
        if self.psnr_db is not None:
            depth = add_depth_noise(depth, mask > 0.5, self.psnr_db, self.generator)
        return m.forward_from_depth(depth, code, mask, scale_focal(batch["K"], self.focal_scale))


class SwappedDepthForward(nn.Module):
    """forward(batch) -> the pipeline's outputs with one half of the depth estimate replaced by the truth.

    ``keep="shape"``: the predicted relative depth with the ground-truth centre (what the centre
    head's error costs); ``keep="center"``: the ground-truth relative depth with the predicted centre
    (what the relative depth's error costs). batch: collated TrainingSamples (image, mask, K,
    gt_depth_rel, gt_center).
    """

    KEEPS = ("shape", "center")

    def __init__(self, model: nn.Module, keep: str) -> None:
        super().__init__()
        if not hasattr(model, "depth_net") or not hasattr(model, "forward_from_depth"):
            raise ValueError("swapping depth or centre applies to the depth-intermediation pipeline only (this model predicts no depth map)")
        if keep not in self.KEEPS:
            raise ValueError(f"keep must be one of {self.KEEPS}, got {keep!r}")
        self.model, self.keep = model, keep

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        from pc_from_image.models.depth import code_from_center

        m = self.model
        mask, K = batch["mask"], batch["K"]
        depth, code = m.depth_net(batch["image"], mask)
        if self.keep == "shape":
            code = code_from_center(batch["gt_center"].to(code.dtype), K.to(code.dtype), m.config.depth.input_size, m.config.depth.center_depth_fit)
        else:
            depth = batch["gt_depth_rel"].to(depth.dtype)
        return m.forward_from_depth(depth, code, mask, K)

