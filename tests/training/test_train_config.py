"""TrainConfig, overrides, stage tables, schedule, data order and the sample preparation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from pc_from_image.config import get_preset
from pc_from_image.training.config import STAGES, TrainConfig, apply_overrides, parse_assignments


def _cfg(**kw) -> TrainConfig:
    return TrainConfig(data="d", out="o", **kw)


def test_round_trip_and_plain_values():
    cfg = _cfg(stage="depth", overrides={"depth.width": 0.25}, categories=("chair",), loss_weights={"depth": 2.0}).validate()
    d = cfg.to_dict()
    assert d["categories"] == ["chair"] and d["overrides"] == {"depth.width": 0.25}
    assert TrainConfig.from_dict(d) == cfg
    with pytest.raises(ValueError, match="unknown train config keys"):
        TrainConfig.from_dict({**d, "bogus": 1})


def test_every_field_has_a_one_line_doc_and_a_cli_option():
    import inspect

    from pc_from_image.cli.train import train
    from pc_from_image.training import config as module

    # the shared fields are declared once, in RunConfig (training/run_config.py); TrainConfig adds its own
    source = inspect.getsource(module.TrainConfig) + inspect.getsource(module.RunConfig)
    options = set(inspect.signature(train).parameters)
    renamed = {"overrides": "overrides", "loss_weights": "weights"}
    for f in dataclasses.fields(TrainConfig):
        line = next(row for row in source.splitlines() if row.strip().startswith(f"{f.name}:"))
        assert "#" in line, f"{f.name} has no field doc"
        assert renamed.get(f.name, f.name) in options, f"{f.name} has no CLI option"


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("stage", "fit", "stage must be one of"),
        ("steps", -1, "steps must be >= 0"),
        ("lr", 0.0, "lr must be > 0"),
        ("device", "tpu", "device must be one of"),
        ("preload", "ram", "preload must be one of"),
        ("loss_weights", {"chamfr": 1.0}, "unknown terms"),
        ("loss_weights", {"chamfer": -1.0}, "must be a number >= 0"),
        ("checkpoint_every_s", 0.0, "checkpoint_every_s must be > 0"),
    ],
)
def test_validate_names_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        _cfg(**{field: value}).validate()
    with pytest.raises(ValueError, match="data"):
        TrainConfig(out="o").validate()


def test_parse_assignments():
    got = parse_assignments(["depth.width=0.25", "completion_kind=pcn", "a=[1, 2]", "b=true"], "--set")
    assert got == {"depth.width": 0.25, "completion_kind": "pcn", "a": [1, 2], "b": True}
    with pytest.raises(ValueError, match="--set: expected KEY=VALUE"):
        parse_assignments(["depth.width"], "--set")


def test_apply_overrides_coerces_and_rejects():
    base = get_preset("cpu")
    cfg = apply_overrides(base, {"depth.width": 1, "completion.folding_hidden": [8, 8], "completion_kind": "pcn"})
    assert cfg.depth.width == 1.0 and isinstance(cfg.depth.width, float)
    assert cfg.completion.folding_hidden == (8, 8)
    assert cfg.completion_kind == "pcn"
    assert base.depth.width == 0.5 and base.completion_kind == "grid"  # the input is not modified
    with pytest.raises(ValueError, match="depth has no field 'widht'"):
        apply_overrides(base, {"depth.widht": 1})
    with pytest.raises(ValueError, match="must be true or false"):
        apply_overrides(base, {"depth.mask_channel": 1})
    with pytest.raises(ValueError, match="names a section"):
        apply_overrides(base, {"depth": 1})
    with pytest.raises(ValueError, match="multiple of 32"):  # the model config's own validation runs
        apply_overrides(base, {"depth.input_size": 100})


def test_stage_weights_and_trainable_parts(tiny_overrides):
    from pc_from_image.training.checkpoint import build_model
    from pc_from_image.training.stages import model_config_for, set_trainable, stage_weights

    terms = ("depth", "center", "chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection")
    expect = {
        "depth": {"depth", "center"},
        "completion": {"chamfer", "keypoint_chamfer", "delta", "confidence"},
        "joint": set(terms),
        "psgn": {"chamfer"},
        "pcn": {"chamfer", "keypoint_chamfer"},
        "center": {"center"},
    }
    trained = {"depth": "depth_net.", "completion": "completion.", "pcn": "completion.", "joint": "", "psgn": "", "center": "depth_net.center_head."}
    for stage in STAGES:
        cfg = _cfg(stage=stage, overrides=tiny_overrides)
        model_cfg = model_config_for(cfg)
        w = stage_weights(stage, model_cfg, {})
        assert {t for t in terms if getattr(w, t)} == expect[stage], stage
        model = build_model("psgn" if stage == "psgn" else "pipeline", model_cfg)
        params = set_trainable(model, stage)
        names = {n for n, p in model.named_parameters() if p.requires_grad}
        assert names == {n for n, _ in model.named_parameters() if n.startswith(trained[stage])}, stage
        assert sum(p.numel() for p in params) == sum(p.numel() for n, p in model.named_parameters() if n in names)
    assert model_config_for(_cfg(stage="pcn", overrides=tiny_overrides)).completion_kind == "pcn"
    joint_pcn = model_config_for(_cfg(stage="joint", overrides={**tiny_overrides, "completion_kind": "pcn"}))
    assert stage_weights("joint", joint_pcn, {}).delta == 0 and stage_weights("joint", joint_pcn, {}).confidence == 0
    assert stage_weights("joint", joint_pcn, {"projection": 0.5}).projection == 0.5
    with pytest.raises(ValueError, match="depth network only"):
        stage_weights("depth", joint_pcn, {"chamfer": 1.0})
    with pytest.raises(ValueError, match="has no grid"):
        stage_weights("pcn", joint_pcn, {"delta": 1.0})


def test_learning_rate_schedule():
    from pc_from_image.training.loop import learning_rate

    cfg = _cfg(lr=1e-3, steps=100, warmup_steps=10, lr_schedule="cosine")
    lrs = [learning_rate(cfg, s) for s in range(100)]
    for s in range(100):  # naive reference
        ref = 1e-3 * min(1.0, (s + 1) / 10) * 0.5 * (1 + math.cos(math.pi * s / 100))
        assert lrs[s] == pytest.approx(ref, rel=1e-12)
    assert learning_rate(_cfg(lr=2e-4), 57) == 2e-4


def test_epoch_batches_cover_each_item_once_and_skip_exactly():
    from torch.utils.data import DistributedSampler

    from pc_from_image.training.loop import epoch_batches

    data = list(range(23))
    shards = [DistributedSampler(data, num_replicas=2, rank=r, shuffle=True, seed=5, drop_last=True) for r in (0, 1)]
    for epoch in (0, 1):
        full = [epoch_batches(s, epoch, 3) for s in shards]
        seen = [i for batches in full for b in batches for i in b]
        assert len(seen) == len(set(seen)) == 2 * (11 // 3) * 3  # disjoint shards, full batches only
        assert epoch_batches(shards[0], epoch, 3, skip=2) == full[0][2:]
    assert epoch_batches(shards[0], 0, 3) != epoch_batches(shards[0], 1, 3)  # reshuffled per epoch


def test_relative_depth_and_evenly_spaced():
    from pc_from_image.training.loop import evenly_spaced
    from pc_from_image.training.samples import relative_depth

    depth = torch.tensor([[[3.0, 0.0], [2.5, float("inf")]]])
    mask = torch.tensor([[[True, False], [True, False]]])
    assert torch.equal(relative_depth(depth, mask, 2.75), torch.tensor([[[0.25, 0.0], [-0.25, 0.0]]]))
    assert evenly_spaced(10, 0) == list(range(10)) and evenly_spaced(10, 3) == [0, 4, 9] and evenly_spaced(2, 5) == [0, 1]


def test_resize_view_carries_K_and_centre_exactly():
    from pc_from_image.geometry.projection import backproject, center_from_camera_point
    from pc_from_image.training.samples import resize_view

    rng = np.random.default_rng(0)
    s = 16
    K = np.array([20.0, 21.0, 7.3, 8.6])
    c_cam = np.array([0.2, -0.1, 3.0])
    center = center_from_camera_point(torch.tensor(c_cam)[None], torch.tensor(K)[None])[0].numpy()
    image = rng.uniform(size=(s, s, 3))
    mask = rng.uniform(size=(s, s)) > 0.3
    depth = np.where(mask, rng.uniform(2.0, 4.0, size=(s, s)), 0.0).astype(np.float32)
    img, msk, dep, k2, c2 = resize_view(image, mask, depth, K, center, 8)
    assert img.shape == (8, 8, 3) and msk.shape == dep.shape == (8, 8)
    np.testing.assert_allclose(k2, K / 2, rtol=0, atol=1e-12)
    # The same camera-frame centre projected with the new K: the centre moved with the image.
    ref = center_from_camera_point(torch.tensor(c_cam)[None], torch.tensor(k2)[None])[0].numpy()
    np.testing.assert_allclose(c2, ref, atol=1e-9)
    # Exact nearest neighbour: output pixel (u, v) samples input pixel (2u + 1, 2v + 1), mask and depth alike.
    np.testing.assert_array_equal(msk, mask[1::2, 1::2])
    np.testing.assert_array_equal(dep, depth[1::2, 1::2])
    np.testing.assert_allclose(img, image.reshape(8, 2, 8, 2, 3).mean(axis=(1, 3)), atol=1e-6)  # "area"
    # Resized points are the input's points, moved by the known nearest-neighbour offset: the output
    # pixel centre (u + 0.5) * 2 = 2u + 1 sits half an input pixel before the sampled centre 2u + 1.5.
    p_old, _ = backproject(torch.tensor(depth, dtype=torch.float64)[None], torch.tensor(mask)[None], torch.tensor(K)[None])
    p_new, _ = backproject(torch.tensor(dep, dtype=torch.float64)[None], torch.tensor(msk)[None], torch.tensor(k2)[None])
    old = p_old[0].reshape(s, s, 3)[1::2, 1::2][torch.tensor(msk)]
    new = p_new[0].reshape(8, 8, 3)[torch.tensor(msk)]
    offset = (old - new)[:, :2] / old[:, 2:]
    torch.testing.assert_close(offset, torch.tensor([0.5 / K[0], 0.5 / K[1]]).expand_as(offset), rtol=0, atol=1e-9)
    assert torch.equal(old[:, 2], new[:, 2])


def test_training_samples_items(tiny_data, tiny_overrides):
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.geometry.projection import backproject_object
    from pc_from_image.training.samples import TrainingSamples
    from pc_from_image.training.stages import model_config_for

    model_cfg = model_config_for(_cfg(overrides=tiny_overrides))
    views = SynthDataset(tiny_data, "train", n_points=512)
    samples = TrainingSamples(views, model_cfg, with_silhouette_dt=True)
    item, raw = samples[3], views[3]
    mean = torch.tensor(model_cfg.depth.mean).reshape(3, 1, 1)
    std = torch.tensor(model_cfg.depth.std).reshape(3, 1, 1)
    torch.testing.assert_close(item["image"] * std + mean, raw["image"], rtol=0, atol=1e-6)
    assert torch.equal(item["gt_center"], raw["center_uvz"]) and torch.equal(item["mask"], raw["mask"])
    # GT relative depth back-projected with the GT centre lands on the box's surface: in the canonical
    # frame (X = R^T p) an axis-aligned box with half extents h, i.e. max_i |X_i| / h_i = 1.
    pts, valid = backproject_object(item["gt_depth_rel"], item["mask"], item["K"][None], item["gt_center"][None])
    R = raw["R"].double()
    canon = pts[0][valid[0]].double() @ R
    half = (item["gt_points"].double() @ R).abs().amax(dim=0)
    ratio = (canon.abs() / half).amax(dim=1)
    assert valid[0].sum() > 50
    torch.testing.assert_close(ratio, torch.ones_like(ratio), rtol=0, atol=2e-4)
    dt = item["silhouette_dt"]
    assert dt.shape == (32, 32) and bool((dt[item["mask"][0]] == 0).all()) and bool((dt[~item["mask"][0]] >= 1).all())


def test_precomputed_grid_targets_give_the_joint_loss(tiny_data, tiny_overrides):
    from torch.utils.data import default_collate

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.losses.joint import joint_loss
    from pc_from_image.training.checkpoint import build_model
    from pc_from_image.training.samples import TrainingSamples
    from pc_from_image.training.stages import StageForward, model_config_for, stage_loss, stage_weights

    model_cfg = model_config_for(_cfg(overrides=tiny_overrides))
    views = SynthDataset(tiny_data, "train", n_points=256)
    plain = TrainingSamples(views, model_cfg, with_silhouette_dt=True)
    with_targets = TrainingSamples(views, model_cfg, with_silhouette_dt=True, grid_targets_k=16)
    batch = default_collate([with_targets[i] for i in (0, 3)])
    assert batch["grid_delta"].shape == (2, 16**3, 3) and batch["grid_confidence"].shape == (2, 16**3)
    assert set(batch) - set(default_collate([plain[0]])) == {"grid_delta", "grid_confidence"}
    torch.manual_seed(0)
    model = build_model("pipeline", model_cfg).eval()
    for stage in ("completion", "joint"):
        weights = stage_weights(stage, model_cfg, {"delta": 0.5, "confidence": 2.0})
        with torch.no_grad():
            outputs = StageForward(model, stage)(batch)
        ref_total, ref_parts = joint_loss(outputs, {k: v for k, v in batch.items() if not k.startswith("grid_")}, weights)
        total, parts = stage_loss(outputs, batch, weights)
        assert set(parts) == set(ref_parts)
        for name in parts:
            torch.testing.assert_close(parts[name], ref_parts[name], rtol=1e-6, atol=1e-7)
        torch.testing.assert_close(total, ref_total, rtol=1e-6, atol=1e-6)


def test_preset_loss_settings_and_unfolded_key_points():
    from pc_from_image.config import PRESET_LOSS_SETTINGS, get_preset
    from pc_from_image.training.stages import stage_weights

    surface = get_preset("cpu-surface")
    assert not surface.completion.fold and surface.completion.num_keypoints == surface.completion.num_points == 1024
    w = stage_weights("completion", surface, {}, "cpu-surface")
    for name, value in PRESET_LOSS_SETTINGS["cpu-surface"].items():
        assert getattr(w, name) == value
    assert w.keypoint_chamfer == 0 and w.chamfer == 1  # the key points are the output: one Chamfer, not two
    assert stage_weights("completion", surface, {"confidence_target": "gaussian"}, "cpu-surface").confidence_target == "gaussian"
    plain = stage_weights("completion", get_preset("cpu"), {}, "cpu")
    assert plain.confidence_target == "gaussian" and plain.keypoint_chamfer == 1
    with pytest.raises(ValueError, match="confidence_target must be one of"):
        TrainConfig(stage="completion", data="d", out="o", loss_weights={"confidence_target": "cells"}).validate()


def test_mirrored_samples_carry_the_geometry(tiny_data, tiny_overrides):
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.geometry.projection import backproject_object, project_object
    from pc_from_image.training.samples import TrainingSamples, mirror_sample
    from pc_from_image.training.stages import model_config_for

    model_cfg = model_config_for(_cfg(overrides=tiny_overrides))
    views = SynthDataset(tiny_data, "train", n_points=256)
    plain = TrainingSamples(views, model_cfg, with_silhouette_dt=True, grid_targets_k=16)
    both = TrainingSamples(views, model_cfg, with_silhouette_dt=True, grid_targets_k=16, mirror=True)
    n = len(views)
    assert len(both) == 2 * n and len(plain) == n
    item, mir = plain[3], both[n + 3]
    for key in item:
        if key not in ("grid_delta", "grid_confidence"):
            assert torch.equal(both[3][key], item[key]), key  # the first half is the plain set
    s = item["image"].shape[-1]
    assert torch.equal(mir["image"], item["image"].flip(-1)) and torch.equal(mir["mask"], item["mask"].flip(-1))
    assert torch.equal(mir["silhouette_dt"], item["silhouette_dt"].flip(-1))
    # Mirroring twice gives the sample back.
    twice = mirror_sample(mirror_sample(item))
    assert all(torch.equal(twice[k], item[k]) for k in ("image", "mask", "K", "gt_center", "gt_depth_rel", "gt_points"))
    # The mirrored depth back-projects to the mirrored (x -> -x) surface, pixel for pixel.
    pts, valid = backproject_object(item["gt_depth_rel"], item["mask"], item["K"][None], item["gt_center"][None])
    pts_m, valid_m = backproject_object(mir["gt_depth_rel"], mir["mask"], mir["K"][None], mir["gt_center"][None])
    grid = pts.reshape(s, s, 3)
    want = grid.flip(1) * torch.tensor([-1.0, 1.0, 1.0])
    assert valid[0].sum() > 50 and torch.equal(valid_m[0].reshape(s, s), valid[0].reshape(s, s).flip(1))
    torch.testing.assert_close(pts_m[0].reshape(s, s, 3)[mir["mask"][0]], want[mir["mask"][0]], rtol=0, atol=1e-5)
    # GT points project to the mirrored pixel coordinates u -> S - u.
    uv = project_object(item["gt_points"][None].double(), item["gt_center"][None].double(), item["K"][None].double())[0]
    uv_m = project_object(mir["gt_points"][None].double(), mir["gt_center"][None].double(), mir["K"][None].double())[0]
    torch.testing.assert_close(uv_m, torch.stack([s - uv[:, 0], uv[:, 1]], dim=1), rtol=0, atol=1e-4)
    # Grid targets come from the mirrored points: the k^3 grid is symmetric, so they are the plain
    # targets with the x index reversed and the x component negated.
    k = 16
    d, d_m = item["grid_delta"].reshape(k, k, k, 3), mir["grid_delta"].reshape(k, k, k, 3)
    axis = next(a for a in range(3) if torch.allclose(d_m, d.flip(a) * torch.tensor([-1.0, 1.0, 1.0]), atol=1e-5))
    assert axis == 0
    with pytest.raises(IndexError):
        both[2 * n]


def test_mirror_is_a_train_option(tiny_data):
    from typer.testing import CliRunner

    from pc_from_image.cli.app import app

    with pytest.raises(ValueError, match="mirror"):
        _cfg(stage="completion", mirror=True, completion_cache="/tmp/cache").validate()
    res = CliRunner().invoke(app, ["train", "--stage", "completion", "--data", str(tiny_data), "--out", "/tmp/x-never",
                                   "--mirror", "--completion-cache", "/tmp/cache-never"])
    assert res.exit_code == 2 and "mirror" in res.output
