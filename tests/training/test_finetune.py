"""`pcfi finetune`: unlabeled items (no GT), the self-supervised loss goes down, exact resume,
checkpoints that inference loads, and one-line refusals of unusable starting checkpoints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.sources import DataSpec
from pc_from_image.losses.joint import LossWeights
from pc_from_image.training.checkpoint import CheckpointError, build_model, load_checkpoint, save_checkpoint
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.finetune import (
    ITEM_KEYS,
    FinetuneConfig,
    UnlabeledViews,
    finetune,
    held_out_indices,
)
from pc_from_image.training.loop import train

runner = CliRunner()


def _same_tree(a, b, where=""):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _same_tree(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same_tree(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b), where
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def joint_ckpt(tiny_data, tiny_overrides, tmp_path_factory) -> Path:
    """One joint-stage step of the tiny network: a real `pcfi train` checkpoint to start from."""
    out = tmp_path_factory.mktemp("joint") / "run"
    train(TrainConfig(stage="joint", data=str(tiny_data), out=str(out), overrides=tiny_overrides, steps=1, batch_size=2,
                      eval_every=0, val_items=1, progress=False))
    return out / "last.pt"


@pytest.fixture(scope="module")
def photos(tiny_data, tmp_path_factory) -> Path:
    """The tiny data set's 8 rendered views as a plain folder: x.png + masks/x.png (no depth, no camera)."""
    from pc_from_image.data.dataset import SynthDataset

    root = tmp_path_factory.mktemp("photos")
    (root / "masks").mkdir()
    n = 0
    for split in ("train", "val"):
        ds = SynthDataset(tiny_data, split, n_points=1)
        for i in range(len(ds)):
            item = ds[i]
            rgb = (item["image"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
            Image.fromarray(rgb).save(root / f"v{n}.png")
            Image.fromarray(item["mask"][0].numpy().astype(np.uint8) * 255).save(root / "masks" / f"v{n}.png")
            n += 1
    return root


def _cfg(photos, joint_ckpt, out, **kw) -> FinetuneConfig:
    base = dict(data=f"folder:{photos}", weights=str(joint_ckpt), out=str(out), batch_size=2, lr=1e-3, val_fraction=0.25,
                eval_every=0, progress=False, seed=3)
    return FinetuneConfig(**{**base, **kw})


def _brute_distance(mask: np.ndarray) -> np.ndarray:
    """Distance of every pixel centre to the nearest mask pixel centre, by brute force."""
    on = np.argwhere(mask)
    grid = np.stack(np.meshgrid(np.arange(mask.shape[0]), np.arange(mask.shape[1]), indexing="ij"), -1).reshape(-1, 1, 2)
    return np.sqrt(((grid - on[None]) ** 2).sum(-1).min(1)).reshape(mask.shape)


def test_folder_items_are_reconstructs_inputs_without_ground_truth(photos, joint_ckpt):
    from pc_from_image.inference.prepare import FocalOptions, Preprocessing, prepare

    ckpt = load_checkpoint(joint_ckpt)
    pre = Preprocessing.from_checkpoint(ckpt["preprocessing"])
    views = UnlabeledViews("folder", photos, pre, FinetuneConfig(fov_deg=40.0))
    assert len(views) == 8
    for i in (0, 5):
        item = views[i]
        assert set(item) == set(ITEM_KEYS)  # no depth, no points, no centre
        ref = prepare(photos / f"v{i}.png", photos / "masks" / f"v{i}.png", FocalOptions(fov_deg=40.0), pre)
        assert np.array_equal(item["image"].numpy(), ref.image) and np.array_equal(item["mask"][0].numpy(), ref.mask)
        assert np.array_equal(item["K"].numpy(), ref.K.as_vector().astype(np.float32))
        np.testing.assert_allclose(item["silhouette_dt"].numpy(), _brute_distance(ref.mask), rtol=0, atol=1e-5)


def _pix3d_tree(root: Path) -> Path:
    """3 chair records: photo + mask; the model files are garbage (reading one would fail) and the
    third (test-split) record's photo does not exist (reading it would fail)."""
    recs = []
    for i, (w, h) in enumerate([(48, 40), (40, 56), (44, 44)]):
        m = np.zeros((h, w), np.uint8)
        m[h // 4 : 3 * h // 4, w // 3 : 2 * w // 3] = 255
        (root / "img/chair").mkdir(parents=True, exist_ok=True)
        (root / "mask/chair").mkdir(parents=True, exist_ok=True)
        (root / f"model/chair/m{i}").mkdir(parents=True, exist_ok=True)
        if i < 2:
            rgb = np.full((h, w, 3), 40, np.uint8)
            rgb[m > 0] = (200, 30, 30)
            Image.fromarray(rgb).save(root / f"img/chair/{i}.png")
        Image.fromarray(m).save(root / f"mask/chair/{i}.png")
        (root / f"model/chair/m{i}/model.obj").write_text("this is not an OBJ file\n")
        recs.append({"img": f"img/chair/{i}.png", "mask": f"mask/chair/{i}.png", "model": f"model/chair/m{i}/model.obj",
                     "category": "chair", "img_size": [w, h], "focal_length": 35.0 + i,
                     "rot_mat": np.eye(3).tolist(), "trans_mat": [0.0, 0.0, 3.0]})
    (root / "pix3d.json").write_text(json.dumps(recs))
    return root


def test_pix3d_items_are_train_photos_and_masks_only(tmp_path):
    from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN, square_crop_box
    from pc_from_image.inference.prepare import Preprocessing

    root = _pix3d_tree(tmp_path / "pix3d")
    pre = Preprocessing(32, (0.5, 0.5, 0.5), (0.25, 0.25, 0.25))
    views = UnlabeledViews("pix3d", root, pre, FinetuneConfig(pix3d_train_count=2))
    assert len(views) == 2
    for i, (w, h) in enumerate([(48, 40), (40, 56)]):
        item = views[i]
        assert set(item) == set(ITEM_KEYS)
        # K: f = focal_mm * W / 32 (Pix3D), principal point at the image centre, carried through the crop
        side = square_crop_box((w // 3, h // 4, 2 * w // 3, 3 * h // 4), w, h, DEFAULT_CROP_MARGIN)[2]
        f = (35.0 + i) * w / 32
        assert float(item["K"][0]) == pytest.approx(f * 32 / side, rel=1e-5)
        red = item["image"][0] > 0  # (r - 0.5) / 0.25 > 0: the object's red, not the grey background
        assert (red == item["mask"][0]).float().mean() > 0.95
        assert float(item["image"][0, 16, 16]) == pytest.approx((200 / 255 - 0.5) / 0.25, abs=1e-5)
        np.testing.assert_allclose(item["silhouette_dt"].numpy(), _brute_distance(item["mask"][0].numpy()), atol=1e-5)


def test_synth_items_are_the_renders_images_masks_and_cameras(tiny_data):
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.inference.prepare import Preprocessing

    ref = SynthDataset(tiny_data, "train", n_points=1)
    for size in (32, 16):  # the render's own size, and resized with K carried exactly
        pre = Preprocessing(size, (0.5, 0.4, 0.3), (0.2, 0.2, 0.2))
        views = UnlabeledViews("synth", tiny_data, pre, FinetuneConfig())
        assert len(views) == len(ref) == 6
        item, r = views[3], ref[3]
        assert set(item) == set(ITEM_KEYS) and item["image"].shape == (3, size, size)
        scale = size / 32
        expect = r["K"].double() * scale
        torch.testing.assert_close(item["K"].double(), expect, rtol=1e-6, atol=1e-5)
        if size == 32:
            norm = (r["image"] - torch.tensor([0.5, 0.4, 0.3]).reshape(3, 1, 1)) / 0.2
            assert torch.equal(item["mask"], r["mask"]) and torch.allclose(item["image"], norm, atol=1e-6)
        else:  # nearest-exact halving keeps the pixel whose centre is nearest: (2i + 0.5) -> 2i + 1
            assert torch.equal(item["mask"][0], r["mask"][0, 1::2, 1::2])


def test_held_out_slice_and_config_errors():
    assert held_out_indices(10, 0.0) == [] and held_out_indices(10, 0.1) == [0]
    assert held_out_indices(8, 0.25) == [0, 7] and len(held_out_indices(3, 0.01)) == 1
    with pytest.raises(ValueError, match="leaving none"):
        held_out_indices(1, 0.5)
    assert FinetuneConfig(data="pix3d:/data/pix3d").data_spec() == DataSpec("pix3d", Path("/data/pix3d"))
    assert FinetuneConfig(data="photos/").data_spec() == DataSpec("synth", Path("photos"))  # a bare DIR is a rendered set
    for bad, message in (("images:x", "unknown prefix 'images:'"), ("folder:", "folder:DIR needs a folder of photos")):
        with pytest.raises(ValueError, match=message):
            FinetuneConfig(data=bad, weights="w", out="o").validate()
    with pytest.raises(ValueError, match="need ground truth"):
        FinetuneConfig(data="folder:x", weights="w", out="o", loss_weights={"chamfer": 1.0}).validate()
    with pytest.raises(ValueError, match="all 0"):
        FinetuneConfig(data="folder:x", weights="w", out="o", loss_weights={"projection": 0, "coverage": 0}).validate()
    with pytest.raises(ValueError, match="weights"):
        FinetuneConfig(data="folder:x", out="o").validate()
    with pytest.raises(ValueError, match="train must be one of"):
        FinetuneConfig(data="folder:x", weights="w", out="o", train="encoder").validate()
    cfg = FinetuneConfig(data="folder:x", weights="w", out="o", loss_weights={"projection": 0.5})
    assert FinetuneConfig.from_dict(cfg.to_dict()) == cfg and cfg.to_dict()["stage"] == "finetune"


def _built_run(cfg):
    from pc_from_image.training.distributed import DistContext
    from pc_from_image.training.finetune import FinetuneTrainer

    run = FinetuneTrainer(cfg, DistContext(1, 0, 0, torch.device("cpu"), owns_group=False))
    run.out.mkdir(parents=True, exist_ok=True)
    run.build()
    run.load_data()
    return run


# The tiny network's completion is barely trained: its full cloud hardly follows the partial one,
# so the depth network alone moves the loss slowly (measured: -3 % in 20 steps; all: -60 % in 2).
PAPER = {"partial_to_full": 1.0, "projection": 1.0, "coverage": 0.0}


@pytest.mark.parametrize("freeze_bn, steps, train, weights, ratio", [
    (True, 20, "depth", PAPER, 0.985), (False, 2, "all", PAPER, 0.8), (True, 20, "decoder", PAPER, 0.99),
    (True, 5, "completion", {}, 0.8)])
def test_self_supervised_loss_decreases_on_a_fixed_batch_end_to_end(photos, joint_ckpt, tmp_path, freeze_bn, steps, train, weights, ratio):
    from torch.utils.data import default_collate

    from pc_from_image.training.stages import FINETUNE_WEIGHTS, stage_loss

    run = _built_run(_cfg(photos, joint_ckpt, tmp_path / "r", freeze_bn=freeze_bn, train=train, loss_weights=weights))
    terms = {**FINETUNE_WEIGHTS, **weights}
    assert {k: getattr(run.weights, k) for k in LossWeights.term_names()} == {k: terms.get(k, 0.0) for k in LossWeights.term_names()}
    batch = default_collate([run.train_set[i] for i in range(2)])
    before = {k: v.clone() for k, v in run.model.state_dict().items()}

    def loss():  # the mode the steps train in (BatchNorm on batch statistics when they are not frozen)
        run.set_train_mode(True)
        with torch.no_grad():
            return float(stage_loss(run.forward(batch), batch, run.weights)[0])

    start = loss()
    for _ in range(steps):
        run.train_step(batch)
    end = loss()
    assert end < ratio * start, (start, end)
    after = run.model.state_dict()
    moved = {k.split(".")[0] for k in before if before[k].is_floating_point() and not torch.equal(before[k], after[k])}
    # The losses reach the depth network end to end; the completion adapts only with train="all".
    moved_parts = {k.rsplit(".", 2)[0] if k.startswith("depth_net.") else k.split(".")[0] for k in before
                   if before[k].is_floating_point() and not torch.equal(before[k], after[k])}
    if train == "decoder":
        assert moved == {"depth_net"} and all(k.startswith(("depth_net.decoder", "depth_net.head")) for k in moved_parts)
        assert not any(m.training for m in run.model.depth_net.encoder.modules())
    elif train == "completion":
        assert moved == {"completion"} and not any(m.training for m in run.model.depth_net.modules())
    else:
        assert moved == ({"depth_net"} if train == "depth" else {"depth_net", "completion"})
    assert all(m.training is False for m in run.model.completion.modules()) == (train not in ("all", "completion"))
    stats = [k for k in before if k.endswith("running_mean")]
    assert stats and all(torch.equal(before[k], after[k]) for k in stats) == freeze_bn


def test_finetune_resumes_exactly_and_writes_a_normal_checkpoint(photos, joint_ckpt, tmp_path):
    full = finetune(_cfg(photos, joint_ckpt, tmp_path / "full", steps=4))
    finetune(_cfg(photos, joint_ckpt, tmp_path / "split", steps=2))
    res = runner.invoke(app, ["finetune", "--data", f"folder:{photos}", "--out", str(tmp_path / "split"), "--steps", "4",
                              "--batch-size", "2", "--lr", "1e-3", "--val-fraction", "0.25", "--eval-every", "0", "--seed", "3",
                              "--resume", "--no-progress"])
    assert res.exit_code == 0, res.output
    a, b = load_checkpoint(tmp_path / "full" / "last.pt"), load_checkpoint(tmp_path / "split" / "last.pt")
    assert a["step"] == b["step"] == 4 and a["stage"] == "finetune" and a["model_kind"] == "pipeline"
    for key in ("model", "optimizer", "rng"):
        _same_tree(a[key], b[key], key)
    assert a["metrics"]["val"] == b["metrics"]["val"]
    start = load_checkpoint(joint_ckpt)
    assert any(not torch.equal(start["model"][k], a["model"][k]) for k in a["model"])
    assert a["config"]["source"]["weights"] == str(joint_ckpt.resolve()) and a["config"]["source"]["stage"] == "joint"
    assert a["preprocessing"] == start["preprocessing"] and a["config"]["model"] == start["config"]["model"]
    log = [json.loads(line) for line in (tmp_path / "full" / "log.jsonl").read_text().splitlines()]
    vals = [r for r in log if r["event"] == "val"]
    assert [r["step"] for r in vals] == [0, 4] and all(set(r["metrics"]) == {"total", "coverage", "projection"} for r in vals)
    start_rec = next(r for r in log if r["event"] == "start")
    assert start_rec["train_views"] == 6 and start_rec["val_views"] == 2
    best = load_checkpoint(tmp_path / "full" / "best.pt")
    assert best["metrics"]["best"]["score"] == min(r["score"] for r in vals) == full.metrics["best"]["score"]

    from pc_from_image.inference.prepare import prepare
    from pc_from_image.inference.reconstructor import Reconstructor

    for name in ("last.pt", "best.pt"):
        rec = Reconstructor(tmp_path / "full" / name, device="cpu")
        out = rec.reconstruct([prepare(photos / "v1.png", photos / "masks" / "v1.png", preprocessing=rec.preprocessing)])
        assert out[0].points.shape == (64, 3) and np.isfinite(out[0].points).all() and rec.info["stage"] == "finetune"
    # a fine-tuned checkpoint can start another fine-tuning; resuming with other --weights is refused
    with pytest.raises(ValueError, match="started from"):
        finetune(_cfg(photos, tmp_path / "full" / "last.pt", tmp_path / "split", steps=5, resume=True))


def _fake_checkpoint(path: Path, kind: str, stage: str, overrides: dict) -> Path:
    from pc_from_image.config import get_preset
    from pc_from_image.training.config import apply_overrides

    model_cfg = apply_overrides(get_preset("cpu"), overrides)
    model = build_model(kind, model_cfg)
    save_checkpoint(path, {"model_kind": kind, "stage": stage, "config": {"model": model_cfg.to_dict(), "train": {}},
                           "preprocessing": model_cfg.preprocessing(), "model": model.state_dict(), "step": 0})
    return path


def test_unusable_starting_checkpoints_are_refused_in_one_line(photos, tiny_overrides, tmp_path):
    cases = [
        (_fake_checkpoint(tmp_path / "psgn.pt", "psgn", "psgn", tiny_overrides), "'psgn' checkpoint (the PSGN baseline)"),
        (_fake_checkpoint(tmp_path / "pcn.pt", "pipeline", "joint", {**tiny_overrides, "completion_kind": "pcn"}), "PCN baseline"),
        (_fake_checkpoint(tmp_path / "depth.pt", "pipeline", "depth", tiny_overrides), "'depth'-stage checkpoint"),
    ]
    for path, message in cases:
        with pytest.raises(CheckpointError, match="fine-tun"):
            finetune(FinetuneConfig(data=f"folder:{photos}", weights=str(path), out=str(tmp_path / "o"), progress=False))
        res = runner.invoke(app, ["finetune", "--data", f"folder:{photos}", "--weights", str(path), "--out", str(tmp_path / "o"), "--no-progress"])
        lines = [line for line in res.output.splitlines() if line.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], res.output
        assert str(path) in lines[0]
    res = runner.invoke(app, ["finetune", "--data", "images:x", "--weights", "w.pt", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "unknown prefix 'images:'" in res.output
    res = runner.invoke(app, ["finetune", "--data", f"folder:{photos}", "--weights", "w.pt", "--out", str(tmp_path / "o"),
                              "--weight", "partial_to_full=1,chamfer=1"])
    assert res.exit_code == 2 and "need ground truth" in res.output


def test_source_rehearsal_adds_the_supervised_loss_of_a_labelled_batch_and_resumes_exactly(photos, joint_ckpt, tiny_data, tmp_path):
    from torch.utils.data import default_collate

    from pc_from_image.losses.joint import LossWeights
    from pc_from_image.training.stages import stage_loss

    cfg = _cfg(photos, joint_ckpt, tmp_path / "r", source=f"synth:{tiny_data}", source_weight=0.5, target_weight=2.0,
               source_batch_size=2, train="all")
    run = _built_run(cfg)
    # The joint checkpoint was trained with the joint stage's default weights: the source batch is scored with them.
    assert run.source_weights == LossWeights.joint() and len(run.source_set) == 6
    # One epoch of source batches (3 of 2) visits every source view once; the batch is a function of the step.
    epochs = [[i for s in range(e * 3, e * 3 + 3) for i in run._source_indices(s)] for e in (0, 1)]
    assert all(sorted(e) == list(range(6)) for e in epochs) and epochs[0] != epochs[1]
    assert [run._source_indices(s) for s in range(6)] == [run._source_indices(s) for s in range(6)]
    batch = default_collate([run.train_set[i] for i in range(2)])
    run.set_train_mode(True)
    with torch.no_grad():
        total, parts = run.training_loss(batch)
        target = stage_loss(run.forward(batch), batch, run.weights)[0]
        source = run._source_items(run.step)
        supervised = stage_loss(run.forward(source), source, run.source_weights)[0]
    torch.testing.assert_close(total, 2.0 * target + 0.5 * supervised)
    assert torch.equal(parts["source"], supervised) and "source_chamfer" in parts

    full = finetune(_cfg(photos, joint_ckpt, tmp_path / "full", steps=4, source=f"synth:{tiny_data}", target_weight=0.0))
    finetune(_cfg(photos, joint_ckpt, tmp_path / "split", steps=2, source=f"synth:{tiny_data}", target_weight=0.0))
    finetune(_cfg(photos, joint_ckpt, tmp_path / "split", steps=4, source=f"synth:{tiny_data}", target_weight=0.0, resume=True))
    a, b = load_checkpoint(tmp_path / "full" / "last.pt"), load_checkpoint(tmp_path / "split" / "last.pt")
    for key in ("model", "optimizer", "rng"):
        _same_tree(a[key], b[key], key)
    assert a["config"]["source"]["source_loss_weights"] == LossWeights.joint().to_dict()
    log = [json.loads(line) for line in (tmp_path / "full" / "log.jsonl").read_text().splitlines()]
    assert all("source" in r["loss"] and "source_chamfer" in r["loss"] for r in log if r["event"] == "train")
    start = load_checkpoint(joint_ckpt)
    # target_weight 0: rehearsal alone (the control) still trains the network.
    assert any(not torch.equal(start["model"][k], a["model"][k]) for k in a["model"]) and full.step == 4
    # A run started without a source cannot pick one up on resume.
    finetune(_cfg(photos, joint_ckpt, tmp_path / "plain", steps=1))
    with pytest.raises(ValueError, match="without a source"):
        finetune(_cfg(photos, joint_ckpt, tmp_path / "plain", steps=2, source=f"synth:{tiny_data}", resume=True))


def test_source_options_are_validated():
    base = dict(data="folder:x", weights="w", out="o")
    with pytest.raises(ValueError, match="--source folder:y: this command takes DIR or synth:DIR"):
        FinetuneConfig(**base, source="folder:y").validate()
    with pytest.raises(ValueError, match="nothing to minimise"):
        FinetuneConfig(**base, target_weight=0.0).validate()
    with pytest.raises(ValueError, match="source_weight must be"):
        FinetuneConfig(**base, source="synth:y", source_weight=-1.0).validate()
    with pytest.raises(ValueError, match="source_batch_size"):
        FinetuneConfig(**base, source="synth:y", source_batch_size=-2).validate()
    FinetuneConfig(**base, source="synth:y", target_weight=0.0).validate()
    res = runner.invoke(app, ["finetune", "--data", "folder:x", "--weights", "w.pt", "--out", "o", "--source", "pix3d:y"])
    assert res.exit_code == 2 and "--source pix3d:y: this command takes DIR or synth:DIR" in res.output


def test_mask_auto_gives_unmasked_photos_the_mask_reconstruct_guesses(photos, joint_ckpt, tmp_path):
    """--mask auto: a folder photo with neither mask file nor alpha gets `pcfi reconstruct --mask auto`'s
    GrabCut mask; without it the run stops in one line that names the option."""
    import shutil

    from pc_from_image.inference.prepare import AUTO, Preprocessing, prepare

    folder = tmp_path / "photos"
    shutil.copytree(photos, folder)
    for name in ("v1.png", "v5.png"):
        (folder / "masks" / name).unlink()
    out = tmp_path / "run"
    args = ["finetune", "--data", f"folder:{folder}", "--weights", str(joint_ckpt), "--out", str(out), "--steps", "1",
            "--batch-size", "2", "--val-fraction", "0.25", "--eval-every", "0", "--no-progress"]
    res = runner.invoke(app, args)
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and "v1.png, v5.png" in lines[0] and "pass --mask auto" in lines[0], res.output
    assert "FolderConfig" not in lines[0] and "missing_mask" not in lines[0]
    res = runner.invoke(app, [*args, "--mask", "auto"])
    assert res.exit_code == 0 and (out / "last.pt").is_file(), res.output
    assert json.loads((out / "config.json").read_text())["train"]["mask"] == "auto"
    pre = Preprocessing.from_checkpoint(load_checkpoint(joint_ckpt)["preprocessing"])
    views = UnlabeledViews("folder", folder, pre, FinetuneConfig(mask="auto"))
    for name in ("v1.png", "v5.png"):
        i = next(k for k, e in enumerate(views.source.entries) if e.image.name == name)
        ref = prepare(folder / name, AUTO, preprocessing=pre)  # what `pcfi reconstruct --mask auto` feeds the network
        assert ref.mask_source == "auto" and ref.mask.any()
        assert np.array_equal(views[i]["mask"][0].numpy(), ref.mask) and np.array_equal(views[i]["image"].numpy(), ref.image)
    res = runner.invoke(app, ["finetune", "--data", "pix3d:x", "--weights", "w.pt", "--out", "o", "--mask", "auto"])
    assert res.exit_code == 2 and "mask 'auto' is for folder:DIR photos" in res.output
    res = runner.invoke(app, ["finetune", "--data", "folder:x", "--weights", "w.pt", "--out", "o", "--mask", "grabcut"])
    assert res.exit_code == 2 and "mask must be one of ('file', 'auto')" in res.output


def test_a_bare_folder_of_photos_is_pointed_to_its_prefix(photos, joint_ckpt, tmp_path):
    res = runner.invoke(app, ["finetune", "--data", str(photos), "--weights", str(joint_ckpt), "--out", str(tmp_path / "r"), "--no-progress"])
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert lines[0] == f"error: {photos}: no manifest.json, so not a rendered data set; for photos + masks give --data folder:{photos}"
