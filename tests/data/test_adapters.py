"""Real-data adapters on tiny fixture trees written at test time in each data set's real layout.

ShapeNet v1 / v2 (two synsets x 3 models, OBJ via trimesh), Pix3D (pix3d.json + images, masks and
OBJ models; masks ray-cast through a Blender-style camera built independently of the adapter's
formula), and a folder of photos with masks/, *_mask.png, RGBA and EXIF-rotated files.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.ndimage as ndi
import trimesh
from PIL import Image, ImageOps
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.adapters.folder import FolderConfig, FolderDataset
from pc_from_image.data.adapters.meshes import load_part_mesh, normalise_to_unit_sphere
from pc_from_image.data.adapters.pix3d import (
    Pix3DConfig,
    Pix3DDataset,
    check_rotation,
    pix3d_camera_position,
    pix3d_intrinsics,
    pix3d_to_camera,
    split_records,
)
from pc_from_image.data.adapters.shapenet import (
    SYNSETS,
    load_shapenet_mesh,
    r2n2_splits,
    r2n2_train_count,
    scan_shapenet,
)
from pc_from_image.data.adapters.shapenet_render import ShapeNetConfig, render_shapenet
from pc_from_image.data.adapters.view_crop import CropConfig
from pc_from_image.data.config import SynthConfig
from pc_from_image.data.dataset import SynthDataset
from pc_from_image.data.format import read_manifest, read_object
from pc_from_image.geometry.crop import mask_bbox
from pc_from_image.io.images import apply_orientation

runner = CliRunner(env={"COLUMNS": "160"})
CHAIR, PLANE = SYNSETS["chair"], SYNSETS["airplane"]


# ------------------------------------------------------------------ design meshes (canonical frame)


def design_parts(k: int) -> list[trimesh.Trimesh]:
    """An asymmetric object in OUR canonical frame (+y up, front +z): body, a nose towards +z,
    a mast on the +x side going up. Mirroring or a wrong turn moves the nose or the mast."""
    s = 1.0 + 0.2 * k
    body = trimesh.creation.box(extents=(0.6 * s, 0.3, 0.4))
    nose = trimesh.creation.box(extents=(0.1, 0.1, 0.4)).apply_translation((0.0, 0.0, 0.4))
    mast = trimesh.creation.box(extents=(0.06, 0.5, 0.06)).apply_translation((0.22 * s, 0.4, -0.1))
    return [body, nose, mast]


def write_obj(path: Path, parts: list[trimesh.Trimesh], to_file: np.ndarray, offset=(0.0, 0.0, 0.0)) -> None:
    """Write parts (canonical frame) into an OBJ in a file frame: v_file = to_file @ v + offset; one material each."""
    path.parent.mkdir(parents=True, exist_ok=True)
    geoms = {}
    for i, p in enumerate(parts):
        g = p.copy()
        g.apply_transform(to_file)
        g.apply_translation(offset)
        g.visual = trimesh.visual.TextureVisuals(
            material=trimesh.visual.material.SimpleMaterial(diffuse=[60 * i + 40, 100, 200 - 50 * i, 255])
        )
        geoms[f"part{i}"] = g
    trimesh.Scene(geoms).export(path)


def to_file_frame(version: str) -> np.ndarray:
    """Canonical -> ShapeNet file frame, from the READMEs: v1 front +X, v2 front -Z (both +Y up).
    Built with trimesh's axis-angle rotations, independently of the adapter's matrices."""
    angle = math.pi / 2 if version == "v1" else math.pi  # +z -> +x is +90 deg about y; +z -> -z is 180
    return trimesh.transformations.rotation_matrix(angle, [0, 1, 0])


def normalised_design(k: int) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(design_parts(k))
    from pc_from_image.data.shapes.bounding_sphere import normalise_vertices

    v, _, _ = normalise_vertices(mesh.vertices)
    return trimesh.Trimesh(v, mesh.faces, process=False)


def surface_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Exact distance of each point (P, 3) to a small mesh: brute force over every (point, triangle) pair."""
    tri = np.asarray(mesh.triangles)
    pts = np.asarray(points, dtype=np.float64)
    pi, fi = np.meshgrid(np.arange(len(pts)), np.arange(len(tri)), indexing="ij")
    closest = trimesh.triangles.closest_point(tri[fi.ravel()], pts[pi.ravel()])
    return np.linalg.norm(closest - pts[pi.ravel()], axis=1).reshape(len(pts), len(tri)).min(axis=1)


MODEL_IDS = {CHAIR: ["c3f1", "a07e", "b9d2"], PLANE: ["ff10", "0a2b", "7c3d"]}


