"""pcfi synth: determinism, resume, object-level splits, failures, CLI and preview."""

from __future__ import annotations

import dataclasses
import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import trimesh

from pc_from_image.data.config import SynthConfig
from pc_from_image.data.format import object_relpath, read_manifest, read_object
from pc_from_image.data.preview import colorize_depth, contact_sheet
from pc_from_image.data.synth import render_object, synthesize

NAMES = ("box", "ball", "broken")


def toy_shape(category: str, index: int, seed: int):
    """Module level, so spawned worker processes can unpickle it."""
    if category == "broken":
        raise RuntimeError("this generator always fails")
    rng = np.random.default_rng([seed, NAMES.index(category), index])
    if category == "box":
        mesh = trimesh.creation.box(extents=rng.uniform(0.5, 1.0, 3))
    else:
        mesh = trimesh.creation.icosphere(2, radius=rng.uniform(0.5, 1.0))
    mesh.apply_scale(1.0 / np.linalg.norm(mesh.vertices, axis=1).max())
    return SimpleNamespace(mesh=mesh, part_ids=np.zeros(len(mesh.faces), np.int64), part_names=("body",), variant={})


def small_cfg(**kw) -> SynthConfig:
    base = dict(seed=3, size=16, objects_per_category=2, categories=("box", "ball"),
                camera=dataclasses.replace(SynthConfig().camera, views=2))
    base.update(kw)
    return SynthConfig(**base)


def run(root, cfg, workers=1):
    return synthesize(root, cfg, workers=workers, shape_fn=toy_shape, category_names=NAMES)


def files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.glob("objects/*/*.npz"))}


def test_same_seed_same_bytes_across_runs_and_worker_counts(tmp_path):
    cfg = small_cfg()
    s1 = run(tmp_path / "a", cfg, workers=1)
    s2 = run(tmp_path / "b", cfg, workers=2)  # a process pool, completion order arbitrary
    assert s1.written == s2.written == 4 and not s1.failed and not s2.failed
    a, b = files(tmp_path / "a"), files(tmp_path / "b")
    assert list(a) == [object_relpath(c, i) for c in ("ball", "box") for i in range(2)]
    assert a == b
    ma, mb = read_manifest(tmp_path / "a"), read_manifest(tmp_path / "b")
    assert ma["objects"] == mb["objects"] and ma["splits"] == mb["splits"]
    run(tmp_path / "c", small_cfg(seed=4))
    assert all(files(tmp_path / "c")[k] != v for k, v in a.items())


def test_render_object_contents():
    cfg = small_cfg(size=24)
    rec = render_object("box", 0, cfg, toy_shape)
    assert rec.rgb.shape == (2, 24, 24, 3) and rec.points.shape == (16384, 3)
    assert rec.mask.any(axis=(1, 2)).all()
    # GT samples lie on the mesh (a box scaled into the unit sphere: one coordinate at +-half extent)
    mesh = toy_shape("box", 0, cfg.seed).mesh
    half = mesh.extents / 2
    on_face = np.isclose(np.abs(rec.points), half[None], atol=1e-6).any(axis=1)
    assert on_face.all()
    # area weighting: each pair of opposite faces gets samples in proportion to its area
    ex, ey, ez = mesh.extents
    areas = np.array([ey * ez, ex * ez, ex * ey])
    counts = np.array([np.isclose(np.abs(rec.points[:, i]), half[i], atol=1e-6).sum() for i in range(3)])
    np.testing.assert_allclose(counts / counts.sum(), areas / areas.sum(), atol=0.02)


def test_resume_skips_finished_objects_and_clears_stale_temps(tmp_path):
    cfg = small_cfg()
    run(tmp_path, cfg)
    victim = tmp_path / object_relpath("box", 1)
    victim.unlink()
    stale = tmp_path / "objects" / "box" / ".box-00001.npz.x1y2z3.tmp.npz"
    stale.write_bytes(b"half an object")
    keep = tmp_path / object_relpath("ball", 0)
    before = keep.stat().st_mtime_ns
    s = run(tmp_path, cfg)
    assert (s.written, s.skipped) == (1, 3)
    assert victim.is_file() and not stale.exists()
    assert keep.stat().st_mtime_ns == before  # untouched
    assert read_manifest(tmp_path)["status"] == "complete"
    # extending the set renders only the new objects; existing ones keep their split
    old = {e["id"]: e["split"] for e in read_manifest(tmp_path)["objects"]}
    s = run(tmp_path, small_cfg(objects_per_category=3))
    assert (s.written, s.skipped) == (2, 4)
    new = {e["id"]: e["split"] for e in read_manifest(tmp_path)["objects"]}
    assert len(new) == 6 and all(new[k] == v for k, v in old.items())


def test_resume_refuses_a_different_config(tmp_path):
    run(tmp_path, small_cfg())
    with pytest.raises(ValueError, match="size"):
        run(tmp_path, small_cfg(size=24))


def test_failures_are_reported_and_mark_the_manifest(tmp_path):
    s = run(tmp_path, small_cfg(categories=("box", "broken")))
    assert s.written == 2 and [oid for oid, _ in s.failed] == ["broken-00000", "broken-00001"]
    assert "always fails" in s.failed[0][1]
    m = read_manifest(tmp_path)
    assert m["status"] == "incomplete" and m["counts"]["objects"] == 2


