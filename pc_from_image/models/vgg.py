"""VGG-16 convolutional encoder (Simonyan & Zisserman 2015) with a width multiplier.

Five stages of 3x3 convs (64,64 | 128,128 | 256x3 | 512x3 | 512x3, times ``width``), each
ended by a 2x2 max-pool. The paper encodes a 224 x 224 image "up to conv5_3 ... into 512 feature
maps of size 7 x 7"; conv5_3 itself is 14 x 14 at 224, so 7 x 7 is the map after the fifth pool.
We keep all five pools (bottleneck = pool5, 7 x 7 at S = 224) and hand the pre-pool output of
every stage (conv1_2 ... conv5_3) to the decoder as skip connections.
"""

from __future__ import annotations

import re

import torch
from torch import nn

from pc_from_image.config import DepthNetConfig, scaled
from pc_from_image.models.blocks import conv2d


class VGGEncoder(nn.Module):
    """image (B, C_in, S, S) -> (skips, bottleneck).

    skips: list of 5 tensors, stage i output before its pool: (B, c_i, S / 2^i, S / 2^i).
    bottleneck: (B, c_5, S / 32, S / 32), the pool5 map.
    """

    def __init__(self, cfg: DepthNetConfig, in_channels: int) -> None:
        super().__init__()
        self.norm = cfg.norm
        channels = [scaled(c, cfg.width) for c in cfg.encoder_channels]
        self.stages = nn.ModuleList()
        self.stage_channels: list[int] = []
        i = 0
        cin = in_channels
        for n in cfg.stage_sizes:
            layers = []
            for _ in range(n):
                layers.append(conv2d(cin, channels[i], 3, cfg.norm))
                cin = channels[i]
                i += 1
            self.stages.append(nn.Sequential(*layers))
            self.stage_channels.append(cin)
        self.pool = nn.MaxPool2d(2)
        self.out_channels = cin

    def forward(self, x: torch.Tensor) -> tuple[list[torch.Tensor], torch.Tensor]:
        skips = []
        for stage in self.stages:
            x = stage(x)
            skips.append(x)
            x = self.pool(x)
        return skips, x

    def convs(self) -> list[nn.Conv2d]:
        """The 3x3 convs in forward order (13 for VGG-16)."""
        return [m for m in self.modules() if isinstance(m, nn.Conv2d)]

    def norms(self) -> list[nn.BatchNorm2d]:
        return [m for m in self.modules() if isinstance(m, nn.BatchNorm2d)]


def load_torchvision_vgg16(encoder: VGGEncoder, state_dict: dict[str, torch.Tensor]) -> None:
    """Copy torchvision ``vgg16`` / ``vgg16_bn`` ``features.*`` weights into ``encoder``.

    Convs are matched by their order in ``features`` (13 of them); BatchNorm layers likewise when
    both sides have them. An extra input channel (the mask) is zero-initialised so the loaded
    network initially computes exactly the RGB VGG features. Shapes must match width 1.0.
    """
    idx = {}
    for key in state_dict:
        m = re.fullmatch(r"features\.(\d+)\.(weight|bias|running_mean|running_var)", key)
        if m:
            idx.setdefault(int(m.group(1)), set()).add(m.group(2))
    conv_ids = [i for i in sorted(idx) if state_dict[f"features.{i}.weight"].dim() == 4]
    bn_ids = [i for i in sorted(idx) if "running_mean" in idx[i]]
    convs, bns = encoder.convs(), encoder.norms()
    if len(conv_ids) != len(convs):
        raise ValueError(f"state dict has {len(conv_ids)} convs in features.*, the encoder has {len(convs)}")
    if bool(bn_ids) != bool(bns) or (bns and len(bn_ids) != len(bns)):
        raise ValueError(
            f"state dict has {len(bn_ids)} BatchNorms, the encoder {len(bns)}: load vgg16 weights with "
            f"depth.norm='none' and vgg16_bn weights with depth.norm='batch'"
        )
    with torch.no_grad():
        for i, conv in zip(conv_ids, convs):
            w = state_dict[f"features.{i}.weight"]
            ok = w.shape[0] == conv.weight.shape[0] and w.shape[2:] == conv.weight.shape[2:]
            if not ok or w.shape[1] > conv.weight.shape[1]:
                raise ValueError(
                    f"features.{i}.weight has shape {tuple(w.shape)}, encoder conv has {tuple(conv.weight.shape)} "
                    f"(pretrained weights need depth.width = 1.0)"
                )
            conv.weight.zero_()
            conv.weight[:, : w.shape[1]].copy_(w)
            b = state_dict.get(f"features.{i}.bias")
            if conv.bias is not None and b is not None:
                conv.bias.copy_(b)
        for ci, i, bn in zip(conv_ids, bn_ids, bns):
            for name in ("weight", "bias", "running_mean", "running_var"):
                getattr(bn, name).copy_(state_dict[f"features.{i}.{name}"])
            b = state_dict.get(f"features.{ci}.bias")
            if b is not None:
                # Our convs before a BN have no bias; folding it into the running mean keeps eval outputs equal.
                bn.running_mean.sub_(b)
