"""Grid completion (paper §3.2): 3D CNN on the BPS delta field -> complete-cloud deltas + confidence.

Shapes for k = 32, width 1 (every size comes from ``CompletionConfig``):

    encoding (B, k^3, 3) -> (B, 3, 32, 32, 32)
    conv3d 32  @32^3 -> pool -> 16^3      (skip e1: 32 @ 32^3)
    conv3d 64  @16^3 -> pool -> 8^3       (skip e2: 64 @ 16^3)
    conv3d 128 @8^3  -> pool -> 4^3       (skip e3: 128 @ 8^3)
    conv3d 256 @4^3  -> pool -> 2^3       (skip e4: 256 @ 4^3)
    flatten 256*2^3 = 2048 -> FC 1024 -> FC 2048 -> reshape (256, 2, 2, 2)
    deconv 128 -> 4^3 (+e4)  -> deconv 64 -> 8^3 (+e3) -> deconv 32 -> 16^3 (+e2) -> deconv 32 -> 32^3 (+e1)
    1x1x1 heads: delta (3) and confidence logit (1) per grid point
    top-m confident coarse points -> folding (u x u patch each) -> N = m u^2 points; or, with
    ``fold=False``, the m key points are the output (m = N, u = 1)

The second FC's size is C * (k / 2^levels)^3 so that it reshapes back into a 3D tensor
(2048 = 256 * 2^3 here). The decoder skips (U-Net style concatenation) are our addition; the
paper does not say whether its decoder has them (``skip=False`` removes them).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from pc_from_image.config import CompletionConfig, scaled
from pc_from_image.encoding.bps import grid_points, grid_to_volume, volume_to_grid
from pc_from_image.geometry.sampling import farthest_point_order
from pc_from_image.models.blocks import conv_block
from pc_from_image.models.folding import FoldingDecoder


def select_keypoints(coarse: torch.Tensor, confidence: torch.Tensor, m: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The m most confident coarse points.

    coarse: (B, K, 3), confidence: (B, K) -> (keypoints (B, m, 3), index (B, m) int64).
    Ordered by decreasing confidence; ties go to the lower grid index. We use a stable
    descending sort rather than ``torch.topk`` because topk does not document its tie order.
    The index carries no gradient; the selected points' coordinates (grid + delta) do.
    """
    if coarse.dim() != 3 or coarse.shape[2] != 3 or confidence.shape != coarse.shape[:2]:
        raise ValueError(f"coarse must be (B, K, 3) and confidence (B, K), got {tuple(coarse.shape)}, {tuple(confidence.shape)}")
    if not 0 < m <= coarse.shape[1]:
        raise ValueError(f"m must be in [1, {coarse.shape[1]}], got {m}")
    index = torch.sort(confidence.detach(), dim=1, descending=True, stable=True).indices[:, :m]
    keypoints = coarse.gather(1, index[..., None].expand(-1, -1, 3))
    return keypoints, index


