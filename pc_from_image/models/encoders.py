"""Image encoders of the depth network (and of the PSGN baseline), by ``DepthNetConfig.encoder``.

An encoder maps the network input (B, C_in, S, S) to ``(skips, bottleneck)``: one skip per entry
of ``DepthNetConfig.stage_sizes`` (stage i: (B, stage_channels[i], S / 2^i, S / 2^i), taken
before that stage's 2x2 down-sampling) and the bottleneck (B, out_channels, S / 2^n, S / 2^n)
after the last of the n stages. The depth decoder concatenates the skips in reverse order, so
any module keeping this contract (and exposing ``stage_channels`` and ``out_channels``) plugs in.

A new backbone is one ``@register_encoder("name")`` builder here (or in a module imported here)
and ``--set depth.encoder=name``; the default "vgg" is the paper's VGG-16, built exactly as before
the registry existed, so its state-dict keys (``encoder.stages.*``) and old checkpoints are
unchanged. A checkpoint written before ``encoder`` existed lacks the key and reads as "vgg".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
from torch import nn

from pc_from_image.config import DepthNetConfig
from pc_from_image.models.vgg import VGGEncoder, load_torchvision_vgg16


@dataclass(frozen=True)
class EncoderEntry:
    """One registered encoder."""

    name: str  # the DepthNetConfig.encoder value that selects it
    build: Callable[[DepthNetConfig, int], nn.Module]  # (depth config, input channels) -> encoder module (module docstring)
    load_pretrained: Callable[[nn.Module, dict[str, torch.Tensor]], None] | None  # copies a ``depth.pretrained`` state dict in; None = not supported


ENCODERS: dict[str, EncoderEntry] = {}


def register_encoder(
    name: str, load_pretrained: Callable[[nn.Module, dict[str, torch.Tensor]], None] | None = None
) -> Callable[[Callable[[DepthNetConfig, int], nn.Module]], Callable[[DepthNetConfig, int], nn.Module]]:
    """Decorator: register ``build(cfg, in_channels) -> nn.Module`` as encoder ``name``."""

    def add(build: Callable[[DepthNetConfig, int], nn.Module]) -> Callable[[DepthNetConfig, int], nn.Module]:
        if name in ENCODERS:
            raise ValueError(f"encoder {name!r} is already registered")
        ENCODERS[name] = EncoderEntry(name, build, load_pretrained)
        return build

    return add


def encoder_entry(name: str) -> EncoderEntry:
    """The registered encoder ``name``; ValueError naming the registered ones."""
    if name not in ENCODERS:
        raise ValueError(f"depth.encoder must be one of {tuple(ENCODERS)}, got {name!r}")
    return ENCODERS[name]


def build_encoder(cfg: DepthNetConfig, in_channels: int) -> nn.Module:
    """The encoder ``cfg.encoder`` names, freshly initialised for ``in_channels`` input channels."""
    return encoder_entry(cfg.encoder).build(cfg, in_channels)


def load_pretrained_encoder(encoder: nn.Module, cfg: DepthNetConfig) -> None:
    """Copy the state dict at ``cfg.pretrained`` into ``encoder`` with the encoder's own loader."""
    entry = encoder_entry(cfg.encoder)
    if entry.load_pretrained is None:
        raise ValueError(f"depth.pretrained: encoder {cfg.encoder!r} has no pretrained-weight loader; drop depth.pretrained")
    state = torch.load(cfg.pretrained, map_location="cpu", weights_only=True)
    entry.load_pretrained(encoder, state)


@register_encoder("vgg", load_pretrained=load_torchvision_vgg16)
def _vgg(cfg: DepthNetConfig, in_channels: int) -> nn.Module:
    # VGG-16 with the config's width, norm, encoder_channels and stage_sizes (models/vgg.py).
    return VGGEncoder(cfg, in_channels)
