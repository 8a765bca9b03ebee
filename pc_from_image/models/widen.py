"""A trained depth network made wider without forgetting: Net2WiderNet (Chen, Goodfellow & Shlens, ICLR 2016).

Each layer's new output channels copy existing ones (channel j < n keeps j; a new one copies a
random old one), and every consumer of that layer divides the weights it reads from a copied
channel by the number of copies, so the sum it forms is unchanged. With BatchNorm, copies of a
channel have equal batch statistics and equal running statistics, so the widened network computes
the same function in train and in eval mode. Small noise on the copies' incoming weights breaks
their symmetry (with Adam, copies that start equal stay equal: its steps do not depend on the
gradient's scale). GroupNorm is refused: copying channels changes which ones share a group.

Applied by ``pcfi export SRC --out DST --set depth.width=W`` (training.export), whose file then
starts a wider run with ``pcfi train --init-from DST --set depth.width=W``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch
from torch import nn

from pc_from_image.config import DepthNetConfig
from pc_from_image.models.depth import DepthNet


@dataclass(frozen=True)
class ChannelMap:
    """How the channels of one (possibly concatenated) feature map of the wide network come from the narrow one's.

    old: (n_new,) long, the narrow network's channel each new channel copies; count: (n_new,) float,
    how many new channels copy that same old channel (what a consumer divides by).
    """

    old: torch.Tensor
    count: torch.Tensor
    n_old: int = 0  # for a widened layer: its first n_old channels are the narrow layer's, in place; the rest copies

    @staticmethod
    def identity(n: int) -> "ChannelMap":
        return ChannelMap(torch.arange(n), torch.ones(n), n)

    @staticmethod
    def widen(n_old: int, n_new: int, generator: torch.Generator) -> "ChannelMap":
        """Channels 0..n_old-1 keep their place; the n_new - n_old new ones copy random old ones."""
        if n_new < n_old:
            raise ValueError(f"cannot narrow a layer from {n_old} to {n_new} channels")
        extra = torch.randint(0, n_old, (n_new - n_old,), generator=generator)
        old = torch.cat([torch.arange(n_old), extra])
        count = torch.bincount(old, minlength=n_old).to(torch.float32)[old]
        return ChannelMap(old, count, n_old)

    def then(self, other: "ChannelMap", offset: int) -> "ChannelMap":
        """This map concatenated with ``other``, whose old channels start at ``offset`` of the narrow concatenation."""
        return ChannelMap(torch.cat([self.old, other.old + offset]), torch.cat([self.count, other.count]))

    def __len__(self) -> int:
        return len(self.old)


def _widen_conv(old: nn.Module, new: nn.Module, cin: ChannelMap, cout: ChannelMap | None,
                noise: float = 0.0, generator: torch.Generator | None = None) -> None:
    """Copy a Conv2d / ConvTranspose2d / Linear into its wider twin. cout None: its outputs are not widened.
    noise: relative std of the perturbation added to the incoming weights of copied output channels."""
    w = old.weight.detach()
    transposed = isinstance(old, nn.ConvTranspose2d)
    out_dim = 1 if transposed else 0  # ConvTranspose2d weights are (in, out, kh, kw)
    shape = [1] * w.dim()
    shape[1 - out_dim] = -1
    w = w.index_select(1 - out_dim, cin.old) / cin.count.view(shape)
    if cout is not None:
        w = w.index_select(out_dim, cout.old)
        copies = torch.arange(len(cout)) >= cout.n_old
        if noise > 0 and bool(copies.any()):
            mask_shape = [1] * w.dim()
            mask_shape[out_dim] = -1
            eps = torch.randn(w.shape, generator=generator) * (noise * float(w.std()))
            w = w + eps * copies.view(mask_shape)
    if tuple(w.shape) != tuple(new.weight.shape):
        raise ValueError(f"widened weight {tuple(w.shape)} does not fit {tuple(new.weight.shape)}")
    with torch.no_grad():
        new.weight.copy_(w)
        if old.bias is not None:
            new.bias.copy_(old.bias.detach()[cout.old] if cout is not None else old.bias.detach())


def _widen_norm(old: nn.Module, new: nn.Module, cout: ChannelMap) -> None:
    if isinstance(old, nn.Identity):
        return
    if not isinstance(old, nn.BatchNorm2d):
        raise ValueError(f"widening supports depth.norm 'batch' or 'none', not {type(old).__name__} (copies would change its groups)")
    with torch.no_grad():
        for name in ("weight", "bias", "running_mean", "running_var"):
            getattr(new, name).copy_(getattr(old, name).detach()[cout.old])
        new.num_batches_tracked.copy_(old.num_batches_tracked)


def _widen_block(old: nn.Sequential, new: nn.Sequential, cin: ChannelMap, generator: torch.Generator, noise: float) -> ChannelMap:
    """conv -> norm -> ReLU block (models.blocks.conv_block); returns its output's channel map."""
    cout = ChannelMap.widen(_out_channels(old), _out_channels(new), generator)
    _widen_conv(old[0], new[0], cin, cout, noise, generator)
    _widen_norm(old[1], new[1], cout)
    return cout