def select_spread_keypoints(
    coarse: torch.Tensor, confidence: torch.Tensor, m: int, pool: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """m key points spread over the surface: farthest-point sampling among the confident cells
    (logit > 0), at most ``pool`` of them (the most confident), so that a confident region cannot
    take every point. A cloud with at most m confident cells takes its m most confident cells, as
    select_keypoints: FPS among unconfident cells would seek the outliers.

    coarse: (B, K, 3), confidence: (B, K) logits -> (keypoints (B, m, 3), index (B, m) int64). As
    in select_keypoints, the index carries no gradient and the points do.
    """
    if not m <= pool <= coarse.shape[1]:
        raise ValueError(f"pool must be in [m={m}, K={coarse.shape[1]}], got {pool}")
    _, cand = select_keypoints(coarse, confidence, pool)
    confident = (confidence.detach() > 0).sum(1).clamp(min=m, max=pool).tolist()
    pts = coarse.detach().gather(1, cand[..., None].expand(-1, -1, 3)).to("cpu", torch.float64).numpy()
    order = np.stack([farthest_point_order(p[:n], m) if n > m else np.arange(m) for p, n in zip(pts, confident)])
    index = cand.gather(1, torch.from_numpy(order).to(cand.device))
    return coarse.gather(1, index[..., None].expand(-1, -1, 3)), index


class GridCompletion(nn.Module):
    """encoding (B, k^3, 3) of a partial cloud -> dict of the complete cloud's predictions.

    Keys: delta (B, k^3, 3), coarse (B, k^3, 3) = grid + delta, confidence (B, k^3) logits,
    keypoint_index (B, m), keypoints (B, m, 3), points (B, N, 3).
    """

    def __init__(self, cfg: CompletionConfig) -> None:
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        k, levels = cfg.grid_k, len(cfg.conv_channels)
        self.bottleneck = k // 2**levels
        enc = [scaled(c, cfg.width) for c in cfg.conv_channels]
        dec = [scaled(c, cfg.width) for c in cfg.deconv_channels]
        fc1, fc2 = (scaled(c, cfg.width) for c in cfg.fc_sizes)
        cells = self.bottleneck**3
        self.encoder = nn.ModuleList()
        cin = 3
        for c in enc:
            self.encoder.append(conv_block(nn.Conv3d(cin, c, 3, padding=1, bias=cfg.norm == "none"), c, cfg.norm, 3))
            cin = c
        self.pool = nn.MaxPool3d(2)
        self.fc = nn.Sequential(
            nn.Linear(cin * cells, fc1), nn.ReLU(inplace=True), nn.Linear(fc1, fc2), nn.ReLU(inplace=True)
        )
        self.seed_channels = fc2 // cells
        self.decoder = nn.ModuleList()
        cin = self.seed_channels
        pad = (cfg.deconv_kernel - 2) // 2
        for c, skip in zip(dec, enc[::-1]):
            conv = nn.ConvTranspose3d(cin, c, cfg.deconv_kernel, stride=2, padding=pad, bias=cfg.norm == "none")
            self.decoder.append(conv_block(conv, c, cfg.norm, 3))
            cin = c + (skip if cfg.skip else 0)
        self.delta_head = nn.Conv3d(cin, 3, 1)
        self.confidence_head = nn.Conv3d(cin, 1, 1)
        if cfg.fold:
            self.folding = FoldingDecoder(
                fc1, cfg.num_keypoints, cfg.patch_u, tuple(scaled(h, cfg.width) for h in cfg.folding_hidden), cfg.patch_scale
            )

    def forward(self, encoding: torch.Tensor) -> dict[str, torch.Tensor]:
        k = self.cfg.grid_k
        if encoding.dim() != 3 or encoding.shape[1:] != (k**3, 3):
            raise ValueError(f"encoding must be (B, {k**3}, 3), got {tuple(encoding.shape)}")
        b = encoding.shape[0]
        x = grid_to_volume(encoding, k)
        skips = []
        for conv in self.encoder:
            x = conv(x)
            skips.append(x)
            x = self.pool(x)
        feature = self.fc[:2](x.reshape(b, -1))
        n = self.bottleneck
        x = self.fc[2:](feature).reshape(b, self.seed_channels, n, n, n)
        for deconv, skip in zip(self.decoder, skips[::-1]):
            x = deconv(x)
            if self.cfg.skip:
                x = torch.cat([x, skip], dim=1)
        delta = volume_to_grid(self.delta_head(x))
        confidence = volume_to_grid(self.confidence_head(x))[..., 0]
        coarse = grid_points(k, encoding.device, encoding.dtype)[None] + delta
        m, pool = self.cfg.num_keypoints, int(round(self.cfg.keypoint_pool * self.cfg.num_keypoints))
        if pool > m:
            keypoints, index = select_spread_keypoints(coarse, confidence, m, min(pool, coarse.shape[1]))
        else:
            keypoints, index = select_keypoints(coarse, confidence, m)
        points = self.folding(keypoints, feature) if self.cfg.fold else keypoints
        return {
            "delta": delta,
            "coarse": coarse,
            "confidence": confidence,
            "keypoint_index": index,
            "keypoints": keypoints,
            "points": points,
        }
