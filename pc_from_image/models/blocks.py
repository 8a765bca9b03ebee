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


def fuse_conv_batchnorm(module: nn.Module) -> int:
    """Fold every BatchNorm that directly follows a conv in an nn.Sequential into that conv (eval only).

    In eval mode BatchNorm is a per-channel affine map of the conv's output, so the conv's weight
    and bias can absorb it: one pass over the activations less per block (the depth and completion
    networks spend ~10 % of a CPU forward in batch_norm). The BatchNorm becomes nn.Identity. Changes
    ``module`` in place and returns the number of pairs fused. Raises ValueError in train mode,
    where BatchNorm uses batch statistics and cannot be folded.
    """
    if module.training:
        raise ValueError("fuse_conv_batchnorm needs eval mode (BatchNorm with its running statistics); call .eval() first")
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    fused = 0
    for seq in [m for m in module.modules() if isinstance(m, nn.Sequential)]:
        for i in range(len(seq) - 1):
            conv, bn = seq[i], seq[i + 1]
            if isinstance(conv, nn.modules.conv._ConvNd) and isinstance(bn, nn.modules.batchnorm._BatchNorm) and bn.track_running_stats:
                seq[i] = fuse_conv_bn_eval(conv, bn, transpose=isinstance(conv, nn.modules.conv._ConvTransposeNd))
                seq[i + 1] = nn.Identity()
                fused += 1
    return fused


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