def widen_depth_net(net: DepthNet, width: float, noise: float = 0.01, seed: int = 0) -> DepthNet:
    """The depth network ``net`` at channel multiplier ``width`` (>= its own), computing the same function
    up to ``noise`` (relative std of the perturbation of copied channels' incoming weights; 0 = exact).

    Returns a new DepthNet in ``net``'s train/eval mode; ``net`` is unchanged.
    """
    cfg: DepthNetConfig = net.cfg
    if width < cfg.width:
        raise ValueError(f"depth.width can only grow by widening ({cfg.width} -> {width})")
    if noise < 0:
        raise ValueError(f"noise must be >= 0, got {noise}")
    if cfg.norm == "group":
        raise ValueError("widening needs depth.norm 'batch' or 'none': copied channels would change GroupNorm's groups")
    wide = DepthNet(replace(cfg, width=width, pretrained=None))
    g = torch.Generator().manual_seed(seed)
    cmap = ChannelMap.identity(net.encoder.stages[0][0][0].weight.shape[1])  # image (+ mask) channels
    skips: list[ChannelMap] = []
    for old_stage, new_stage in zip(net.encoder.stages, wide.encoder.stages):
        for old_block, new_block in zip(old_stage, new_stage):
            cmap = _widen_block(old_block, new_block, cmap, g, noise)
        skips.append(cmap)
    pool5 = cmap
    for old_block, new_block, skip in zip(net.decoder, wide.decoder, skips[::-1]):
        out = _widen_block(old_block, new_block, cmap, g, noise)
        cmap = out.then(skip, offset=_out_channels(old_block))
    for old_layer, new_layer in zip(net.head, wide.head):
        if isinstance(old_layer, nn.Sequential):
            cmap = _widen_block(old_layer, new_layer, cmap, g, noise)
        else:  # the final 1-channel conv
            _widen_conv(old_layer, new_layer, cmap, None)
    for old_mlp, new_mlp in ((net.center_head, wide.center_head), (net.offset_head, wide.offset_head)):
        if old_mlp is not None:  # the offset head is optional
            cells = old_mlp[0].weight.shape[1] // net.encoder.out_channels  # 1 (mean pool) or h * w (the map flattened)
            _widen_mlp(old_mlp, new_mlp, pool5, cells)
    wide.train(net.training)
    return wide


def _out_channels(block: nn.Sequential) -> int:
    conv = block[0]
    return conv.weight.shape[1] if isinstance(conv, nn.ConvTranspose2d) else conv.weight.shape[0]


def _widen_mlp(old_mlp: nn.Sequential, new_mlp: nn.Sequential, pool5: ChannelMap, cells: int) -> None:
    """An MLP head (Linear, ReLU, Linear) on the pool5 map pooled to ``cells`` values per channel."""
    # The map is flattened as (C, h, w): input index c * cells + p.
    old = (pool5.old[:, None] * cells + torch.arange(cells)).flatten()
    count = pool5.count[:, None].expand(-1, cells).flatten()
    _widen_conv(old_mlp[0], new_mlp[0], ChannelMap(old, count), None)
    new_mlp[2].load_state_dict(old_mlp[2].state_dict())  # hidden width is not scaled
