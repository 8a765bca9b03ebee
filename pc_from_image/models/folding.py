"""Folding decoder (FoldingNet, Yang et al. 2018; as used by PCN, Yuan et al. 2018).

Each of m key points unfolds a fixed u x u patch of 2D grid coordinates into u^2 points around
itself: two MLP "folds" on [2D grid coords (or fold-1 output), key point, global feature], the
second fold's output is an offset added to the key point. N = m * u^2.
"""

from __future__ import annotations

import torch
from torch import nn

from pc_from_image.models.blocks import SharedMLP


def patch_grid(u: int, scale: float) -> torch.Tensor:
    """(u*u, 2) fixed 2D patch coordinates: a u x u lattice on [-scale, scale]^2, row-major."""
    if u <= 0:
        raise ValueError(f"u must be positive, got {u}")
    t = torch.linspace(-scale, scale, u) if u > 1 else torch.zeros(1)
    gy, gx = torch.meshgrid(t, t, indexing="ij")
    return torch.stack([gx.reshape(-1), gy.reshape(-1)], dim=1)


class _Fold(nn.Module):
    """MLP on [local (L), key point (3), feature (F)] -> 3 per point.

    The feature is identical for every point of a cloud, so its share of the first layer
    is computed once per cloud and broadcast (same function as a Linear on the concatenation).
    """

    def __init__(self, local_dim: int, feature_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        if not hidden:
            raise ValueError("folding needs at least one hidden layer")
        self.point_in = nn.Linear(local_dim + 3, hidden[0])
        self.feature_in = nn.Linear(feature_dim, hidden[0], bias=False)
        self.rest = SharedMLP([hidden[0], *hidden[1:], 3])

    def forward(self, local: torch.Tensor, key: torch.Tensor, feature: torch.Tensor) -> torch.Tensor:
        """local: (B, P, L), key: (B, P, 3), feature: (B, F) -> (B, P, 3)."""
        h = self.point_in(torch.cat([local, key], dim=-1)) + self.feature_in(feature)[:, None, :]
        return self.rest(torch.relu(h))


class FoldingDecoder(nn.Module):
    """(keypoints (B, m, 3), feature (B, F)) -> points (B, m*u^2, 3), patch j of key point i at i*u^2 + j."""

    def __init__(self, feature_dim: int, num_keypoints: int, u: int, hidden: tuple[int, ...], patch_scale: float):
        super().__init__()
        self.m = num_keypoints
        self.t = u * u
        self.register_buffer("grid", patch_grid(u, patch_scale), persistent=False)
        self.fold1 = _Fold(2, feature_dim, hidden)
        self.fold2 = _Fold(3, feature_dim, hidden)

    def forward(self, keypoints: torch.Tensor, feature: torch.Tensor) -> torch.Tensor:
        if keypoints.dim() != 3 or keypoints.shape[1:] != (self.m, 3):
            raise ValueError(f"keypoints must be (B, {self.m}, 3), got {tuple(keypoints.shape)}")
        b = keypoints.shape[0]
        key = keypoints[:, :, None, :].expand(b, self.m, self.t, 3).reshape(b, self.m * self.t, 3)
        grid = self.grid.to(keypoints.dtype)[None, None].expand(b, self.m, self.t, 2).reshape(b, self.m * self.t, 2)
        folded = self.fold1(grid, key, feature)
        return key + self.fold2(folded, key, feature)
