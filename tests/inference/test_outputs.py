"""inference.outputs / inputs: safe names, collisions, mask pairing, what is written and the sidecar."""

from __future__ import annotations

import json
from pathlib import Path, PurePosixPath

import numpy as np
import pytest
from PIL import Image

from inference_helpers import TINY_N, save_pair
from pc_from_image.inference.inputs import Job, assign_stems, collect_jobs
from pc_from_image.inference.outputs import (
    OutputOptions,
    OutputWriteError,
    all_paths,
    is_complete,
    output_paths,
    safe_stem,
    write_outputs,
)
from pc_from_image.inference.reconstructor import Reconstructor
from pc_from_image.io.clouds import load_cloud
from pc_from_image.io.depth import load_depth_png
from pc_from_image.preprocess.prepare import AUTO, prepare


@pytest.mark.parametrize(
    "rel, stem",
    [
        ("a.jpg", "a"),
        ("sub dir/Stuhl ü.png", "sub dir/Stuhl ü"),
        ("../../etc/passwd.jpg", "etc/passwd"),
        ("/abs/path/x.png", "abs/path/x"),
        ("..jpg", "_"),
        ("...jpg", "__"),
        (".hidden.png", "_hidden"),
        ("a.partial.jpg", "a_partial"),
        ("we:ird*na?me|<>.jpg", "we_ird_na_me___"),
        ("new\nline\t.jpg", "new_line_"),
        ("..", "_"),
        ("", "_"),
    ],
)
def test_safe_stem(rel, stem):
    assert str(safe_stem(rel)) == stem
    out = Path("/tmp/out")
    target = (out / Path(*safe_stem(rel).parts)).resolve()
    assert target.is_relative_to(out)


def test_stem_collisions_get_suffixes():
    jobs = [Job(Path(p), Path("."), PurePosixPath(p)) for p in ("x.jpg", "x.png", "y.jpg", "X.JPG")]
    jobs.append(Job(Path("b/y.jpg"), Path("b"), PurePosixPath("y.jpg")))
    assign_stems(jobs)
    stems = [str(j.stem) for j in jobs]
    assert stems == ["x_jpg", "x_png", "y_jpg", "X_JPG-2", "y_jpg-2"]  # x.jpg / X.JPG collide on case-insensitive disks
    assert len({s.lower() for s in stems}) == len(stems)


def test_collect_jobs_pairs_masks(tmp_path):
    root = tmp_path / "photos"
    a, _ = save_pair(root, "a")  # a_mask.png beside it
    save_pair(root / "sub", "b", ext=".jpg")
    (root / "sub" / "b_mask.png").unlink()
    masks = tmp_path / "masks"
    (masks / "sub").mkdir(parents=True)
    Image.new("L", (160, 120), 255).save(masks / "sub" / "b.png")
    c = root / "c.png"
    Image.new("RGB", (10, 10)).save(c)
    out_inside = root / "out"
    out_inside.mkdir()
    Image.new("RGB", (10, 10)).save(out_inside / "old.preview.png")  # previous outputs are no inputs
    jobs = collect_jobs([root, tmp_path / "missing.jpg"], masks_dir=masks, out_dir=out_inside)
    by = {j.image.name: j for j in jobs}
    assert set(by) == {"a.png", "b.jpg", "c.png", "missing.jpg"}
    assert by["a.png"].mask == root / "a_mask.png"
    assert by["b.jpg"].mask == masks / "sub" / "b.png" and str(by["b.jpg"].stem) == "sub/b"
    assert by["c.png"].mask is None and by["missing.jpg"].error.endswith("no such file or folder; check the path")
    assert collect_jobs([c], mask=AUTO)[0].mask == AUTO
    with pytest.raises(ValueError, match="--mask FILE applies to one photo, but 3 were given"):
        collect_jobs([root], mask=root / "a_mask.png", out_dir=out_inside)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no photo")
    assert collect_jobs([tmp_path / "empty"])[0].error.startswith(f"{tmp_path / 'empty'}: no images found")


