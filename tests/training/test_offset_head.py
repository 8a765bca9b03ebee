"""A depth run that switches the offset head on, started from a network without one."""

from __future__ import annotations

import json

import torch

from pc_from_image.training.checkpoint import load_checkpoint
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.loop import train


def test_a_new_offset_head_starts_at_zero_and_everything_else_is_loaded(tiny_data, tiny_overrides, tmp_path):
    depth = tmp_path / "depth"
    train(TrainConfig(stage="depth", data=str(tiny_data), out=str(depth), overrides=tiny_overrides, steps=2, batch_size=2, progress=False))
    overrides = {**tiny_overrides, "depth.offset_head": True, "depth.offset_hidden": 8}
    start = tmp_path / "start"
    train(TrainConfig(stage="depth", data=str(tiny_data), out=str(start), overrides=overrides, init_from=str(depth / "last.pt"),
                      steps=0, batch_size=2, progress=False))
    first = json.loads((start / "log.jsonl").read_text().splitlines()[0])
    assert first["init_from"]["loaded"] == ["depth_net", "depth_net.center_head", "completion"]
    assert first["init_from"]["fresh"] == ["depth_net.offset_head"]
    before, after = load_checkpoint(depth / "last.pt"), load_checkpoint(start / "last.pt")
    # the same function at step 0: the val score of the source network, to float rounding
    assert abs(after["metrics"]["val"]["total"] - before["metrics"]["val"]["total"]) < 1e-6
    assert torch.equal(after["model"]["depth_net.offset_head.2.weight"], torch.zeros_like(after["model"]["depth_net.offset_head.2.weight"]))
    # and a run without the head reports no offset head at all
    plain = tmp_path / "plain"
    train(TrainConfig(stage="depth", data=str(tiny_data), out=str(plain), overrides=tiny_overrides, init_from=str(depth / "last.pt"),
                      steps=0, batch_size=2, progress=False))
    report = json.loads((plain / "log.jsonl").read_text().splitlines()[0])["init_from"]
    assert report["loaded"] == ["depth_net", "depth_net.center_head", "completion"] and report["fresh"] == []
