"""Small building blocks shared by the networks: normalisation choice, conv blocks, shared MLPs."""

from __future__ import annotations

import torch
from torch import nn


def norm_layer(kind: str, channels: int, dims: int) -> nn.Module:
    """Normalisation after a conv: "batch" (BatchNorm{1,2,3}d), "group" (<= 8 groups) or "none"."""
    if kind == "batch":
        return {1: nn.BatchNorm1d, 2: nn.BatchNorm2d, 3: nn.BatchNorm3d}[dims](channels)
    if kind == "group":
        groups = next(g for g in (8, 4, 2, 1) if channels % g == 0)
        return nn.GroupNorm(groups, channels)
    if kind == "none":
        return nn.Identity()
    raise ValueError(f"norm must be 'batch', 'group' or 'none', got {kind!r}")


def conv_block(conv: nn.Module, out_channels: int, norm: str, dims: int) -> nn.Sequential:
    """conv -> norm -> ReLU; the conv has a bias only when no normalisation follows it."""
    return nn.Sequential(conv, norm_layer(norm, out_channels, dims), nn.ReLU(inplace=True))


def conv2d(cin: int, cout: int, kernel: int, norm: str) -> nn.Sequential:
    """Same-size 2D conv block: (B, cin, H, W) -> (B, cout, H, W)."""
    conv = nn.Conv2d(cin, cout, kernel, padding=kernel // 2, bias=norm == "none")
    return conv_block(conv, cout, norm, 2)


def deconv2d_x2(cin: int, cout: int, norm: str) -> nn.Sequential:
    """3x3 stride-2 transposed conv that exactly doubles H and W: (B, cin, H, W) -> (B, cout, 2H, 2W)."""
    conv = nn.ConvTranspose2d(cin, cout, 3, stride=2, padding=1, output_padding=1, bias=norm == "none")
    return conv_block(conv, cout, norm, 2)


class SharedMLP(nn.Module):
    """Per-point MLP on (B, N, C_in) -> (B, N, C_out); ReLU between layers, none after the last.

    Implemented with ``nn.Linear`` on the last axis so that any number of points works; no
    normalisation (batch statistics across points of different clouds would mix samples).
    """

    def __init__(self, sizes: list[int], final_activation: bool = False) -> None:
        super().__init__()
        if len(sizes) < 2:
            raise ValueError(f"SharedMLP needs at least input and output sizes, got {sizes}")
        layers: list[nn.Module] = []
        for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
            layers.append(nn.Linear(a, b))
            if i < len(sizes) - 2 or final_activation:
                layers.append(nn.ReLU(inplace=True))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)
