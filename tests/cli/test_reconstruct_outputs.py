"""`pcfi reconstruct` outputs and run-level messages: coloured GLB, --save-mask, the photo-aligned
depth, one warning line per kind, Ctrl-C, help layout, one-line checkpoint errors, the summary."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "inference"))

from inference_helpers import TINY_N, l_shape_photo, save_pair  # noqa: E402
from pc_from_image.cli.app import app  # noqa: E402
from reconstruct_cli import run_reconstruct as _run  # noqa: E402
from reconstruct_cli import weights  # noqa: E402,F401  (the module-scoped tiny checkpoint fixture)


def test_glb_is_a_coloured_point_cloud_trimesh_reads_back(tmp_path, weights):
    import trimesh

    from pc_from_image.io.clouds import load_colored_cloud

    photo, _ = save_pair(tmp_path, "p")
    res = _run(photo, "--out", tmp_path / "out", "--weights", weights, "--format", "ply,glb", "--frame", "camera")
    assert res.exit_code == 0, res.output
    scene = trimesh.load(tmp_path / "out" / "p.glb", process=False)
    (cloud,) = scene.geometry.values()
    assert isinstance(cloud, trimesh.PointCloud) and len(cloud.vertices) == TINY_N
    ply_points, ply_colors = load_colored_cloud(tmp_path / "out" / "p.ply")
    # glTF is y up, front towards +z: the GLB stores (x, -y, -z) of the camera frame
    np.testing.assert_allclose(np.asarray(cloud.vertices), ply_points * [1, -1, -1], atol=1e-5)
    assert np.asarray(cloud.vertices)[:, 2].mean() < 0  # the object lies in front of the camera (camera z > 0)
    np.testing.assert_array_equal(np.asarray(cloud.colors)[:, :3], ply_colors)
    glb_points, glb_colors = load_colored_cloud(tmp_path / "out" / "p.glb")  # turned back on load
    np.testing.assert_allclose(glb_points, ply_points, atol=1e-5)
    np.testing.assert_array_equal(glb_colors, ply_colors)
    side = json.loads((tmp_path / "out" / "p.json").read_text())
    assert side["outputs"]["cloud"] == {"ply": "p.ply", "glb": "p.glb"} and side["colors"]["visible_points"] >= 0


def test_unknown_format_lists_the_formats(tmp_path, weights):
    photo, _ = save_pair(tmp_path, "p")
    res = _run(photo, "--out", tmp_path / "out", "--weights", weights, "--format", "ply,stl")
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        "error: --format: unknown format 'stl'; formats: ply, obj, npz, glb (comma-separated, e.g. --format ply,glb); see pcfi reconstruct --help"
    ]


def test_save_mask_writes_the_mask_used_at_photo_resolution(tmp_path, weights):
    from pc_from_image.io.images import mask_from_file, probe_photo

    rgb, mask = l_shape_photo(200, 150)
    photos = tmp_path / "photos"
    photos.mkdir()
    Image.fromarray(rgb).save(photos / "filed.png")
    Image.fromarray(np.where(mask, 200, 0).astype(np.uint8)).save(photos / "filed_mask.png")  # grey > 0 counts
    cut = np.dstack([rgb, np.where(mask, 255, 60).astype(np.uint8)])  # alpha 60 is background (<= 127)
    Image.fromarray(cut).save(photos / "cut.png")
    out = tmp_path / "out"
    res = _run(photos, "--out", out, "--weights", weights, "--save-mask")
    assert res.exit_code == 0, res.output
    for name in ("filed", "cut"):
        saved = out / f"{name}.mask.png"
        image = Image.open(saved)
        assert image.mode == "L" and image.size == (200, 150)
        np.testing.assert_array_equal(np.asarray(image) > 0, mask)
        np.testing.assert_array_equal(mask_from_file(saved, probe_photo(photos / f"{name}.png")), mask)
        assert json.loads((out / f"{name}.json").read_text())["outputs"]["mask"] == f"{name}.mask.png"
    again = _run(photos, "--out", out, "--weights", weights, "--save-mask", "--skip-existing")
    assert again.exit_code == 0 and "0 / 0 / 2" in again.stderr


def test_full_frame_depth_is_aligned_with_the_photo(tmp_path, weights):
    from pc_from_image.io.depth import load_depth_png

    photo, mask_path = save_pair(tmp_path, "p", 160, 120)
    res = _run(photo, "--out", tmp_path / "out", "--weights", weights)
    assert res.exit_code == 0, res.output
    depth, valid = load_depth_png(tmp_path / "out" / "p.depth_full.png")
    mask = np.asarray(Image.open(mask_path)) > 0
    assert depth.shape == (120, 160)
    assert not valid[~mask].any() and valid[mask].mean() > 0.9
    crop, crop_valid = load_depth_png(tmp_path / "out" / "p.depth.png")
    assert depth[valid].min() >= crop[crop_valid].min() - 1e-3 and depth[valid].max() <= crop[crop_valid].max() + 1e-3


def _border_photo(folder: Path, name: str, gap: int) -> None:
    """An object whose mask is `gap` pixels from the left edge (0: it touches it)."""
    rgb = np.full((60, 80, 3), 30, np.uint8)
    mask = np.zeros((60, 80), np.uint8)
    mask[20:40, gap : gap + 30] = 255
    Image.fromarray(rgb).save(folder / f"{name}.png")
    Image.fromarray(mask).save(folder / f"{name}_mask.png")


def test_border_warning_is_one_line_per_run_and_only_for_touching_masks(tmp_path, weights):
    photos = tmp_path / "photos"
    photos.mkdir()
    for i in range(3):
        _border_photo(photos, f"edge{i}", 0)
    _border_photo(photos, "inside", 1)
    res = _run(photos, "--out", tmp_path / "out", "--weights", weights, "--batch-size", 2)
    assert res.exit_code == 0, res.output
    lines = [line for line in res.stderr.splitlines() if "touches the image border" in line]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("warning: 3 of 4 photos: the object touches the image border") and "inside" not in lines[0]
    for i in range(3):
        assert str(photos / f"edge{i}.png") in lines[0]
        assert any("touches the image border" in w for w in json.loads((tmp_path / "out" / f"edge{i}.json").read_text())["warnings"])
    assert json.loads((tmp_path / "out" / "inside.json").read_text())["warnings"] == []


def test_ctrl_c_says_what_was_written_and_how_to_resume(tmp_path, weights, monkeypatch):
    from pc_from_image.inference.reconstructor import Reconstructor

    photos = tmp_path / "photos"
    for i in range(5):
        save_pair(photos, f"p{i}")
    real_run = Reconstructor.run
    calls = []

    def run_then_interrupt(self, items):
        calls.append(len(items))
        if len(calls) == 3:  # the third batch: two photos are done (or being written)
            raise KeyboardInterrupt
        return real_run(self, items)

    monkeypatch.setattr(Reconstructor, "run", run_then_interrupt)
    out = tmp_path / "out"
    res = _run(photos, "--out", out, "--weights", weights, "--batch-size", 1)
    assert res.exit_code == 130, res.output
    assert res.stderr.strip().splitlines()[-1] == "interrupted: 2 written, 3 left; rerun with --skip-existing"
    assert sorted(p.name for p in out.glob("*.json")) == ["p0.json", "p1.json"]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left behind
    monkeypatch.setattr(Reconstructor, "run", real_run)
    again = _run(photos, "--out", out, "--weights", weights, "--skip-existing")
    assert again.exit_code == 0 and "3 / 0 / 2" in again.stderr


@pytest.mark.parametrize("command", ["reconstruct", "view", "finetune", "train", "evaluate", "compare", "synth", "export"])
def test_help_has_no_bool_placeholder_and_whole_option_names(command):
    import re

    import typer

    res = CliRunner(env={"COLUMNS": "80"}).invoke(app, [command, "--help"])
    assert res.exit_code == 0, res.output
    assert "<bool>" not in res.stdout and "…" not in res.stdout
    params = typer.main.get_command(app).commands[command].params
    names = [o for p in params if p.param_type_name == "option" for o in p.opts + p.secondary_opts if o.startswith("--")]
    assert len(names) >= 2
    for name in names:
        assert re.search(re.escape(name) + r"(?![\w-])", res.stdout), name


def test_code_inside_a_checkpoint_is_one_line_naming_the_file(tmp_path, weights):
    import random

    import torch

    photo, _ = save_pair(tmp_path, "p")
    bad = tmp_path / "code.pt"
    torch.save({"format": "pcfi-checkpoint", "x": random.Random(0)}, bad)
    res = _run(photo, "--out", tmp_path / "out", "--weights", bad)
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        f"error: {bad}: not a readable checkpoint (it holds pickled Python objects, which weights_only loading refuses); "
        "give a checkpoint written by `pcfi train`, `pcfi finetune` or `pcfi export`"
    ]


def test_summary_names_stage_preset_and_device_apart(tmp_path, weights):
    photo, _ = save_pair(tmp_path, "p")
    res = _run(photo, "--out", tmp_path / "out", "--weights", weights, "--device", "cpu")
    assert res.exit_code == 0, res.output
    assert "(stage joint, step 0, preset cpu; device cpu)" in " ".join(res.stderr.split())


def test_preset_of_a_checkpoint_without_a_named_preset():
    from pc_from_image.config import get_preset
    from pc_from_image.models.build import preset_of

    assert preset_of({"config": {"model": get_preset("cpu").to_dict(), "train": {"preset": None}}}) == "cpu"
    assert preset_of({"config": {"model": get_preset("paper").to_dict(), "train": {}}}) == "paper"
    custom = get_preset("cpu").to_dict()
    custom["depth"]["width"] = 0.125
    assert preset_of({"config": {"model": custom, "train": {}}}) is None
    assert preset_of({"config": {"model": custom, "train": {"preset": "cpu"}}}) == "cpu"