def make_shapenet_tree(root: Path, version: str) -> Path:
    to_file = to_file_frame(version)
    for synset, ids in MODEL_IDS.items():
        for k, mid in enumerate(ids):
            rel = "model.obj" if version == "v1" else "models/model_normalized.obj"
            write_obj(root / synset / mid / rel, design_parts(k), to_file, offset=(0.1 * k, -0.05, 0.02))
    (root / "taxonomy.json").write_text("[]")  # v2 ships one; it must be ignored
    return root


@pytest.fixture(scope="module")
def shapenet_trees(tmp_path_factory):
    base = tmp_path_factory.mktemp("shapenet")
    return {v: make_shapenet_tree(base / f"ShapeNetCore.{v}", v) for v in ("v1", "v2")}


# ------------------------------------------------------------------ meshes


def test_part_mesh_ids_follow_material_groups(tmp_path):
    parts = design_parts(0)
    write_obj(tmp_path / "m.obj", parts, np.eye(4))
    pm = load_part_mesh(tmp_path / "m.obj", "material")
    assert len(pm.part_names) == 3
    assert sorted(np.bincount(pm.part_ids).tolist()) == sorted(len(p.faces) for p in parts)
    # the same faces as trimesh's own concatenation
    flat = trimesh.load(tmp_path / "m.obj", force="mesh")
    assert len(pm.mesh.faces) == len(flat.faces)
    assert np.isclose(pm.mesh.area, flat.area)
    single = load_part_mesh(tmp_path / "m.obj", "none")
    assert single.part_names == ["mesh"] and not single.part_ids.any()
    with pytest.raises(ValueError, match="part_split"):
        load_part_mesh(tmp_path / "m.obj", "faces")
    with pytest.raises(FileNotFoundError):
        load_part_mesh(tmp_path / "nope.obj")


def test_unreferenced_vertices_do_not_widen_the_sphere(tmp_path):
    box = trimesh.creation.box(extents=(1, 1, 1))
    lines = [f"v {x} {y} {z}" for x, y, z in box.vertices] + ["v 50 50 50"]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in box.faces]
    (tmp_path / "b.obj").write_text("\n".join(lines) + "\n")
    mesh, centre, radius = normalise_to_unit_sphere(load_part_mesh(tmp_path / "b.obj"))
    assert np.isclose(radius, math.sqrt(3) / 2) and np.allclose(centre, 0, atol=1e-12)
    assert np.isclose(np.linalg.norm(mesh.mesh.vertices, axis=1).max(), 1.0)


# ------------------------------------------------------------------ ShapeNet


def test_r2n2_split_rule_truncates():
    assert [r2n2_train_count(n) for n in (0, 1, 3, 4, 5, 7, 10, 9)] == [0, 0, 2, 3, 4, 5, 8, 7]  # int(0.8 n), not round
    ids = ["d", "b", "a", "e", "c", "g", "f"]
    sp = r2n2_splits(ids)
    assert [m for m in sorted(ids) if sp[m] == "train"] == ["a", "b", "c", "d", "e"]
    assert [m for m in sorted(ids) if sp[m] == "test"] == ["f", "g"]
    with pytest.raises(ValueError):
        r2n2_splits(["a", "a"])


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_scan_finds_models_splits_and_version(shapenet_trees, version):
    tree = scan_shapenet(shapenet_trees[version])
    assert tree.version == version
    assert tree.categories == ("airplane", "chair")
    for synset, ids in MODEL_IDS.items():
        ms = [m for m in tree.models if m.synset == synset]
        assert [m.model_id for m in ms] == sorted(ids)
        assert [m.index for m in ms] == [0, 1, 2]
        assert [m.split for m in ms] == ["train", "train", "test"]
        assert all(m.exists for m in ms)
    other = "v2" if version == "v1" else "v1"
    assert not scan_shapenet(shapenet_trees[version], version=other).present()


def test_scan_missing_obj_keeps_split_position(tmp_path):
    to_file = to_file_frame("v1")
    ids = [f"{i:02d}" for i in range(6)]
    for mid in ids:
        if mid != "02":
            write_obj(tmp_path / CHAIR / mid / "model.obj", design_parts(0)[:1], to_file)
        else:
            (tmp_path / CHAIR / mid).mkdir(parents=True)
    (tmp_path / CHAIR / ".hidden").mkdir()
    tree = scan_shapenet(tmp_path, categories=["chair"])
    assert [m.model_id for m in tree.models] == ids  # hidden folder ignored
    assert [m.split for m in tree.models] == ["train"] * 4 + ["test"] * 2
    assert [m.model_id for m in tree.missing()] == ["02"]
    with pytest.raises(FileNotFoundError, match="airplane"):
        scan_shapenet(tmp_path, categories=["chair", "airplane"])
    with pytest.raises(ValueError, match="unknown categories"):
        scan_shapenet(tmp_path, categories=["sofa-bed"])


