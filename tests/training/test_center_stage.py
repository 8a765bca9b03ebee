"""The centre stage: a new centre head fitted on a trained, frozen depth network."""

from __future__ import annotations

import json

import torch

from pc_from_image.training.checkpoint import load_checkpoint
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.loop import train


def test_center_stage_trains_a_new_grid_head_and_nothing_else(tiny_data, tiny_overrides, tmp_path):
    depth = tmp_path / "depth"
    train(TrainConfig(stage="depth", data=str(tiny_data), out=str(depth), overrides=tiny_overrides, steps=2, batch_size=2, progress=False))
    out = tmp_path / "center"
    overrides = {**tiny_overrides, "depth.center_pool": "grid"}
    cfg = TrainConfig(
        stage="center", data=str(tiny_data), out=str(out), overrides=overrides, init_from=str(depth / "last.pt"),
        steps=3, batch_size=2, lr=1e-2, progress=False,
    )
    train(cfg)
    start = json.loads((out / "log.jsonl").read_text().splitlines()[0])
    assert start["init_from"]["loaded"] == ["depth_net", "completion"] and start["init_from"]["fresh"] == ["depth_net.center_head"]
    before, after = load_checkpoint(depth / "last.pt")["model"], load_checkpoint(out / "last.pt")
    assert after["config"]["model"]["depth"]["center_pool"] == "grid"
    head = [k for k in after["model"] if k.startswith("depth_net.center_head.")]
    assert head and start["trained_parameters"] == sum(after["model"][k].numel() for k in head if not k.endswith("num_batches_tracked"))
    for key, value in before.items():
        if key.startswith("depth_net.center_head."):
            assert not torch.equal(after["model"][key], value)  # a fresh head, trained
        else:
            assert torch.equal(after["model"][key], value), f"{key} changed: the centre stage must leave all but the head alone"
    assert set(after["metrics"]["val"]) == {"total", "center"}
