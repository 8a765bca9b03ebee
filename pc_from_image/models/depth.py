"""Depth intermediation network (paper §3.1): VGG-16 encoder-decoder with skips, plus a centre head.

The network predicts, for an S x S crop:
- ``depth_rel`` (B, 1, S, S): depth of the visible surface minus the depth of the object centre, in
  object units (unit = bounding-sphere radius), zeroed outside the mask;
- a centre code (du, dv, s) that places the object along the ray (``center_from_code``).

Decoder: five 3x3 stride-2 transposed convs (256, 128, 64, 64, 64 x width) from the pool5 map
back to S x S; after each one the encoder stage output of the same resolution (conv5_3, conv4_3,
conv3_3, conv2_2, conv1_2) is concatenated (the paper's "skip connections link the related
layers"). Then 1x1 convs (64, 64, 64, 1).
"""

from __future__ import annotations

import torch
from torch import nn

from pc_from_image.config import DepthNetConfig, scaled
from pc_from_image.models.blocks import conv2d, deconv2d_x2
from pc_from_image.models.encoders import build_encoder, load_pretrained_encoder

IDENTITY_FIT = (1.0, 0.0, 0.0)


def center_from_code(
    code: torch.Tensor, K: torch.Tensor, size: int, depth_fit: tuple[float, float, float] = IDENTITY_FIT
) -> torch.Tensor:
    """Object centre (u_c, v_c, z_c) from the centre head's code.

    code: (B, 3) = (du, dv, s). K: (B, 4) crop intrinsics [fx, fy, cx, cy]. size: S.
    depth_fit: (a, b, c), the config's ``depth.center_depth_fit``.
    Returns (B, 3): u_c = S/2 + du S/2, v_c = S/2 + dv S/2 (continuous pixel coordinates of the
    centre's projection) and z_c from the head's depth z_head = (2 fx / S) exp(s) (object units):
    log z_c = a log z_head + b log(2 fx / S) + c. 2 fx / S is the depth at which a unit sphere spans
    the crop; the head learns the log-correction s. Because z_c is tied to fx, a wrong focal length
    moves the object along the ray and changes the back-projected shape, as in the paper's
    focal-length ablation. The identity fit (1, 0, 0) is the head alone; a fitted one blends the
    head with the training cameras' distance prior (`pcfi calibrate`), and z_c then scales as
    fx^(a + b) instead of fx.
    """
    if code.dim() != 2 or code.shape[1] != 3:
        raise ValueError(f"code must be (B, 3), got {tuple(code.shape)}")
    if K.shape != (code.shape[0], 4):
        raise ValueError(f"K must be (B, 4) = ({code.shape[0]}, 4), got {tuple(K.shape)}")
    half = size / 2.0
    u = half + code[:, 0] * half
    v = half + code[:, 1] * half
    log_f = torch.log(2.0 * K[:, 0] / size)
    a, b, c = depth_fit
    z = torch.exp(a * (log_f + code[:, 2]) + b * log_f + c)
    return torch.stack([u, v, z], dim=1)


def center_features(x: torch.Tensor, pool: str) -> torch.Tensor:
    """The centre head's input from the pool5 map x (B, C, h, w): "mean" -> (B, C), the global average
    (where things are in the crop is lost); "grid" -> (B, C*h*w), the map flattened."""
    if pool == "mean":
        return x.mean(dim=(2, 3))
    if pool == "grid":
        return x.flatten(1)
    raise ValueError(f"pool must be 'mean' or 'grid', got {pool!r}")


def _mirror_mean(code: torch.Tensor, b: int) -> torch.Tensor:
    """Mean of the codes of b crops (code[:b]) and of their mirrors (code[b:]), the mirrors' du negated: (2b, 3) -> (b, 3)."""
    return 0.5 * (code[:b] + code[b:] * code.new_tensor([-1.0, 1.0, 1.0]))


def code_from_center(
    center: torch.Tensor, K: torch.Tensor, size: int, depth_fit: tuple[float, float, float] = IDENTITY_FIT
) -> torch.Tensor:
    """Inverse of ``center_from_code`` for the same depth_fit (a > 0): center (B, 3), K (B, 4) -> code (B, 3)."""
    half = size / 2.0
    du = (center[:, 0] - half) / half
    dv = (center[:, 1] - half) / half
    log_f = torch.log(2.0 * K[:, 0] / size)
    a, b, c = depth_fit
    s = (torch.log(center[:, 2]) - b * log_f - c) / a - log_f
    return torch.stack([du, dv, s], dim=1)


