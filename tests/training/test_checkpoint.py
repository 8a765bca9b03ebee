"""Checkpoint files: weights_only loading, clear errors, RNG round trip, component matching."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from pc_from_image.training.checkpoint import (
    CheckpointError,
    build_model,
    check_model_config,
    config_differences,
    load_checkpoint,
    load_components,
    load_model,
    matching_components,
    save_checkpoint,
)
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.loop import train
from pc_from_image.training.rng import capture_rng, restore_rng
from pc_from_image.training.stages import model_config_for


@pytest.fixture(scope="module")
def depth_run(tiny_data, tiny_overrides, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "depth"
    cfg = TrainConfig(stage="depth", data=str(tiny_data), out=str(out), overrides=tiny_overrides, steps=2, batch_size=2, progress=False)
    train(cfg)
    return out


def test_checkpoint_is_plain_data(depth_run):
    raw = torch.load(depth_run / "last.pt", map_location="cpu", weights_only=True)
    assert raw["format"] == "pcfi-checkpoint" and raw["format_version"] == 1
    assert raw["step"] == 2 and raw["stage"] == "depth" and raw["model_kind"] == "pipeline"
    assert raw["preprocessing"] == {"input_size": 32, "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225], "mask_channel": True}
    assert raw["config"]["train"]["overrides"]["depth.input_size"] == 32
    assert set(raw["optimizer"]) == {"state", "param_groups"} and raw["optimizer"]["state"]
    assert set(raw["rng"]) == {"torch", "numpy", "python", "cuda"}
    assert raw["metrics"]["val"] is not None and set(raw["metrics"]["train"]) == {"total", "depth", "center"}
    assert (depth_run / "best.pt").is_file()
    assert not [p for p in depth_run.iterdir() if ".tmp" in p.name]  # atomic writes leave no temp files


def test_load_model_rebuilds_the_same_network(depth_run, tiny_data):
    model, ckpt = load_model(depth_run / "last.pt")
    assert not model.training
    for name, value in model.state_dict().items():
        assert torch.equal(value, ckpt["model"][name]), name
    x = torch.rand(1, 3, 32, 32)
    mask = torch.zeros(1, 1, 32, 32, dtype=torch.bool)
    mask[..., 8:24, 8:24] = True
    depth, code = model.depth_net(x, mask)
    again, _ = load_model(depth_run / "last.pt")
    d2, c2 = again.depth_net(x, mask)
    assert torch.equal(depth, d2) and torch.equal(code, c2)


def test_truncated_and_foreign_files_give_a_clear_error(depth_run, tmp_path):
    data = (depth_run / "last.pt").read_bytes()
    bad = tmp_path / "cut.pt"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match=r"cut\.pt: not a readable checkpoint \(truncated or corrupt"):
        load_checkpoint(bad)
    with pytest.raises(CheckpointError, match=r"nope\.pt: no such checkpoint file"):
        load_checkpoint(tmp_path / "nope.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match=r"other\.pt: not a pcfi-checkpoint file"):
        load_checkpoint(tmp_path / "other.pt")
    # Code inside a pickle is refused by weights_only: the error names the file.
    torch.save({"format": "pcfi-checkpoint", "x": random.Random(0)}, tmp_path / "code.pt")
    with pytest.raises(CheckpointError, match=r"code\.pt: not a readable checkpoint"):
        load_checkpoint(tmp_path / "code.pt")


def test_checkpoint_of_another_preset_gives_a_clear_error(depth_run, tiny_data, tmp_path):
    ckpt = load_checkpoint(depth_run / "last.pt")
    paper = model_config_for(TrainConfig(stage="depth", data="d", out="o", preset="paper"))
    with pytest.raises(CheckpointError, match=r"last\.pt: checkpoint \(preset 'cpu'\) was made for another model config than preset paper: differs in .*completion\.grid_k \(16 vs 32\)"):
        check_model_config(ckpt, paper, depth_run / "last.pt", "preset paper")
    # init_from a checkpoint no part of which fits: the run refuses, naming the file.
    cfg = TrainConfig(stage="completion", data=str(tiny_data), out=str(tmp_path / "c"), preset="paper", init_from=str(depth_run / "last.pt"), steps=1, progress=False)
    with pytest.raises(CheckpointError, match=r"last\.pt: no sub-network of this checkpoint"):
        train(cfg)
    # Weights that do not fit the stored config (a damaged or hand-edited file).
    ckpt["model"]["depth_net.head.0.0.weight"] = torch.zeros(1)
    save_checkpoint(tmp_path / "edited.pt", {k: v for k, v in ckpt.items() if k not in ("format", "format_version", "package_version")})
    with pytest.raises(CheckpointError, match=r"edited\.pt: weights do not fit the network"):
        load_model(tmp_path / "edited.pt")


def test_matching_components(depth_run, tiny_overrides):
    ckpt = load_checkpoint(depth_run / "last.pt")
    same = model_config_for(TrainConfig(data="d", out="o", overrides=tiny_overrides))
    assert matching_components(ckpt, "pipeline", same) == (["depth_net", "depth_net.center_head", "depth_net.offset_head", "completion"], {})
    pcn = model_config_for(TrainConfig(stage="pcn", data="d", out="o", overrides=tiny_overrides))
    ok, bad = matching_components(ckpt, "pipeline", pcn)
    assert ok == ["depth_net", "depth_net.center_head", "depth_net.offset_head"] and bad["completion"] == ["completion_kind ('grid' vs 'pcn')"]
    ok, bad = matching_components(ckpt, "psgn", same)
    assert ok == [] and "model kind" in bad[""][0]
    # how key points are picked shapes no weight: it may differ; a weight-shaping field may not
    spread = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "completion.keypoint_pool": 2.0}))
    assert matching_components(ckpt, "pipeline", spread) == (["depth_net", "depth_net.center_head", "depth_net.offset_head", "completion"], {})
    wider = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "completion.width": 0.125}))
    assert matching_components(ckpt, "pipeline", wider)[0] == ["depth_net", "depth_net.center_head", "depth_net.offset_head"]
    # a new centre head: the rest of the depth network still fits, the head does not
    grid = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "depth.center_pool": "grid"}))
    ok, bad = matching_components(ckpt, "pipeline", grid)
    assert ok == ["depth_net", "depth_net.offset_head", "completion"] and bad == {"depth_net.center_head": ["depth.center_pool ('mean' vs 'grid')"]}
    # a new offset head: everything else fits, the centre head included
    offset = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "depth.offset_head": True}))
    ok, bad = matching_components(ckpt, "pipeline", offset)
    assert ok == ["depth_net", "depth_net.center_head", "completion"] and bad == {"depth_net.offset_head": ["depth.offset_head (False vs True)"]}
    # a change in what the head reads from (the encoder) is a misfit of both
    narrow = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "depth.width": 0.125}))
    assert matching_components(ckpt, "pipeline", narrow)[0] == ["completion"]


def test_load_components_leaves_a_nested_misfit_alone(depth_run, tiny_overrides):
    # depth_net without its centre head: every other depth weight is the checkpoint's, the head keeps
    # the new network's own (differently shaped: a wider hidden layer) initial weights.
    ckpt = load_checkpoint(depth_run / "last.pt")
    wide_head = model_config_for(TrainConfig(data="d", out="o", overrides={**tiny_overrides, "depth.center_hidden": 16}))
    assert matching_components(ckpt, "pipeline", wide_head)[0] == ["depth_net", "depth_net.offset_head", "completion"]
    model = build_model("pipeline", wide_head)
    head_before = {k: v.clone() for k, v in model.state_dict().items() if k.startswith("depth_net.center_head.")}
    load_components(model, ckpt, ["depth_net", "completion"], depth_run / "last.pt")
    state = model.state_dict()
    for key, value in ckpt["model"].items():
        if key.startswith("depth_net.center_head."):
            assert torch.equal(state[key], head_before[key])
        else:
            assert torch.equal(state[key], value), key
    assert state["depth_net.center_head.0.weight"].shape != ckpt["model"]["depth_net.center_head.0.weight"].shape
    with pytest.raises(CheckpointError, match="wrong shape"):
        load_components(model, ckpt, ["depth_net.center_head"], depth_run / "last.pt")


def test_config_differences():
    a = {"x": 1, "s": {"k": [1, 2], "w": 0.5}, "only_a": 1}
    b = {"x": 1, "s": {"k": (1, 3), "w": 0.5}}
    assert config_differences(a, b) == ["only_a (1 vs '<missing>')", "s.k ([1, 2] vs [1, 3])"]
    assert config_differences(a, a) == []


def test_rng_round_trip_survives_weights_only(tmp_path):
    torch.manual_seed(3)
    np.random.seed(3)
    random.seed(3)
    state = capture_rng()
    expect = (torch.rand(3), np.random.rand(3), random.random())
    torch.save({"rng": state}, tmp_path / "r.pt")
    loaded = torch.load(tmp_path / "r.pt", weights_only=True)["rng"]
    torch.rand(5), np.random.rand(5), random.random()
    restore_rng(loaded)
    got = (torch.rand(3), np.random.rand(3), random.random())
    assert torch.equal(expect[0], got[0]) and np.array_equal(expect[1], got[1]) and expect[2] == got[2]


def test_build_model_kinds(tiny_overrides):
    cfg = model_config_for(TrainConfig(data="d", out="o", overrides=tiny_overrides))
    assert type(build_model("pipeline", cfg)).__name__ == "DepthIntermediationNet"
    assert type(build_model("psgn", cfg)).__name__ == "PSGN"
    with pytest.raises(ValueError, match="model kind must be one of"):
        build_model("gan", cfg)
