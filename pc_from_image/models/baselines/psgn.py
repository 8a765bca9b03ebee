"""PSGN-style baseline (Fan, Su, Guibas, "A Point Set Generation Network", CVPR 2017).

Direct regression image -> points, no depth, no camera model:

    image (+ mask channel) -> VGG encoder (same layout as the depth network's, own width)
      -> pool5 map (B, C, S/32, S/32)
      FC branch:     adaptive-avg-pool to 4 x 4 -> flatten -> FC (2048, 1024) -> (N - g^2) x 3
      deconv branch: adaptive-avg-pool to g/4 -> two 3x3 stride-2 deconvs -> 3x3 conv to 3
                     channels -> a g x g map of points (g^2)
      points = concat(FC points, deconv points): (B, N, 3) in the object frame

Fan et al. flatten the full feature map into the FC layers and use a 32 x 24 deconv map; the
4 x 4 pooling (instead of a 7 x 7 flatten: 3x fewer FC weights) and the square g x g map are
our choices so that N = 1024 splits as 768 + 16^2.
"""

from __future__ import annotations

import dataclasses

import torch
from torch import nn
from torch.nn import functional as F

from pc_from_image.config import ModelConfig, scaled
from pc_from_image.models.blocks import conv2d, deconv2d_x2
from pc_from_image.models.encoders import build_encoder

_FC_POOL = 4


class PSGN(nn.Module):
    """(image (B, 3, S, S) normalised, mask (B, 1, S, S)) -> {"points": (B, N, 3)}."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        config.validate()
        self.config = config
        p = config.psgn
        self.depth_cfg = dataclasses.replace(config.depth, width=p.width, pretrained=None)
        self.encoder = build_encoder(self.depth_cfg, 3 + int(self.depth_cfg.mask_channel))
        c = self.encoder.out_channels
        self.g = p.deconv_grid
        self.n_fc = p.num_points - self.g**2
        hidden = [scaled(h, p.width) for h in p.fc_hidden]
        layers: list[nn.Module] = []
        cin = c * _FC_POOL**2
        for h in hidden:
            layers += [nn.Linear(cin, h), nn.ReLU(inplace=True)]
            cin = h
        layers.append(nn.Linear(cin, self.n_fc * 3))
        self.fc = nn.Sequential(*layers)
        if self.g:
            mid = scaled(128, p.width)
            norm = self.depth_cfg.norm
            self.deconv = nn.Sequential(
                deconv2d_x2(c, mid, norm), deconv2d_x2(mid, mid, norm), conv2d(mid, mid, 3, norm), nn.Conv2d(mid, 3, 3, padding=1)
            )

    def forward(self, image: torch.Tensor, mask: torch.Tensor) -> dict[str, torch.Tensor]:
        s = self.depth_cfg.input_size
        if image.dim() != 4 or image.shape[1:] != (3, s, s):
            raise ValueError(f"image must be (B, 3, {s}, {s}), got {tuple(image.shape)}")
        if mask.shape != (image.shape[0], 1, s, s):
            raise ValueError(f"mask must be (B, 1, {s}, {s}), got {tuple(mask.shape)}")
        x = torch.cat([image, mask.to(image.dtype)], dim=1) if self.depth_cfg.mask_channel else image
        _, x = self.encoder(x)
        b = x.shape[0]
        pts = [self.fc(F.adaptive_avg_pool2d(x, _FC_POOL).reshape(b, -1)).reshape(b, self.n_fc, 3)]
        if self.g:
            y = self.deconv(F.adaptive_avg_pool2d(x, self.g // 4))
            pts.append(y.reshape(b, 3, self.g * self.g).transpose(1, 2))
        return {"points": torch.cat(pts, dim=1)}