class DepthNet(nn.Module):
    """(image (B, 3, S, S) normalised, mask (B, 1, S, S)) -> (depth_rel (B, 1, S, S), code (B, 3))."""

    def __init__(self, cfg: DepthNetConfig) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        self.encoder = build_encoder(cfg, 3 + int(cfg.mask_channel))
        dec = [scaled(c, cfg.width) for c in cfg.decoder_channels]
        skips = self.encoder.stage_channels[::-1]  # conv5_3, conv4_3, ..., conv1_2
        self.decoder = nn.ModuleList()
        cin = self.encoder.out_channels
        for cout, skip in zip(dec, skips):
            self.decoder.append(deconv2d_x2(cin, cout, cfg.norm))
            cin = cout + skip
        head: list[nn.Module] = []
        for c in cfg.head_channels:
            head.append(conv2d(cin, scaled(c, cfg.width), 1, cfg.norm))
            cin = scaled(c, cfg.width)
        head.append(nn.Conv2d(cin, 1, 1))
        self.head = nn.Sequential(*head)
        c5 = self.encoder.out_channels
        cells5 = (cfg.input_size // 2 ** len(cfg.stage_sizes)) ** 2  # cells of the pool5 map
        self.center_head = nn.Sequential(
            nn.Linear(c5 * (cells5 if cfg.center_pool == "grid" else 1), cfg.center_hidden), nn.ReLU(inplace=True), nn.Linear(cfg.center_hidden, 3)
        )
        # Start near the rule's prior (crop centre, z_c = 2 fx / S); weights small but not zero so
        # that the hidden layer receives gradient from the first step.
        nn.init.normal_(self.center_head[-1].weight, std=1e-3)
        nn.init.zeros_(self.center_head[-1].bias)
        self.offset_head: nn.Sequential | None = None
        if cfg.offset_head:
            self.offset_head = nn.Sequential(
                nn.Linear(c5 * cells5, cfg.offset_hidden), nn.ReLU(inplace=True), nn.Linear(cfg.offset_hidden, 1)
            )
            # Zero output at the start: a trained network given the head computes what it did before;
            # the last weight still gets gradient, so the head starts learning at once.
            nn.init.zeros_(self.offset_head[-1].weight)
            nn.init.zeros_(self.offset_head[-1].bias)
        if cfg.pretrained:
            load_pretrained_encoder(self.encoder, cfg)

    def _channels_last(self) -> bool:
        # Set by DepthIntermediationNet.for_inference: NHWC convolutions are ~25 % faster on the CPU
        # at batch 16 (docs/profile.md); the input must then be NHWC too.
        w = next(self.parameters())
        return w.dim() == 4 and w.is_contiguous(memory_format=torch.channels_last) and not w.is_contiguous()

    def forward(self, image: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if self.cfg.flip_test and not self.training:
            return self.flip_averaged(image, mask)
        return self.single(image, mask)

    def flip_averaged(self, image: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean of the outputs for the image and for its left-right mirror, mapped back.

        Mirroring the crop mirrors the visible surface, so the mirror's depth map is flipped back and
        its horizontal centre offset du negated; (dv, s) are unchanged. Both passes run as one batch.
        image (B, 3, S, S), mask (B, 1, S, S) -> (depth_rel (B, 1, S, S), code (B, 3)).
        """
        b = image.shape[0]
        depth, code = self.single(torch.cat([image, image.flip(-1)]), torch.cat([mask, mask.flip(-1)]))
        return 0.5 * (depth[:b] + depth[b:].flip(-1)), _mirror_mean(code, b)

    def center_code(self, image: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """The centre head alone (encoder + head, no decoder): image (B, 3, S, S), mask (B, 1, S, S) -> code (B, 3).
        Flip-averaged in eval mode when ``flip_test`` is set, as ``forward``."""
        if self.cfg.flip_test and not self.training:
            code = self._center_code(torch.cat([image, image.flip(-1)]), torch.cat([mask, mask.flip(-1)]))
            return _mirror_mean(code, image.shape[0])
        return self._center_code(image, mask)

    def _center_code(self, image: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        _, x = self.encoder(self._input(image, mask))
        return self.center_head(center_features(x, self.cfg.center_pool))

    def _input(self, image: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        s = self.cfg.input_size
        if image.dim() != 4 or image.shape[1:] != (3, s, s):
            raise ValueError(f"image must be (B, 3, {s}, {s}), got {tuple(image.shape)}")
        if mask.shape != (image.shape[0], 1, s, s):
            raise ValueError(f"mask must be (B, 1, {s}, {s}), got {tuple(mask.shape)}")
        x = torch.cat([image, mask.to(image.dtype)], dim=1) if self.cfg.mask_channel else image
        if self._channels_last():
            x = x.contiguous(memory_format=torch.channels_last)
        return x

    def single(self, image: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One pass: image (B, 3, S, S), mask (B, 1, S, S) -> (depth_rel (B, 1, S, S), code (B, 3))."""
        skips, x = self.encoder(self._input(image, mask))
        code = self.center_head(center_features(x, self.cfg.center_pool))
        # The offset head sees where the parts are (the map flattened), whatever the centre head pools.
        offset = self.offset_head(x.flatten(1))[:, :, None, None] if self.offset_head is not None else 0.0
        for deconv, skip in zip(self.decoder, skips[::-1]):
            x = torch.cat([deconv(x), skip], dim=1)
        depth = (self.head(x) + offset) * mask.to(x.dtype)
        return depth, code