@pytest.fixture(scope="module")
def one(tmp_path_factory, tiny_weights):
    folder = tmp_path_factory.mktemp("one")
    rec = Reconstructor(tiny_weights, device="cpu")
    photo, mask = save_pair(folder, "chair")
    prep = prepare(photo, mask, preprocessing=rec.preprocessing)
    return rec, prep, rec.reconstruct([prep])[0]


def test_write_outputs_files_and_sidecar(tmp_path, one):
    rec, prep, res = one
    opts = OutputOptions(formats=("ply", "obj", "npz"), points=40, sampling="fps")
    stem = PurePosixPath("sub/chair")
    side = write_outputs(tmp_path, stem, prep, res, opts, rec.info, rec.device)
    paths = output_paths(tmp_path, stem, opts.formats)
    assert is_complete(tmp_path, stem, opts.formats)
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == sorted(p.name for p in all_paths(paths))
    full = load_cloud(paths["cloud"]["npz"])
    assert full.shape == (40, 3)
    assert all(any(np.allclose(q, r) for r in res.points) for q in full)  # a subset, no new points
    np.testing.assert_allclose(load_cloud(paths["cloud"]["ply"]), full, atol=1e-6)
    np.testing.assert_allclose(load_cloud(paths["partial"]["npz"]), res.partial)
    depth, valid = load_depth_png(paths["depth"])
    np.testing.assert_array_equal(valid, prep.mask)
    np.testing.assert_allclose(depth[valid], res.center_params.z_c + res.depth_rel[prep.mask], atol=1e-4)
    on_disk = json.loads(paths["sidecar"].read_text())
    assert on_disk == side
    assert side["intrinsics"]["focal_source"] == "default" and side["intrinsics"]["crop"] == prep.K.to_dict()
    assert side["crop"]["box"] == list(prep.crop_box) and side["crop"]["margin"] == 0.1
    assert side["weights"]["sha256"] == rec.info["sha256"] and side["package_version"]
    assert side["points"] == {"count": 40, "predicted": TINY_N, "resample": "fps", "seed": None, "partial_count": int(prep.mask.sum())}
    assert side["outputs"]["cloud"] == {"ply": "sub/chair.ply", "obj": "sub/chair.obj", "npz": "sub/chair.npz"}
    assert set(side["timings_s"]) == {"prepare", "inference", "write"} and side["frame"] == "object"
    preview = np.asarray(Image.open(paths["preview"]))
    assert preview.shape[1] == 4 * 256 + 5 * 2  # input crop + three views


def test_camera_frame_is_the_object_frame_moved_by_the_centre(tmp_path, one):
    rec, prep, res = one
    obj = write_outputs(tmp_path / "o", PurePosixPath("c"), prep, res, OutputOptions(formats=("npz",)), rec.info, "cpu")
    cam = write_outputs(tmp_path / "c", PurePosixPath("c"), prep, res, OutputOptions(formats=("npz",), frame="camera"), rec.info, "cpu")
    offset = np.array(cam["center"]["camera_position"])
    assert offset[2] == pytest.approx(res.center_params.z_c) and obj["frame"] == "object" and cam["frame"] == "camera"
    np.testing.assert_allclose(load_cloud(tmp_path / "c" / "c.npz"), load_cloud(tmp_path / "o" / "c.npz") + offset, atol=1e-12)
    np.testing.assert_allclose(load_cloud(tmp_path / "c" / "c.partial.npz")[:, 2], res.camera_depth()[prep.mask], rtol=1e-6)
    assert "scale" in cam["frame_description"]


def test_failed_write_leaves_nothing(tmp_path, one):
    rec, prep, res = one
    stem = PurePosixPath("x")
    paths = output_paths(tmp_path, stem, ("ply",))
    paths["preview"].mkdir(parents=True)  # a folder where the preview should go: that write fails
    with pytest.raises((OutputWriteError, IsADirectoryError)):
        write_outputs(tmp_path, stem, prep, res, OutputOptions(), rec.info, "cpu")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.preview.png"]  # only the obstacle
    with pytest.raises(ValueError, match="--points 65 exceeds the 64 points"):
        write_outputs(tmp_path, stem, prep, res, OutputOptions(points=65), rec.info, "cpu")
