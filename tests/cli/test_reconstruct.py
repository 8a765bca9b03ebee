"""`pcfi reconstruct` through CliRunner (bad inputs, hostile names, weights, options) and one real subprocess."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "inference"))

from inference_helpers import TINY_N, l_shape_photo, make_checkpoint, save_pair, tiny_config  # noqa: E402
from reconstruct_cli import run_reconstruct as _run  # noqa: E402
from reconstruct_cli import weights  # noqa: E402,F401  (the module-scoped tiny checkpoint fixture)


def _errors(res) -> list[str]:
    return [line for line in res.stderr.splitlines() if line.startswith("error: ")]


def _outputs(out: Path) -> list[str]:
    return sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())


def _mask_png(path: Path, values: np.ndarray) -> Path:
    Image.fromarray(values).save(path)
    return path


def test_batch_reports_each_bad_file_and_finishes_the_rest(tmp_path, weights):
    photos = tmp_path / "photos"
    save_pair(photos, "good")
    save_pair(photos / "sub dir", "Stühle ünd", ext=".jpg", quality=95)
    (photos / "text.jpg").write_text("this is not a JPEG\n")
    trunc, _ = save_pair(photos, "trunc", ext=".jpg", quality=95)
    trunc.write_bytes(trunc.read_bytes()[:600])
    rgb, mask = l_shape_photo()
    for name, values in {
        "empty": np.zeros_like(mask, np.uint8),
        "full": np.full(mask.shape, 255, np.uint8),
        "size": np.full((10, 10), 255, np.uint8),
    }.items():
        Image.fromarray(rgb).save(photos / f"{name}.png")
        _mask_png(photos / f"{name}_mask.png", values)
    out = tmp_path / "out"
    res = _run(photos, "--out", out, "--weights", weights, "--batch-size", 2)
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.stderr
    errors = _errors(res)
    expected = {
        "text.jpg": f"error: {photos / 'text.jpg'}: not an image Pillow can read",
        "trunc.jpg": f"error: {photos / 'trunc.jpg'}: cannot be decoded, truncated or corrupt",
        "empty": f"error: {photos / 'empty_mask.png'}: mask is empty",
        "full": f"error: {photos / 'full_mask.png'}: mask covers the whole 160x120 image",
        "size": f"error: {photos / 'size_mask.png'}: mask is 10x10 but the photo size.png is 160x120",
    }
    assert len(errors) == len(expected), res.stderr
    for start in expected.values():
        assert sum(e.startswith(start) for e in errors) == 1, (start, errors)
    files = _outputs(out)
    kinds = (".ply", ".partial.ply", ".depth.png", ".depth_full.png", ".depth_preview.png", ".preview.png", ".json")
    assert files == sorted([f"good{k}" for k in kinds] + [f"sub dir/Stühle ünd{k}" for k in kinds])
    side = json.loads((out / "sub dir" / "Stühle ünd.json").read_text())
    assert side["input"]["image"] == str(photos / "sub dir" / "Stühle ünd.jpg")
    assert "1 / 5 / 0" not in res.stderr and "2 / 5 / 0" in res.stderr


def test_hostile_names_stay_inside_out(tmp_path, weights):
    photos = tmp_path / "photos"
    for name in ("-rf", "new\nline", "..dots", "a:b*c?", " lead"):
        save_pair(photos, name)
    (tmp_path / "x").mkdir()
    weird = tmp_path / "x" / ".." / "photos" / "-rf.png"  # given again, with ".." in the path: done once
    out = tmp_path / "out"
    res = _run(photos, weird, "--out", out, "--weights", weights)
    assert res.exit_code == 0, res.output
    files = [p for p in out.rglob("*") if p.is_file()]
    assert len(files) == 5 * 7
    for p in files:
        assert p.resolve().is_relative_to(out.resolve())
        assert not p.name.startswith(".") and "\n" not in p.name and "*" not in p.name
    assert (out / "__dots.ply").is_file() and (out / "-rf.json").is_file() and (out / "new_line.ply").is_file()


def test_unwritable_out_is_a_usage_error(tmp_path, weights):
    photo, _ = save_pair(tmp_path, "p")
    blocker = tmp_path / "file.txt"
    blocker.write_text("a file, not a folder")
    res = _run(photo, "--out", blocker / "out", "--weights", weights)
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith(f"error: {blocker / 'out'}: cannot write the output folder")
    assert not (blocker.parent / "out").exists()


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root ignores directory permissions")
def test_read_only_out_is_a_usage_error(tmp_path, weights):
    photo, _ = save_pair(tmp_path, "p")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        res = _run(photo, "--out", ro, "--weights", weights)
    finally:
        ro.chmod(0o700)
    assert res.exit_code == 2 and "cannot write the output folder" in res.stderr
    assert list(ro.iterdir()) == []


def test_weights_problems_are_one_line_usage_errors(tmp_path, weights, monkeypatch):
    photo, _ = save_pair(tmp_path, "p")
    cut = tmp_path / "cut.pt"
    cut.write_bytes(weights.read_bytes()[:4096])
    psgn = make_checkpoint(tmp_path / "psgn.pt", kind="psgn", overrides={"psgn.width": 0.0625, "psgn.deconv_grid": 4, "psgn.num_points": 64})
    other = make_checkpoint(tmp_path / "other.pt", state_from=tiny_config({"depth.width": 0.125}))
    cases = {
        tmp_path / "missing.pt": "no such checkpoint file",
        cut: "not a readable checkpoint (truncated or corrupt",
        psgn: "is a 'psgn' checkpoint, not the depth-intermediation network",
        other: "weights do not fit the network",
    }
    for path, reason in cases.items():
        res = _run(photo, "--out", tmp_path / "out", "--weights", path)
        assert res.exit_code == 2, (path, res.output)
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
        assert res.stderr.startswith(f"error: {path}: {reason}"), res.stderr
    assert _outputs(tmp_path / "out") == []

    from pc_from_image.cli import reconstruct as cmd

    monkeypatch.chdir(tmp_path)
    if cmd.default_weights() is None:  # no shipped checkpoint in this checkout
        res = _run(photo, "--out", tmp_path / "out")
        assert res.exit_code == 2 and res.stderr.startswith("error: no weights:") and "PCFI_WEIGHTS" in res.stderr
    res = _run(photo, "--out", tmp_path / "env", env={"PCFI_WEIGHTS": str(weights)})
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "env" / "p.json").read_text())["weights"]["file"] == str(weights.resolve())


def test_options_formats_frame_points_skip_existing(tmp_path, weights):
    photo, mask = save_pair(tmp_path / "in", "chair")
    out = tmp_path / "out"
    args = (photo, "--out", out, "--weights", weights, "--format", "ply,obj,npz", "--frame", "camera",
            "--points", 16, "--sampling", "random", "--seed", 3, "--focal-mm", 8, "--sensor-mm", 6.4)
    res = _run(*args)
    assert res.exit_code == 0, res.output
    side = json.loads((out / "chair.json").read_text())
    assert side["frame"] == "camera" and side["points"]["count"] == 16 and side["points"]["resample"] == "random"
    assert side["intrinsics"]["focal_source"] == "mm+sensor" and side["intrinsics"]["focal_px"] == pytest.approx(200.0)
    assert side["mask"]["file"] == str(mask)
    for suffix in (".ply", ".obj", ".npz", ".partial.ply", ".partial.obj", ".partial.npz"):
        assert (out / f"chair{suffix}").is_file()
    from pc_from_image.io.clouds import load_cloud

    cloud = load_cloud(out / "chair.npz")
    assert cloud.shape == (16, 3) and cloud[:, 2].mean() > 1.0  # camera frame: the object is in front
    stamp = (out / "chair.npz").stat().st_mtime_ns
    again = _run(*args, "--skip-existing")
    assert again.exit_code == 0 and "0 / 0 / 1" in again.stderr
    assert (out / "chair.npz").stat().st_mtime_ns == stamp


def test_mask_sources_through_the_cli(tmp_path, weights):
    rgb, mask = l_shape_photo(200, 150)
    plain, cut = tmp_path / "plain.png", tmp_path / "cut.png"
    Image.fromarray(rgb).save(plain)
    Image.fromarray(np.dstack([rgb, np.where(mask, 255, 0).astype(np.uint8)])).save(cut)
    masks = tmp_path / "masks"
    masks.mkdir()
    res = _run(plain, cut, "--out", tmp_path / "none", "--weights", weights)
    assert res.exit_code == 1 and _errors(res) == [
        f"error: {plain}: no mask: no mask file was found and the image has no alpha channel; pass --mask FILE or "
        "--masks DIR, put masks/<name>.png or <name>_mask.png beside it, or use --mask auto"
    ]
    res = _run(plain, cut, "--out", tmp_path / "auto", "--weights", weights, "--mask", "auto")
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "auto" / "plain.json").read_text())["mask"]["source"] == "auto"
    assert json.loads((tmp_path / "auto" / "cut.json").read_text())["mask"]["source"] == "alpha"
    _mask_png(masks / "plain_mask.png", mask.astype(np.uint8))  # a 0/1 label map
    res = _run(plain, "--out", tmp_path / "dir", "--weights", weights, "--masks", masks)
    assert res.exit_code == 0, res.output
    side = json.loads((tmp_path / "dir" / "plain.json").read_text())
    assert side["mask"]["file"] == str(masks / "plain_mask.png") and side["mask"]["bbox"] == [50, 30, 150, 120]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--focal-mm", "8"], "error: focal_mm and sensor_mm must be given together"),
        (["--focal-px", "-3"], "error: focal_px must be finite and > 0"),
        (["--format", "ply,xyz"], "error: --format: unknown format 'xyz'; formats: ply, obj, npz, glb"),
        (["--frame", "world"], "error: frame must be one of"),
        (["--points", "0"], "error: points must be a positive integer"),
        (["--points", str(TINY_N + 1)], f"error: --points {TINY_N + 1} exceeds the {TINY_N} points"),
        (["--batch-size", "0"], "error: --batch-size: must be >= 1"),
        (["--device", "tpu"], "error: --device: must be cpu, cuda or auto"),
        (["--mask", "nope.png"], "error: nope.png: no such mask file"),
        (["--masks", "nowhere"], "error: nowhere: no such folder"),
    ],
)
def test_usage_errors(tmp_path, weights, extra, message):
    photo, _ = save_pair(tmp_path, "p")
    res = _run(photo, "--out", tmp_path / "out", "--weights", weights, *extra)
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith(message) and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_one_mask_file_for_several_photos_is_a_usage_error(tmp_path, weights):
    a, m = save_pair(tmp_path, "a")
    b, _ = save_pair(tmp_path, "b")
    res = _run(a, b, "--out", tmp_path / "out", "--weights", weights, "--mask", m)
    assert res.exit_code == 2 and res.stderr.startswith("error: --mask FILE applies to one photo, but 2 were given")


def test_console_script_subprocess(tmp_path, weights):
    beside = Path(sys.executable).parent / "pcfi"
    pcfi = str(beside) if beside.exists() else shutil.which("pcfi")
    if pcfi is None:
        pytest.fail("console script `pcfi` is not installed; run `make test` (pip install -e .)")
    photo, _ = save_pair(tmp_path / "in", "mug", ext=".jpg", quality=95)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([pcfi, "reconstruct", str(photo), "--out", str(tmp_path / "out"), "--weights", str(weights), "--device", "cpu"],
                         capture_output=True, text=True, timeout=180, env=env)
    assert out.returncode == 0, out.stderr
    side = json.loads((tmp_path / "out" / "mug.json").read_text())
    assert side["points"]["count"] == TINY_N and side["device"] == "cpu"
    assert (tmp_path / "out" / "mug.preview.png").is_file()