def test_manifest_contents(tmp_path):
    cfg = small_cfg()
    run(tmp_path, cfg)
    m = read_manifest(tmp_path)
    assert m["seed"] == 3 and m["views_per_object"] == 2 and m["size"] == 16
    assert m["versions"]["format"] == 1 and "package" in m["versions"]
    assert SynthConfig.from_dict(m["config"]) == cfg
    assert m["counts"]["objects"] == 4 and m["counts"]["views"] == 8
    assert sum(m["counts"]["per_split"].values()) == 4
    listed = sorted(e["file"] for e in m["objects"])
    assert listed == sorted(files(tmp_path))
    split_ids = [i for s in ("train", "val", "test") for i in m["splits"][s]]
    assert sorted(split_ids) == sorted(e["id"] for e in m["objects"])  # each object in exactly one split
    json.dumps(m)


def test_unknown_category_and_bad_workers(tmp_path):
    with pytest.raises(ValueError, match="unknown categories"):
        run(tmp_path, small_cfg(categories=("box", "boat")))
    with pytest.raises(ValueError, match="workers"):
        run(tmp_path, small_cfg(), workers=0)


def test_colorize_depth_maps_near_to_the_top_of_the_colormap():
    depth = np.array([[2.0, 3.0], [0.0, 2.5]], np.float32)
    mask = depth > 0
    out = colorize_depth(depth, mask)
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8)[None], cv2.COLORMAP_TURBO)[0, :, ::-1]
    np.testing.assert_array_equal(out[0, 0], lut[255])  # nearest
    np.testing.assert_array_equal(out[0, 1], lut[0])  # farthest
    np.testing.assert_array_equal(out[1, 1], lut[128])  # half way (rounded)
    np.testing.assert_array_equal(out[1, 0], [40, 40, 40])  # off the mask


def test_contact_sheet_layout(tmp_path):
    run(tmp_path, small_cfg())
    sheet = contact_sheet(tmp_path, views=2, tile=20)
    assert sheet.dtype == np.uint8 and sheet.shape[0] == 2 * (20 + 4)  # one row per category
    # the first RGB tile of the first category (box) is that object's view 0, resized
    rec = read_object(tmp_path / object_relpath("box", 0))
    tile = sheet[2:22, 112:132]
    np.testing.assert_array_equal(tile, cv2.resize(rec.rgb[0], (20, 20), interpolation=cv2.INTER_AREA))


def test_cli_synth_with_the_procedural_shapes(tmp_path):
    from typer.testing import CliRunner

    from pc_from_image.cli.app import app

    out = tmp_path / "set"
    args = ["synth", "--out", str(out), "-n", "1", "--views", "2", "--size", "32", "--seed", "2",
            "--categories", "chair,table", "--preview"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    m = read_manifest(out)
    assert m["counts"]["objects"] == 2 and m["categories"] == ["chair", "table"]
    img = cv2.imread(str(out / "preview.png"))
    assert img is not None and img.shape[0] == 2 * (96 + 4)
    res = CliRunner().invoke(app, args)  # resume: nothing left to do
    assert res.exit_code == 0 and "0 / 2" in res.output
    bad = CliRunner().invoke(app, ["synth", "--out", str(out), "--categories", "boat"])
    assert bad.exit_code == 2 and "unknown" in bad.output


def test_with_overrides_sets_nested_fields_and_names_bad_keys():
    from pc_from_image.data.config import SynthConfig, with_overrides

    cfg = with_overrides(SynthConfig(), {"camera.fov_range_deg": [66, 80], "render.texture_probability": 1, "seed": 5})
    assert cfg.camera.fov_range_deg == (66, 80) and cfg.render.texture_probability == 1 and cfg.seed == 5
    assert SynthConfig().camera.fov_range_deg == (48.0, 58.0)  # defaults untouched
    for bad, match in [
        ({"camera.fov": [1, 2]}, "camera has no field 'fov'"),
        ({"lens.x": 1}, "synth config has no field 'lens'"),
        ({"camera": 1}, "names a section"),
        ({"camera.fov_range_deg": 40}, "expected a value like"),
        ({"render.texture_probability": "high"}, "expected a value like"),
        ({"render.texture_probability": 2.0}, "probabilities"),  # the config's own range check
    ]:
        with pytest.raises(ValueError, match=match):
            with_overrides(SynthConfig(), bad)


def test_cli_synth_set_reaches_the_manifest(tmp_path):
    from typer.testing import CliRunner

    from pc_from_image.cli.app import app

    out = tmp_path / "shifted"
    args = ["synth", "--out", str(out), "-n", "1", "--views", "1", "--size", "32", "--categories", "chair",
            "--set", "camera.fov_range_deg=[66,80]", "--set", "render.background_kinds=[\"noise\"]", "--set", "render.background_weights=[1]"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    m = read_manifest(out)
    assert m["config"]["camera"]["fov_range_deg"] == [66, 80] and m["config"]["render"]["background_kinds"] == ["noise"]
    bad = CliRunner().invoke(app, ["synth", "--out", str(tmp_path / "x"), "--set", "camera.zoom=2"])
    assert bad.exit_code == 2 and "camera has no field 'zoom'" in bad.output
