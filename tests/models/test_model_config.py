import json

import pytest

from pc_from_image.config import (
    PRESETS,
    CompletionConfig,
    DepthNetConfig,
    ModelConfig,
    get_preset,
    scaled,
)


def test_presets_match_design_table():
    paper, cpu = get_preset("paper"), get_preset("cpu")
    assert (paper.depth.input_size, paper.depth.width, paper.completion.grid_k, paper.completion.width) == (224, 1.0, 32, 1.0)
    assert (cpu.depth.input_size, cpu.depth.width, cpu.completion.grid_k, cpu.completion.width) == (128, 0.5, 32, 0.5)
    for cfg in (paper, cpu):
        c = cfg.completion
        assert (c.num_keypoints, c.patch_u, c.num_points) == (256, 2, 1024)
        assert c.conv_channels == (32, 64, 128, 256) and c.fc_sizes == (1024, 2048)
        assert cfg.depth.decoder_channels == (256, 128, 64, 64, 64)
        assert cfg.depth.head_channels + (1,) == (64, 64, 64, 1)
        assert cfg.depth.pretrained is None


def test_get_preset_returns_independent_copies_and_rejects_unknown():
    a = get_preset("cpu")
    a.depth.width = 0.25
    assert get_preset("cpu").depth.width == 0.5 and PRESETS["cpu"].depth.width == 0.5
    with pytest.raises(ValueError, match="unknown model preset 'nope'.*cpu.*paper"):
        get_preset("nope")


@pytest.mark.parametrize("name", ["paper", "cpu"])
def test_dict_round_trip_through_json(name):
    cfg = get_preset(name)
    d = json.loads(json.dumps(cfg.to_dict()))
    assert d["preprocessing"] == {
        "input_size": cfg.depth.input_size,
        "mean": list(cfg.depth.mean),
        "std": list(cfg.depth.std),
        "mask_channel": cfg.depth.mask_channel,
    }
    back = ModelConfig.from_dict(d)
    assert back == cfg
    assert isinstance(back.depth.mean, tuple) and isinstance(back.completion.fc_sizes, tuple)


def test_from_dict_rejects_unknown_keys_and_inconsistent_preprocessing():
    d = get_preset("cpu").to_dict()
    d["completion"]["grid_size"] = 32
    with pytest.raises(ValueError, match=r"unknown model.completion config keys \['grid_size'\]"):
        ModelConfig.from_dict(d)
    d = get_preset("cpu").to_dict()
    d["preprocessing"]["input_size"] = 224
    with pytest.raises(ValueError, match="preprocessing"):
        ModelConfig.from_dict(d)


def test_validation_messages():
    with pytest.raises(ValueError, match="num_points must equal num_keypoints \\* patch_u\\^2"):
        CompletionConfig(num_keypoints=256, patch_u=2, num_points=1000).validate()
    with pytest.raises(ValueError, match="grid_k must be a positive multiple of 16"):
        CompletionConfig(grid_k=24).validate()
    with pytest.raises(ValueError, match="divisible by the bottleneck"):
        CompletionConfig(grid_k=32, fc_sizes=(1024, 2047)).validate()
    with pytest.raises(ValueError, match="input_size must be a positive multiple of 32"):
        DepthNetConfig(input_size=100).validate()
    with pytest.raises(ValueError, match="norm must be one of"):
        DepthNetConfig(norm="layer").validate()
    with pytest.raises(ValueError, match="completion_kind"):
        ModelConfig(completion_kind="voxels").validate()


def test_scaled_rounds_and_floors_at_one():
    assert scaled(64, 0.5) == 32 and scaled(64, 0.125) == 8 and scaled(3, 0.1) == 1 and scaled(256, 0.3) == 77
