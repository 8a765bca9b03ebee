"""The completion cache holds exactly what the uncached completion step computes, resumes, and trains."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pc_from_image.config import get_preset
from pc_from_image.data.dataset import SynthDataset
from pc_from_image.encoding.bps import bps_encode
from pc_from_image.geometry.projection import backproject_object
from pc_from_image.losses.grid_targets import grid_targets
from pc_from_image.models.build import load_model
from pc_from_image.training import completion_cache as cc
from pc_from_image.training.config import TrainConfig, apply_overrides
from pc_from_image.training.loop import train
from pc_from_image.training.samples import TrainingSamples


def _spec(data, per_object=0, points=64, depth_from=""):
    return cc.CacheSpec(data=str(data), split="train", grid_k=16, views_per_object=per_object, target_points=512,
                        points=points, max_encoded_points=0, input_size=32, depth_from=depth_from)


@pytest.fixture(scope="module")
def model_cfg(tiny_overrides):
    return apply_overrides(get_preset("cpu"), tiny_overrides)


def test_picked_views_are_evenly_spaced_per_object():
    assert cc.picked_views(2, 12, 3).tolist() == [0, 6, 11, 12, 18, 23]
    assert cc.picked_views(2, 3, 0).tolist() == [0, 1, 2, 3, 4, 5]
    with pytest.raises(ValueError, match="views_per_object"):
        cc.picked_views(2, 3, 4)


def test_cache_equals_the_uncached_encoding_and_targets(tiny_data, model_cfg, tmp_path):
    folder = cc.build_split(_spec(tiny_data), tmp_path / "train", model_cfg)
    cached = cc.CachedCompletionSamples(folder, rule="surface")
    samples = TrainingSamples(SynthDataset(tiny_data, "train", preload=False, n_points=512), model_cfg)
    assert len(cached) == len(samples) == 6
    for i in range(len(cached)):
        item, got = samples[i], cached[i]
        partial, valid = backproject_object(item["gt_depth_rel"][None, 0], item["mask"][None, 0], item["K"][None], item["gt_center"][None])
        enc = bps_encode(partial, 16, valid)[0]
        delta, conf = grid_targets(item["gt_points"][None], 16, rule="surface")
        # float16 storage: relative error <= 2^-11 of values below 2 in magnitude
        assert torch.allclose(got["encoding"], enc, atol=1e-3, rtol=0)
        assert torch.allclose(got["grid_delta"], delta[0], atol=1e-3, rtol=0)
        assert torch.allclose(got["gt_points"], item["gt_points"][:64], atol=1e-3, rtol=0)
        # cells whose |delta|_inf sits within float16 rounding of the half cell may flip
        margin = (delta[0].abs().amax(-1) - 1.0 / 16).abs() > 1e-3
        assert torch.equal(got["grid_confidence"][margin], conf[0][margin])
        assert int(got["category"]) == int(item["category"])


def test_cache_resumes_and_refuses_another_spec(tiny_data, model_cfg, tmp_path):
    whole = cc.build_split(_spec(tiny_data), tmp_path / "whole", model_cfg)
    calls = []

    class Stop(Exception):
        pass

    def stop_after_first_chunk(done, total):
        calls.append(done)
        raise Stop

    with pytest.raises(Stop):
        cc.build_split(_spec(tiny_data), tmp_path / "part", model_cfg, progress=stop_after_first_chunk, chunk=4)
    meta = json.loads((tmp_path / "part" / cc.META).read_text())
    assert (meta["done"], meta["views"]) == (4, 6) and not cc.is_complete(tmp_path / "part", _spec(tiny_data))
    with pytest.raises(ValueError, match="unfinished"):
        cc.CachedCompletionSamples(tmp_path / "part")
    cc.build_split(_spec(tiny_data), tmp_path / "part", model_cfg, chunk=4)
    assert cc.is_complete(tmp_path / "part", _spec(tiny_data))
    for name in ("encoding", "delta", "points"):
        assert np.array_equal(np.load(whole / f"{name}.npy"), np.load(tmp_path / "part" / f"{name}.npy"))
    with pytest.raises(ValueError, match="holds a completion cache"):
        cc.build_split(_spec(tiny_data, points=32), tmp_path / "part", model_cfg)


def test_predicted_depth_cache_holds_the_pipelines_own_partial_clouds(tiny_data, tiny_overrides, model_cfg, tmp_path):
    # A briefly trained depth network, so the prediction is neither the ground truth nor a constant.
    run = TrainConfig(stage="depth", data=str(tiny_data), out=str(tmp_path / "depth"), overrides=tiny_overrides, steps=2,
                      batch_size=2, lr=1e-3, eval_every=0, progress=False, gt_points=64)
    train(run.validate())
    ckpt = str(tmp_path / "depth" / "last.pt")
    folder = cc.build_split(_spec(tiny_data, depth_from=ckpt), tmp_path / "pred", model_cfg)
    gt_folder = cc.build_split(_spec(tiny_data), tmp_path / "gt", model_cfg)
    cached, gt_cached = cc.CachedCompletionSamples(folder), cc.CachedCompletionSamples(gt_folder)
    model, _ = load_model(ckpt)
    samples = TrainingSamples(SynthDataset(tiny_data, "train", preload=False, n_points=512), model_cfg)
    for i in range(len(cached)):
        item = samples[i]
        with torch.no_grad():
            out = model(item["image"][None], item["mask"][None].float(), item["K"][None])
        assert torch.allclose(cached[i]["encoding"], out["encoding"][0], atol=1e-3, rtol=0)
        assert not torch.allclose(cached[i]["encoding"], gt_cached[i]["encoding"], atol=1e-2, rtol=0)
        # the targets do not depend on where the partial cloud came from
        assert torch.equal(cached[i]["grid_delta"], gt_cached[i]["grid_delta"])
    with pytest.raises(ValueError, match="holds a completion cache"):
        cc.build_split(_spec(tiny_data), folder, model_cfg)
    with pytest.raises(ValueError, match="give completion_cache too"):
        TrainConfig(stage="completion", data="d", out="o", cache_depth_from=ckpt).validate()


def test_a_cache_written_before_depth_from_existed_still_matches(tiny_data, model_cfg, tmp_path):
    folder = cc.build_split(_spec(tiny_data), tmp_path / "old", model_cfg)
    meta = json.loads((folder / cc.META).read_text())
    del meta["spec"]["depth_from"]
    (folder / cc.META).write_text(json.dumps(meta))
    assert cc.is_complete(folder, _spec(tiny_data))
    assert not cc.is_complete(folder, _spec(tiny_data, depth_from="some.pt"))


def test_completion_stage_trains_from_the_cache(tiny_data, tiny_overrides, tmp_path):
    cfg = TrainConfig(stage="completion", data=str(tiny_data), out=str(tmp_path / "run"), overrides=tiny_overrides, steps=3,
                      batch_size=2, lr=1e-3, eval_every=0, progress=False, gt_points=64, completion_cache=str(tmp_path / "cache"),
                      loss_weights={"confidence_target": "surface", "confidence_pos_weight": 10.0, "delta_far_weight": 0.1})
    result = train(cfg.validate())
    assert result.step == 3
    for split, views in (("train", 6), ("val", 1)):  # val caches one view per object
        meta = json.loads((tmp_path / "cache" / split / cc.META).read_text())
        assert meta["done"] == meta["views"] == views and meta["spec"]["points"] == 64
    records = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    end = [r for r in records if r.get("event") == "end"]
    assert end and "chamfer" in json.dumps(end[-1])
    with pytest.raises(ValueError, match="completion_cache is for stage completion"):
        TrainConfig(stage="joint", data="d", out="o", completion_cache="c").validate()


def test_zero_steps_combine_two_stages_into_one_checkpoint_unchanged(tiny_data, tiny_overrides, tmp_path):
    """--steps 0 saves the network --init-from built, without an update (BatchNorm statistics included)."""
    from pc_from_image.training.checkpoint import load_checkpoint

    common = dict(data=str(tiny_data), overrides=tiny_overrides, batch_size=2, lr=1e-3, eval_every=0, progress=False, gt_points=64)
    train(TrainConfig(stage="depth", out=str(tmp_path / "d"), steps=2, **common))
    train(TrainConfig(stage="completion", out=str(tmp_path / "c"), steps=2, **common))
    both = train(TrainConfig(stage="joint", out=str(tmp_path / "j"), steps=0,
                             init_from=[str(tmp_path / "d" / "last.pt"), str(tmp_path / "c" / "last.pt")], **common))
    assert both.step == 0
    joint = load_checkpoint(tmp_path / "j" / "last.pt")["model"]
    for part in ("d", "c"):
        src = load_checkpoint(tmp_path / part / "last.pt")["model"]
        prefix = "depth_net." if part == "d" else "completion."
        keys = [k for k in src if k.startswith(prefix)]
        assert keys and all(torch.equal(joint[k], src[k]) for k in keys)
