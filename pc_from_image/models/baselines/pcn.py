"""PCN-style completion baseline (Yuan et al., "PCN: Point Completion Network", 3DV 2018).

The paper's grid-size ablation compares against PCN "without any 3D grid encoding". This
module completes the same partial cloud as the grid model, from raw points:

    partial (B, P, 3) + valid (B, P)
      -> up to ``max_input_points`` valid points, evenly spaced in pixel order (deterministic)
      -> shared MLP 128, 256 -> max-pool g1 (256)            [PCN encoder, first PointNet]
      -> [point feature, g1] -> shared MLP 512, 1024 -> max-pool g (1024)   [second PointNet]
      -> FC 1024, 1024, m*3 -> coarse key points (B, m, 3)
      -> the same two-fold folding decoder as the grid model -> N = m u^2 points

PCN's own fine stage is one folding MLP; we reuse the grid model's decoder so the ablation
isolates the grid encoding + 3D CNN.
"""

from __future__ import annotations

import torch
from torch import nn

from pc_from_image.config import CompletionConfig, PCNConfig, scaled
from pc_from_image.models.blocks import SharedMLP
from pc_from_image.models.folding import FoldingDecoder


def subsample_valid(points: torch.Tensor, valid: torch.Tensor, count: int) -> torch.Tensor:
    """``count`` valid points per cloud, evenly spaced over the valid ones in index order.

    points: (B, P, 3), valid: (B, P) bool -> (B, count, 3). With fewer than ``count`` valid
    points some repeat (harmless under max-pooling). Differentiable w.r.t. points.
    """
    if points.dim() != 3 or points.shape[2] != 3 or valid.shape != points.shape[:2]:
        raise ValueError(f"points must be (B, P, 3) and valid (B, P), got {tuple(points.shape)}, {tuple(valid.shape)}")
    n_valid = valid.sum(dim=1)
    if bool((n_valid == 0).any()):
        raise ValueError(f"every cloud needs at least one valid point; empty clouds at {torch.nonzero(n_valid == 0).flatten().tolist()}")
    # Position of each valid point among the valid ones; pick ranks floor(j * n / count).
    order = torch.sort((~valid).to(torch.uint8), dim=1, stable=True).indices  # valid indices first, in order
    ranks = (torch.arange(count, device=points.device)[None, :] * n_valid[:, None]) // count
    index = order.gather(1, ranks)
    return points.gather(1, index[..., None].expand(-1, -1, 3))


class PCNCompletion(nn.Module):
    """(partial (B, P, 3), valid (B, P)) -> dict coarse (B, m, 3), keypoints (= coarse), points (B, N, 3)."""

    def __init__(self, cfg: PCNConfig, shape: CompletionConfig) -> None:
        super().__init__()
        cfg.validate()
        shape.validate()
        self.cfg = cfg
        self.m = shape.num_keypoints
        w = cfg.width
        e1 = [scaled(c, w) for c in cfg.encoder1]
        e2 = [scaled(c, w) for c in cfg.encoder2]
        self.mlp1 = SharedMLP([3, *e1])
        self.mlp2 = SharedMLP([2 * e1[-1], *e2])
        hidden = [scaled(c, w) for c in cfg.coarse_hidden]
        self.coarse = SharedMLP([e2[-1], *hidden, self.m * 3])
        self.folding = FoldingDecoder(
            e2[-1], self.m, shape.patch_u, tuple(scaled(h, w) for h in shape.folding_hidden), shape.patch_scale
        )

    def forward(self, partial: torch.Tensor, valid: torch.Tensor) -> dict[str, torch.Tensor]:
        x = subsample_valid(partial, valid, self.cfg.max_input_points)
        f = self.mlp1(x)
        g1 = f.max(dim=1).values
        f = self.mlp2(torch.cat([f, g1[:, None, :].expand_as(f)], dim=-1))
        g = f.max(dim=1).values
        coarse = self.coarse(g).reshape(-1, self.m, 3)
        return {"coarse": coarse, "keypoints": coarse, "points": self.folding(coarse, g)}
