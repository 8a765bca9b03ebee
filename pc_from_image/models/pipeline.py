"""The full network (paper §3): depth -> back-projection -> grid encoding -> completion -> folding.

Every step is differentiable (back-projection, the BPS gather, coarse = grid + delta, folding),
so losses on the completed cloud reach the depth network; only the nearest-neighbour indices
of the encoding and the key-point selection are discrete.
"""

from __future__ import annotations

import torch
from torch import nn

from pc_from_image.config import ModelConfig
from pc_from_image.encoding.bps import bps_encode
from pc_from_image.geometry.projection import backproject_object
from pc_from_image.models.baselines.pcn import PCNCompletion
from pc_from_image.models.blocks import fuse_conv_batchnorm
from pc_from_image.models.completion import GridCompletion
from pc_from_image.models.depth import DepthNet, center_from_code


class DepthIntermediationNet(nn.Module):
    """forward(image (B, 3, S, S) normalised, mask (B, 1, S, S), K (B, 4) crop intrinsics) -> dict.

    Keys: depth_rel (B, 1, S, S), center_code (B, 3), center (B, 3) = (u_c, v_c, z_c),
    partial (B, S*S, 3) + partial_valid (B, S*S) bool (object frame), then the completion's keys:
    for ``completion_kind="grid"`` encoding (B, k^3, 3), delta, coarse (B, k^3, 3),
    confidence (B, k^3) logits, keypoint_index (B, m), keypoints (B, m, 3), points (B, N, 3);
    for ``"pcn"`` coarse = keypoints (B, m, 3) and points.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        config.validate()
        self.config = config
        self.depth_net = DepthNet(config.depth)
        if config.completion_kind == "grid":
            self.completion: nn.Module = GridCompletion(config.completion)
        else:
            self.completion = PCNCompletion(config.pcn, config.completion)

    def forward(self, image: torch.Tensor, mask: torch.Tensor, K: torch.Tensor) -> dict[str, torch.Tensor]:
        if K.dim() != 2 or K.shape != (image.shape[0], 4):
            raise ValueError(f"K must be (B, 4) = ({image.shape[0]}, 4), got {tuple(K.shape)}")
        depth, code = self.depth_net(image, mask)
        return self.forward_from_depth(depth, code, mask, K)

    def forward_from_depth(self, depth: torch.Tensor, code: torch.Tensor, mask: torch.Tensor, K: torch.Tensor) -> dict[str, torch.Tensor]:
        """Everything after the depth network: depth (B, 1, S, S), centre code (B, 3), mask (B, 1, S, S),
        K (B, 4) -> the forward's dict (evaluation.perturb alters depth or K before this step)."""
        center, partial, valid = self.partial_from_depth(depth, code, mask, K)
        out = self.complete(partial, valid)
        out.update(depth_rel=depth, center_code=code, center=center, partial=partial, partial_valid=valid)
        return out

    def partial_from_depth(
        self, depth: torch.Tensor, code: torch.Tensor, mask: torch.Tensor, K: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The depth network's outputs as a partial cloud: depth (B, 1, S, S), centre code (B, 3),
        mask (B, 1, S, S), K (B, 4) -> (center (B, 3), partial (B, S*S, 3) object frame, valid (B, S*S) bool)."""
        center = center_from_code(code, K.to(depth.dtype), self.config.depth.input_size, self.config.depth.center_depth_fit)
        partial, valid = backproject_object(depth[:, 0], mask[:, 0] > 0.5, K, center)
        return center, partial, valid

    def for_inference(self) -> "DepthIntermediationNet":
        """Eval mode, every BatchNorm folded into the conv before it (models.blocks.fuse_conv_batchnorm),
        and on the CPU the depth network in channels-last memory format: same outputs up to float
        rounding, faster (docs/profile.md). The fused network is for inference only: its
        state_dict no longer matches a checkpoint's. Returns self."""
        self.eval()
        fuse_conv_batchnorm(self)
        if next(self.parameters()).device.type == "cpu":
            self.depth_net.to(memory_format=torch.channels_last)
        return self

    def complete(self, partial: torch.Tensor, valid: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Completion stage alone: partial (B, P, 3) object frame, valid (B, P) bool or None (all valid).

        A cloud with no valid point (a training view whose mask is empty) is completed from the object
        centre alone: its first point is set to the origin and marked valid."""
        if partial.dim() != 3 or partial.shape[2] != 3:
            raise ValueError(f"partial must be (B, P, 3), got {tuple(partial.shape)}")
        if valid is None:
            valid = torch.ones(partial.shape[:2], dtype=torch.bool, device=partial.device)
        partial, valid = centre_for_empty(partial, valid)
        if self.config.completion_kind == "pcn":
            return self.completion(partial, valid)
        cc = self.config.completion
        encoding = bps_encode(partial, cc.grid_k, valid, max_points=cc.max_encoded_points)
        out = self.completion(encoding)
        out["encoding"] = encoding
        return out


def centre_for_empty(partial: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """partial (B, P, 3), valid (B, P) bool -> the same, with the first point of every cloud that has no
    valid point set to the origin (the object centre) and marked valid; other clouds are untouched.

    Some renders of thin library models show nothing from one camera (docs/data.md); without this one
    such view stops a joint or completion run in the encoding's nearest-point search."""
    empty = ~valid.any(dim=1)
    if not bool(empty.any()):
        return partial, valid
    fill = torch.zeros_like(valid)
    fill[:, 0] = empty
    partial = torch.where(fill.unsqueeze(-1), torch.zeros((), dtype=partial.dtype, device=partial.device), partial)
    return partial, valid | fill
