"""The model-kind and encoder registries: lookups, extension, and checkpoints written before them."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from torch import nn

from pc_from_image.config import DepthNetConfig, ModelConfig
from pc_from_image.models import encoders
from pc_from_image.models.build import MODELS, build_model, load_model, register_model
from pc_from_image.models.depth import DepthNet
from pc_from_image.models.vgg import VGGEncoder
from pc_from_image.training.checkpoint import check_model_config, matching_components, stored_model_dict

SHIPPED = Path(__file__).resolve().parents[2] / "weights" / "pcfi-cpu-surface-synth13.pt"


def test_model_kinds_are_registry_entries(tiny):
    cfg = tiny
    assert set(MODELS) >= {"pipeline", "psgn"}
    entry = MODELS["pipeline"]
    assert entry.components == {
        "depth_net": ("depth",),
        "depth_net.center_head": ("depth",),
        "depth_net.offset_head": ("depth",),
        "completion": ("completion_kind", "completion", "pcn"),
    }
    # a weight belongs to the longest component its name starts with
    assert entry.owner("depth_net.center_head.0.weight") == "depth_net.center_head"
    assert entry.owner("depth_net.encoder.convs.0.weight") == "depth_net" and entry.owner("completion.x") == "completion"
    assert entry.owner("other.x") is None and MODELS["psgn"].owner("anything") == ""
    # a component ignores the fields the other nested components own, never its own
    head, offset = ("depth.center_pool", "depth.center_hidden"), ("depth.offset_head", "depth.offset_hidden")
    assert entry.ignored_fields("depth_net") == head + offset == entry.ignored_fields("completion")
    assert entry.ignored_fields("depth_net.center_head") == offset
    assert entry.ignored_fields("depth_net.offset_head") == head
    assert type(build_model("pipeline", cfg)).__name__ == "DepthIntermediationNet"
    with pytest.raises(ValueError, match=r"model kind must be one of \('pipeline', 'psgn'"):
        build_model("gan", cfg)
    with pytest.raises(ValueError, match="model kind 'psgn' is already registered"):
        register_model("psgn", components={"": ()})(lambda c: nn.Identity())


def test_default_encoder_is_the_vgg_with_unchanged_state_dict_keys(tiny):
    cfg = tiny.depth
    assert cfg.encoder == "vgg"
    net = DepthNet(cfg)
    assert type(net.encoder) is VGGEncoder
    plain = VGGEncoder(cfg, 4)
    assert [f"encoder.{k}" for k in plain.state_dict()] == [k for k in net.state_dict() if k.startswith("encoder.")]


def test_unknown_encoder_names_the_registered_ones():
    cfg = DepthNetConfig(input_size=32, width=0.125, encoder="resnet")
    with pytest.raises(ValueError, match=r"depth.encoder must be one of \('vgg'.*got 'resnet'"):
        DepthNet(cfg)
    with pytest.raises(ValueError, match="depth.encoder must be the name of a registered encoder"):
        DepthNetConfig(encoder="").validate()


def test_a_registered_encoder_plugs_into_the_depth_network(monkeypatch):
    class Tiny(nn.Module):
        """One strided conv per stage: the encoder contract of models/encoders.py."""

        def __init__(self, cfg: DepthNetConfig, cin: int) -> None:
            super().__init__()
            self.stage_channels = [4] * len(cfg.stage_sizes)
            self.convs = nn.ModuleList(nn.Conv2d(cin if i == 0 else 4, 4, 3, padding=1) for i in range(len(cfg.stage_sizes)))
            self.pool = nn.MaxPool2d(2)
            self.out_channels = 4

        def forward(self, x):
            skips = []
            for conv in self.convs:
                x = conv(x)
                skips.append(x)
                x = self.pool(x)
            return skips, x

    monkeypatch.setattr(encoders, "ENCODERS", dict(encoders.ENCODERS))
    encoders.register_encoder("tiny")(Tiny)
    net = DepthNet(DepthNetConfig(input_size=32, width=0.125, center_hidden=8, encoder="tiny"))
    assert isinstance(net.encoder, Tiny)
    depth, code = net(torch.randn(2, 3, 32, 32), torch.ones(2, 1, 32, 32, dtype=torch.bool))
    assert depth.shape == (2, 1, 32, 32) and code.shape == (2, 3)
    with pytest.raises(ValueError, match="encoder 'tiny' has no pretrained-weight loader"):
        DepthNet(DepthNetConfig(input_size=32, width=0.125, encoder="tiny", pretrained="x.pt"))


def _old_checkpoint(cfg: ModelConfig) -> dict:
    """A checkpoint dict as written before DepthNetConfig.encoder existed."""
    stored = cfg.to_dict()
    del stored["depth"]["encoder"]
    return {"model_kind": "pipeline", "stage": "joint", "config": {"model": stored, "train": {"preset": "x"}}}


def test_a_checkpoint_without_the_encoder_key_reads_as_vgg_and_still_matches(tiny):
    cfg = tiny
    ckpt = _old_checkpoint(cfg)
    assert ModelConfig.from_dict(ckpt["config"]["model"]).depth.encoder == "vgg"
    assert stored_model_dict(ckpt) == cfg.to_dict()
    check_model_config(ckpt, cfg, "old.pt", "this run")  # no CheckpointError
    assert matching_components(ckpt, "pipeline", cfg) == (["depth_net", "depth_net.center_head", "depth_net.offset_head", "completion"], {})


@pytest.mark.skipif(not SHIPPED.is_file(), reason="the shipped weights are not in this checkout")
def test_the_shipped_weights_written_before_the_registry_still_load():
    raw = torch.load(SHIPPED, map_location="cpu", weights_only=True)
    assert "encoder" not in raw["config"]["model"]["depth"]  # written before the field existed
    model, ckpt = load_model(SHIPPED)
    assert model.config.depth.encoder == "vgg" and type(model.depth_net.encoder) is VGGEncoder