def test_mixed_layouts_are_refused(tmp_path):
    write_obj(tmp_path / CHAIR / "a" / "model.obj", design_parts(0), np.eye(4))
    write_obj(tmp_path / CHAIR / "b" / "models" / "model_normalized.obj", design_parts(0), np.eye(4))
    with pytest.raises(ValueError, match="mixes"):
        scan_shapenet(tmp_path)
    assert scan_shapenet(tmp_path, version="v2").present()[0].model_id == "b"


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_shapenet_mesh_lands_in_canonical_frame(shapenet_trees, version):
    tree = scan_shapenet(shapenet_trees[version])
    for m in tree.models:
        k = MODEL_IDS[m.synset].index(m.model_id)
        mesh, centre, radius = load_shapenet_mesh(m.path, version)
        ref = normalised_design(k)
        # same faces in the same order (one material each, parts sorted by name), vertices equal
        got, want = mesh.mesh.vertices, ref.vertices
        got, want = got[np.lexsort(np.round(got, 6).T)], want[np.lexsort(np.round(want, 6).T)]
        assert got.shape == want.shape and np.allclose(got, want, atol=1e-6)
        assert np.isclose(np.linalg.norm(mesh.mesh.vertices, axis=1).max(), 1.0)
        # the nose (front) has the largest z, the mast (+x side) the largest y
        top = mesh.mesh.vertices[np.argmax(mesh.mesh.vertices[:, 1])]
        front = mesh.mesh.vertices[np.argmax(mesh.mesh.vertices[:, 2])]
        assert top[0] > front[0] + 0.15  # the mast stands on the +x side of the nose
        assert len(mesh.part_names) == 3


def test_pcfi_render_v1_is_readable_by_synth_dataset(shapenet_trees, tmp_path):
    out = tmp_path / "rendered"
    args = ["render", "--shapenet", str(shapenet_trees["v1"]), "--out", str(out), "--split", "r2n2",
            "--views", "2", "--size", "32", "--seed", "3"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    manifest = read_manifest(out)
    assert manifest["status"] == "complete"
    assert manifest["source"]["version"] == "v1" and manifest["source"]["split_rule"] == "r2n2"
    assert manifest["counts"]["per_split"] == {"train": 4, "val": 0, "test": 2}
    for e in manifest["objects"]:
        ids = sorted(MODEL_IDS[SYNSETS[e["category"]]])
        assert e["model_id"] == ids[e["index"]] and e["synset"] == SYNSETS[e["category"]]
        assert e["split"] == ("test" if e["index"] == 2 else "train")
    train, test = SynthDataset(out, "train"), SynthDataset(out, "test")
    assert len(train) == 4 * 2 and len(test) == 2 * 2
    assert set(train.category_names) >= {"airplane", "chair"} and len(train.category_names) == 13
    item = test[0]
    assert item["image"].shape == (3, 32, 32) and item["mask"].any()
    rec = read_object(out / test.objects[0]["file"])
    assert rec.variant["model_id"] == sorted(MODEL_IDS[SYNSETS[rec.category]])[2]
    # GT samples lie on the canonical design (front +z): distance to the reference surface ~ 0
    ref = normalised_design(MODEL_IDS[SYNSETS[rec.category]].index(rec.variant["model_id"]))
    dist = surface_distance(ref, rec.points[:500].astype(np.float64))
    assert dist.max() < 1e-5
    # resume: nothing left to do; other settings are refused
    res = runner.invoke(app, args)
    assert res.exit_code == 0 and "0 / 6" in res.output
    res = runner.invoke(app, args + ["--part-split", "none"])
    assert res.exit_code == 2 and "part_split" in res.output


def test_render_v2_function_and_categories(shapenet_trees, tmp_path):
    import dataclasses

    base = SynthConfig()
    cfg = SynthConfig(seed=1, size=24, categories=("chair",), camera=dataclasses.replace(base.camera, views=1))
    summary = render_shapenet(shapenet_trees["v2"], tmp_path / "v2", cfg)
    assert summary.version == "v2" and summary.written == 3 and not summary.failed
    assert summary.split_counts == {"train": 2, "val": 0, "test": 1}
    rec = read_object(tmp_path / "v2" / read_manifest(tmp_path / "v2")["objects"][0]["file"])
    ref = normalised_design(MODEL_IDS[CHAIR].index(rec.variant["model_id"]))
    dist = surface_distance(ref, rec.points[:300].astype(np.float64))
    assert dist.max() < 1e-5


def test_render_refuses_foreign_or_changed_outputs(tmp_path):
    import dataclasses

    from pc_from_image.data.format import write_manifest
    from pc_from_image.data.synth import build_manifest

    base = SynthConfig()
    cfg = SynthConfig(size=16, camera=dataclasses.replace(base.camera, views=1))
    tree = tmp_path / "tree"
    for mid in ("a", "b"):
        write_obj(tree / CHAIR / mid / "model.obj", design_parts(0), np.eye(4))
    procedural = tmp_path / "procedural"
    write_manifest(procedural, build_manifest(procedural, cfg, ("chair",), ("chair",), "complete"))
    with pytest.raises(ValueError, match="not rendered from ShapeNet"):
        render_shapenet(tree, procedural, cfg)
    out = tmp_path / "out"
    assert render_shapenet(tree, out, cfg).written == 2
    write_obj(tree / CHAIR / "0" / "model.obj", design_parts(0), np.eye(4))  # shifts every index
    with pytest.raises(ValueError, match="other model folders"):
        render_shapenet(tree, out, cfg)
    with pytest.raises(ValueError, match="no v2 model file"):
        render_shapenet(tree, tmp_path / "o2", cfg, ShapeNetConfig(version="v2"))
    assert not (tmp_path / "o2").exists()


def test_render_cli_errors(tmp_path):
    res = runner.invoke(app, ["render", "--shapenet", str(tmp_path / "none"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "no such ShapeNet folder" in res.output
    res = runner.invoke(app, ["render", "--shapenet", str(tmp_path), "--out", str(tmp_path / "o"), "--split", "hash"])
    assert res.exit_code == 2 and "split" in res.output
    res = runner.invoke(app, ["render", "--shapenet", str(tmp_path), "--out", str(tmp_path / "o"), "--categories", "bed"])
    assert res.exit_code == 2 and "unknown bed" in res.output


# ------------------------------------------------------------------ Pix3D


def chair_model(k: int) -> trimesh.Trimesh:
    """A chair in metres, +y up: seat, back (at -z), four legs; k varies the proportions."""
    w = 0.45 + 0.05 * k
    parts = [trimesh.creation.box(extents=(w, 0.05, 0.45)).apply_translation((0, 0.45, 0))]
    parts.append(trimesh.creation.box(extents=(w, 0.5, 0.04)).apply_translation((0, 0.72, -0.2)))
    for sx in (-1, 1):
        for sz in (-1, 1):
            parts.append(trimesh.creation.box(extents=(0.06, 0.45, 0.06)).apply_translation((sx * (w / 2 - 0.03), 0.225, sz * 0.2)))
    return trimesh.util.concatenate(parts)


def blender_mask(model: trimesh.Trimesh, rot: np.ndarray, trans: np.ndarray, focal_mm: float, w: int, h: int) -> np.ndarray:
    """Silhouette as Pix3D's demo.py renders it, built from Blender's definitions only:

    object world matrix = Translation(trans) @ rot; camera at the origin with Euler XYZ (0, pi, 0);
    a Blender camera looks down its local -Z with local +Y up; sensor_fit HORIZONTAL, 32 mm:
    the half-width of the image plane at unit distance is 16 / focal_mm; rows from the top.
    """
    world = model.copy()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rot, trans
    world.apply_transform(T)
    cam_rot = trimesh.transformations.euler_matrix(0.0, math.pi, 0.0, "sxyz")[:3, :3]
    half_w = 16.0 / focal_mm
    half_h = half_w * h / w
    i, j = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    x_ndc = 2.0 * i / w - 1.0
    y_ndc = 1.0 - 2.0 * j / h
    local = np.stack([x_ndc * half_w, y_ndc * half_h, -np.ones_like(x_ndc)], axis=-1).reshape(-1, 3)
    dirs = local @ cam_rot.T
    hit = world.ray.intersects_any(np.zeros_like(dirs), dirs)
    return hit.reshape(h, w)


PIX3D_RECORDS = [  # (category, model k, yaw deg, pitch deg, trans, focal mm, (W, H), image ext)
    ("chair", 0, 30.0, 15.0, (0.05, -0.5, 2.8), 40.0, (320, 240), "png"),
    ("chair", 1, -60.0, 20.0, (-0.1, -0.45, 3.0), 50.0, (240, 320), "jpg"),  # portrait
    ("table", 2, 10.0, 10.0, (0.0, -0.4, 3.0), 35.0, (320, 240), "png"),
    ("chair", 0, 160.0, 5.0, (0.0, -0.55, 2.6), 35.0, (320, 240), "png"),
    ("chair", 1, 95.0, 25.0, (0.15, -0.4, 2.8), 45.0, (256, 256), "jpg"),
    ("chair", 0, -120.0, 30.0, (0.0, -0.5, 3.2), 60.0, (192, 320), "png"),  # portrait
]


def pose(yaw: float, pitch: float) -> np.ndarray:
    """Rotation with which the model faces the camera: Pix3D rot_mat (model -> Blender world)."""
    ry = trimesh.transformations.rotation_matrix(math.radians(yaw), [0, 1, 0])[:3, :3]
    rx = trimesh.transformations.rotation_matrix(math.radians(pitch), [1, 0, 0])[:3, :3]
    return rx @ ry


def make_pix3d(root: Path) -> Path:
    rng = np.random.default_rng(0)
    records = []
    for n, (cat, k, yaw, pitch, trans, fmm, (w, h), ext) in enumerate(PIX3D_RECORDS):
        model_rel = f"model/{cat}/IKEA_TEST_{k}/model.obj"
        model = chair_model(k)
        (root / model_rel).parent.mkdir(parents=True, exist_ok=True)
        model.export(root / model_rel)
        rot = pose(yaw, pitch)
        t = np.asarray(trans, float)
        mask = blender_mask(model, rot, t, fmm, w, h)
        img = np.empty((h, w, 3), np.uint8)
        img[:] = rng.integers(0, 90, size=(h, w, 3))
        img[mask] = (220, 180, 40)
        img_rel, mask_rel = f"img/{cat}/{n:04d}.{ext}", f"mask/{cat}/{n:04d}.png"
        for rel in (img_rel, mask_rel):
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(img).save(root / img_rel, **({"quality": 95} if ext == "jpg" else {}))
        Image.fromarray(mask.astype(np.uint8) * 255).save(root / mask_rel)
        x0, y0, x1, y1 = mask_bbox(mask)
        records.append({
            "img": img_rel, "category": cat, "img_size": [w, h], "2d_keypoints": [], "mask": mask_rel,
            "img_source": "self", "model": model_rel, "model_raw": model_rel.replace("model.obj", "model_raw.obj"),
            "model_source": "IKEA", "3d_keypoints": model_rel.replace("model.obj", "3d_keypoints.txt"),
            "voxel": model_rel.replace("model.obj", "voxel.mat"), "rot_mat": rot.tolist(), "trans_mat": t.tolist(),
            "focal_length": fmm, "cam_position": pix3d_camera_position(rot, t).tolist(), "inplane_rotation": 0.0,
            "truncated": False, "occluded": False, "slightly_occluded": False, "bbox": [x0, y0, x1 - 1, y1 - 1],
        })
    (root / "pix3d.json").write_text(json.dumps(records))
    return root


@pytest.fixture(scope="module")
def pix3d_root(tmp_path_factory):
    return make_pix3d(tmp_path_factory.mktemp("pix3d"))


def small_cfg(**kw) -> Pix3DConfig:
    return Pix3DConfig(**{"train_count": 3, "crop": CropConfig(size=48), "n_points": 1024, **kw})


def test_pix3d_split_in_json_order(pix3d_root):
    records = json.loads((pix3d_root / "pix3d.json").read_text())
    assert split_records(records, "chair", 3) == {"train": [0, 1, 3], "test": [4, 5]}
    assert split_records(records, "chair", 3, test_count=1) == {"train": [0, 1, 3], "test": [5]}
    assert split_records(records, "table", 0) == {"train": [], "test": [2]}
    with pytest.raises(ValueError, match="fewer than train_count"):
        split_records(records, "chair", 6)
    with pytest.raises(ValueError, match="test_count"):
        split_records(records, "chair", 3, test_count=3)
    train = Pix3DDataset(pix3d_root, "train", config=small_cfg())
    test = Pix3DDataset(pix3d_root, "test", config=small_cfg())
    assert (len(train), len(test)) == (3, 2)
    assert [r["img"] for r in test.records] == ["img/chair/0004.jpg", "img/chair/0005.png"]
    assert Pix3DConfig().train_count == 3000 and Pix3DConfig().test_count is None  # the paper's 3000 / rest
    with pytest.raises(ValueError, match="split"):
        Pix3DDataset(pix3d_root, "val", config=small_cfg())


def test_pix3d_projection_matches_mask(pix3d_root):
    """The adapter's camera (diag(-1,-1,1)(R v + t), f = f_mm W / 32) reproduces the Blender-style silhouettes."""
    records = json.loads((pix3d_root / "pix3d.json").read_text())
    for split in ("train", "test"):
        ds = Pix3DDataset(pix3d_root, split, config=small_cfg())
        for i in range(len(ds)):
            rec, rgb, mask, K = ds.load_view(i)
            model = trimesh.load(pix3d_root / rec["model"], force="mesh")
            pts = trimesh.sample.sample_surface(model, 4000, seed=i)[0]
            for p in (pts, model.vertices):
                cam = pix3d_to_camera(p, rec["rot_mat"], rec["trans_mat"])
                assert (cam[:, 2] > 0).all()
                u = K.fx * cam[:, 0] / cam[:, 2] + K.cx
                v = K.fy * cam[:, 1] / cam[:, 2] + K.cy
                if p is pts:
                    ui, vi = np.floor(u).astype(int), np.floor(v).astype(int)
                    ok = (ui >= 0) & (ui < K.width) & (vi >= 0) & (vi < K.height)
                    inside = np.zeros(len(u), bool)
                    inside[ok] = mask[vi[ok], ui[ok]]
                    assert inside.mean() >= 0.95, (rec["img"], inside.mean())
            x0, y0, x1, y1 = mask_bbox(mask)
            assert np.allclose([u.min(), v.min(), u.max(), v.max()], [x0, y0, x1, y1], atol=2.0), rec["img"]
            assert records[ds.indices[i]]["bbox"] == [x0, y0, x1 - 1, y1 - 1]


def test_pix3d_sensor_fit_matters_for_portrait(pix3d_root):
    ds = Pix3DDataset(pix3d_root, "train", config=small_cfg(sensor_fit="auto"))
    rec, _, mask, K = ds.load_view(1)  # the 240 x 320 portrait record
    assert K.fx == pytest.approx(50.0 * 320 / 32)
    assert pix3d_intrinsics(50.0, 240, 320).fx == pytest.approx(50.0 * 240 / 32)
    cam = pix3d_to_camera(trimesh.load(pix3d_root / rec["model"], force="mesh").vertices, rec["rot_mat"], rec["trans_mat"])
    u = K.fx * cam[:, 0] / cam[:, 2] + K.cx
    x0, _, x1, _ = mask_bbox(mask)
    assert max(abs(u.min() - x0), abs(u.max() - x1)) > 2.0  # the fixture follows demo.py's HORIZONTAL fit


def test_pix3d_items_in_view_object_frame(pix3d_root):
    S = 96  # enlarging crops keep the thin legs (a shrunk nearest-resampled mask loses sub-pixel parts)
    ds = Pix3DDataset(pix3d_root, "test", config=small_cfg(crop=CropConfig(size=S)))
    for i in range(len(ds)):
        item = ds[i]
        assert item["image"].shape == (3, S, S) and item["mask"].shape == (1, S, S) and bool(item["has_gt"])
        pts = item["points"].double().numpy()
        assert np.linalg.norm(pts, axis=1).max() <= 1.0 + 1e-6  # unit bounding ball at the origin
        fx, fy, cx, cy = item["K"].double().numpy()
        cam = pts + item["center"].double().numpy()
        u, v = fx * cam[:, 0] / cam[:, 2] + cx, fy * cam[:, 1] / cam[:, 2] + cy
        ui, vi = np.floor(u).astype(int), np.floor(v).astype(int)
        ok = (ui >= 0) & (ui < S) & (vi >= 0) & (vi < S)
        m = item["mask"][0].numpy()
        inside = np.zeros(len(u), bool)
        inside[ok] = m[vi[ok], ui[ok]]
        near = np.zeros(len(u), bool)  # pixel-centre rasterised masks miss partly covered border pixels
        near[ok] = ndi.binary_dilation(m)[vi[ok], ui[ok]]
        assert inside.mean() >= 0.9 and near.mean() >= 0.99
        x0, y0, x1, y1 = mask_bbox(m)
        assert np.allclose([u.min(), v.min(), u.max(), v.max()], [x0, y0, x1, y1], atol=2.0)
        uc, vc, zc = item["center_uvz"].double().numpy()
        c = item["center"].double().numpy()
        assert np.allclose([uc, vc, zc], [fx * c[0] / c[2] + cx, fy * c[1] / c[2] + cy, c[2]], rtol=1e-5)
        # rendered depth: back-projected pixels lie on the posed, normalised model; silhouette ~ the mask
        d = item["depth"][0].double().numpy()
        hit = d > 0
        iou = (hit & m).sum() / (hit | m).sum()
        assert iou > 0.8
        jj, ii = np.nonzero(hit)
        X = np.stack([(ii + 0.5 - cx) / fx * d[hit], (jj + 0.5 - cy) / fy * d[hit], d[hit]], axis=1) - c
        rec = ds.records[i]
        model = trimesh.load(pix3d_root / rec["model"], force="mesh")
        posed = pix3d_to_camera(model.vertices, rec["rot_mat"], rec["trans_mat"])
        ball_c = pix3d_to_camera(ds._model(pix3d_root / rec["model"]).centre[None], rec["rot_mat"], rec["trans_mat"])[0]
        r = ds._model(pix3d_root / rec["model"]).radius
        ref = trimesh.Trimesh((posed - ball_c) / r, model.faces, process=False)
        dist = surface_distance(ref, X[:400])
        assert dist.max() < 1e-4
        dist = surface_distance(ref, pts[:400])
        assert dist.max() < 1e-5


def test_pix3d_missing_models(pix3d_root, tmp_path):
    root = tmp_path / "pix3d"
    root.mkdir()
    for d in ("img", "mask", "model"):
        (root / d).symlink_to(pix3d_root / d)
    records = json.loads((pix3d_root / "pix3d.json").read_text())
    records[4]["model"] = "model/chair/GONE/model.obj"
    (root / "pix3d.json").write_text(json.dumps(records))
    with pytest.raises(FileNotFoundError, match="GONE"):
        Pix3DDataset(root, "test", config=small_cfg())
    assert len(Pix3DDataset(root, "test", config=small_cfg(missing_model="skip"))) == 1
    keep = Pix3DDataset(root, "test", config=small_cfg(missing_model="keep"))
    item = keep[0]
    assert not bool(item["has_gt"]) and not item["points"].any() and item["mask"].any()
    assert bool(keep[1]["has_gt"])


def test_pix3d_validation(pix3d_root, tmp_path):
    with pytest.raises(ValueError, match="not a rotation"):
        check_rotation(np.diag([1.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match="not a rotation"):
        check_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(FileNotFoundError, match="pix3d.json"):
        Pix3DDataset(tmp_path, "train")
    with pytest.raises(ValueError, match="sensor_fit"):
        Pix3DConfig(sensor_fit="vertical")
    (tmp_path / "pix3d.json").write_text(json.dumps([{"img": "x.png"}]))
    with pytest.raises(ValueError, match="lacks"):
        Pix3DDataset(tmp_path, "train")


# ------------------------------------------------------------------ folder


RED, BLUE = (200, 30, 30), (20, 40, 200)


def l_mask(w: int, h: int) -> np.ndarray:
    """An L shape (no symmetry: any wrong flip or turn moves it)."""
    m = np.zeros((h, w), bool)
    m[h // 5: h - h // 5, w // 5: w // 5 + w // 6] = True
    m[h - h // 5 - h // 8: h - h // 5, w // 5: w - w // 4] = True
    return m


def photo(mask: np.ndarray) -> Image.Image:
    img = np.empty(mask.shape + (3,), np.uint8)
    img[:] = BLUE
    img[mask] = RED
    return Image.fromarray(img)


def with_exif(img: Image.Image, orientation: int | None = None, focal35: int | None = None) -> Image.Image:
    ex = Image.Exif()
    if orientation:
        ex[0x0112] = orientation
    if focal35:
        ex.get_ifd(0x8769)[0xA405] = focal35
    img.info["exif"] = ex.tobytes()
    return img


def save(img: Image.Image, path: Path, **kw) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    exif = img.info.get("exif")
    img.save(path, **({"exif": exif} if exif else {}), **kw)


@pytest.fixture()
def folder(tmp_path):
    m = l_mask(40, 30)
    save(photo(m), tmp_path / "a.jpg", quality=95, subsampling=0)
    save(Image.fromarray(m.astype(np.uint8) * 255), tmp_path / "masks" / "a.png")
    save(photo(m), tmp_path / "sub" / "b.png")
    save(Image.fromarray(m.astype(np.uint8) * 255), tmp_path / "sub" / "b_mask.png")
    rgba = np.concatenate([np.asarray(photo(m)), (m * 255).astype(np.uint8)[..., None]], axis=2)
    save(Image.fromarray(rgba, "RGBA"), tmp_path / "sub" / "deep" / "c.png")
    # EXIF orientation 6, mask in the STORED grid; f35 = 28 mm
    save(with_exif(photo(m), 6, 28), tmp_path / "e.png")
    save(Image.fromarray(m.astype(np.uint8) * 255), tmp_path / "masks" / "e.png")
    # EXIF orientation 8, mask in the DISPLAYED (upright) grid
    save(with_exif(photo(m), 8), tmp_path / "f.png")
    upright = ImageOps.exif_transpose(with_exif(Image.fromarray(m.astype(np.uint8) * 255), 8))
    save(upright, tmp_path / "f_mask.png")
    # EXIF orientation 3 (same size), mask in the stored grid: "auto" applies the photo's turn to it
    save(with_exif(photo(m), 3), tmp_path / "g.png")
    save(Image.fromarray(m.astype(np.uint8) * 255), tmp_path / "g_mask.png")
    return tmp_path


def test_apply_orientation_matches_pillow_on_files(tmp_path):
    base = Image.fromarray(np.arange(12, dtype=np.uint8).reshape(3, 4) * 20)
    for o in range(1, 9):
        save(with_exif(base.copy(), o), tmp_path / f"o{o}.png")
        with Image.open(tmp_path / f"o{o}.png") as im:
            ref = np.asarray(ImageOps.exif_transpose(im))
        assert np.array_equal(np.asarray(apply_orientation(base, o)), ref), o


def test_folder_requires_masks_and_lists_the_unmasked(folder):
    save(photo(l_mask(40, 30)), folder / "nomask.jpg")
    with pytest.raises(ValueError, match="nomask.jpg.*add a mask for each, move them out of the folder, or pass --mask auto") as err:
        FolderDataset(folder)
    assert "FolderConfig" not in str(err.value) and "missing_mask" not in str(err.value)  # no knob a command-line user cannot set
    with pytest.warns(UserWarning, match="nomask.jpg"):
        ds = FolderDataset(folder, FolderConfig(missing_mask="skip"))
    assert [e.image.relative_to(folder).as_posix() for e in ds.entries] == [
        "a.jpg", "e.png", "f.png", "g.png", "sub/b.png", "sub/deep/c.png"]
    assert [e.mask is None for e in ds.entries] == [False, False, False, False, False, True]
    with pytest.warns(UserWarning, match="nomask.jpg"):
        flat = FolderDataset(folder, FolderConfig(missing_mask="skip", recursive=False))
    assert len(flat) == 4


def test_folder_masks_align_with_upright_photos(folder):
    ds = FolderDataset(folder)
    for i, entry in enumerate(ds.entries):
        rgb, mask, K, source = ds.load_view(i)
        name = entry.image.name
        assert mask.shape == rgb.shape[:2] == (K.height, K.width)
        assert (K.width, K.height) == ((30, 40) if name in ("e.png", "f.png") else (40, 30))
        red = (np.abs(rgb.astype(int) - RED).max(axis=2) < 40)
        assert (red == mask).mean() > (0.97 if name == "a.jpg" else 0.9999), name
        if name == "e.png":
            assert source == "exif:35mm" and K.fx == pytest.approx(28 * math.hypot(30, 40) / math.hypot(36, 24))
        else:
            assert source == "default" and K.fx == pytest.approx(1.2 * 40)
    item = ds[1]
    assert item["image"].shape == (3, 128, 128) and item["mask"].shape == (1, 128, 128)
    assert item["focal_source"] == "exif:35mm" and item["path"] == "e.png"
    x0, y0, size = item["crop_box"].tolist()
    bx0, by0, bx1, by1 = mask_bbox(ds.load_view(1)[1])
    assert x0 <= bx0 and y0 <= by0 and x0 + size >= bx1 and y0 + size >= by1
    assert float(item["K"][0]) == pytest.approx(float(item["K_full"][0]) * 128 / size)
    # g's mask is in the stored grid: read as already upright (not turned like g) it misses the object
    rgb = ds.load_view(3)[0]
    with Image.open(folder / "g_mask.png") as raw:
        unturned = np.asarray(raw) > 0
    assert ((np.abs(rgb.astype(int) - RED).max(axis=2) < 40) == unturned).mean() < 0.95


def test_folder_items_are_what_reconstruct_prepares(folder):
    """FolderDataset delegates to preprocess.prepare: same pixels, mask, K; io.images mask rules."""
    from pc_from_image.preprocess.prepare import FocalOptions, Preprocessing, prepare

    pre = Preprocessing(32, (0.5, 0.4, 0.3), (0.2, 0.25, 0.3), margin=0.1)
    ds = FolderDataset(folder, FolderConfig(preprocessing=pre, fov_deg=50.0))
    for i in (0, 2, 5):  # JPEG + masks/, EXIF-rotated PNG, RGBA
        item, entry = ds[i], ds.entries[i]
        ref = prepare(entry.image, entry.mask, FocalOptions(fov_deg=50.0), pre)
        assert np.array_equal(item["image"].numpy(), ref.image) and np.array_equal(item["mask"][0].numpy(), ref.mask)
        assert np.array_equal(item["K"].numpy(), ref.K.as_vector().astype(np.float32))
        assert tuple(item["crop_box"].tolist()) == ref.crop_box and item["focal_source"] == ref.focal.source
    # the documented io.images rule for lossless mask files: grey > 0 is object (an anti-aliased edge counts)
    m = np.asarray(Image.open(folder / "masks" / "a.png")).copy()
    m[0, 0] = 64
    save(Image.fromarray(m), folder / "masks" / "a.png")
    assert ds.load_view(0)[1][0, 0]


def test_folder_overrides_and_errors(folder, tmp_path):
    ds = FolderDataset(folder, FolderConfig(focal_px=77.0))
    assert ds.load_view(1)[2].fx == 77.0 and ds.load_view(1)[3] == "pixels"
    with pytest.raises(ValueError, match="together"):
        FolderConfig(focal_mm=30.0)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="no photo with a mask"):
        FolderDataset(empty)
    save(Image.fromarray(np.zeros((30, 40), np.uint8)), folder / "masks" / "a.png")
    with pytest.raises(ValueError, match="empty"):
        FolderDataset(folder)[0]
    shutil.copy(folder / "f_mask.png", folder / "masks" / "a.png")  # 30 x 40 mask for a 40 x 30 photo
    with pytest.raises(ValueError, match="mask is 30x40"):
        FolderDataset(folder)[0]
