"""Mesh library (pcfi meshes import / render --meshes / mix) on tiny fixtures written by the tests.

A fake unpacked sweethome3d-furniture tree holds one .sh3f zip (OBJ + MTL + PNG texture models
and a catalog), a fake torcs-data tree one AC3D car with a LOD variant (converted only where the
assimp command exists). Nothing is downloaded.
"""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.cameras import make_view
from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.dataset import SynthDataset
from pc_from_image.data.format import read_manifest
from pc_from_image.data.meshlib.assimp import find_assimp
from pc_from_image.data.meshlib.categories import map_catalog_name
from pc_from_image.data.meshlib.library import ImportConfig, import_library, read_library
from pc_from_image.data.meshlib.mix import MixConfig, mix_datasets
from pc_from_image.data.meshlib.packages import PackageUnavailable, locate_package
from pc_from_image.data.meshlib.properties import indexed_entries, parse_properties
from pc_from_image.data.meshlib.render_library import model_split, render_library
from pc_from_image.data.meshlib.textured import read_glb
from pc_from_image.data.render import Appearance, MeshRenderer
from pc_from_image.data.surface import MipTexture, surface_from_geometries
from pc_from_image.data.synth import synthesize
from pc_from_image.geometry.bounding_sphere import minimum_ball

runner = CliRunner(env={"COLUMNS": "160"})
BLOCK_COLORS = np.array([[[200, 30, 30], [30, 200, 30]], [[30, 30, 200], [220, 220, 40]]], dtype=np.uint8)  # (row, col)


def block_texture(block: int = 8) -> np.ndarray:
    """(2 block, 2 block, 3) uint8: four constant blocks; row 0 (top) red | green, row 1 blue | yellow."""
    return np.repeat(np.repeat(BLOCK_COLORS, block, axis=0), block, axis=1)


def obj_text(mesh: trimesh.Trimesh, material: str, uv: np.ndarray | None) -> str:
    lines = ["mtllib model.mtl", f"usemtl {material}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    if uv is not None:
        lines += [f"vt {u:.6f} {v:.6f}" for u, v in uv]
        lines += [f"f {a+1}/{a+1} {b+1}/{b+1} {c+1}/{c+1}" for a, b, c in mesh.faces]
    else:
        lines += [f"f {a+1} {b+1} {c+1}" for a, b, c in mesh.faces]
    return "\n".join(lines) + "\n"


def planar_uv(vertices: np.ndarray) -> np.ndarray:
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return (vertices[:, :2] - lo[:2]) / (hi[:2] - lo[:2])


def png_bytes(rgb: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")
    return buf.getvalue()


def make_sh3d_tree(root: Path) -> Path:
    """usr/share/sweethome3d/furniture/Test.sh3f with a textured chair, a plain bed, an exact
    copy of the chair under another name, and a broken model; plus a DEP-5 copyright file."""
    chair = trimesh.creation.box(extents=(0.5, 1.0, 0.5))
    chair.apply_translation((3.0, 10.0, -2.0))  # off-centre, not unit: the import must normalise it
    bed = trimesh.creation.box(extents=(2.0, 0.5, 1.4))
    catalog = "\n".join([
        "# test catalog", "id=Test#catalog", "license=CC-BY 3.0",
        "id#1=Test#chair", "name#1=Oak chair", "category#1=Living room", "model#1=/test/chair/model.obj", "creator#1=Ann \\u00c9crivain",
        "id#2=Test#bed", "name#2=Bunk bed", "category#2=Bedroom", "model#2=/test/bed/model.obj", "creator#2=Bob",
        "modelRotation#2=1 0 0 0 0 1 0 -1 0",
        "id#3=Test#chair2", "name#3=Chair copy", "category#3=Living room", "model#3=/test/chaircopy/model.obj", "creator#3=Ann",
        "id#4=Test#broken", "name#4=Broken table", "category#4=Kitchen", "model#4=/test/broken/model.obj", "creator#4=Eve",
    ]) + "\n"
    mtl_tex = "newmtl wood\nKd 0.5 0.5 0.5\nmap_Kd tex.png\n"
    files = {
        "PluginFurnitureCatalog.properties": catalog.encode("latin-1"),
        "test/chair/model.obj": obj_text(chair, "wood", planar_uv(chair.vertices)).encode(),
        "test/chair/model.mtl": mtl_tex.encode(),
        "test/chair/tex.png": png_bytes(block_texture()),
        "test/chaircopy/model.obj": obj_text(chair, "wood", planar_uv(chair.vertices)).encode(),
        "test/chaircopy/model.mtl": mtl_tex.encode(),
        "test/chaircopy/tex.png": png_bytes(block_texture()),
        "test/bed/model.obj": obj_text(bed, "cloth", None).encode(),
        "test/bed/model.mtl": b"newmtl cloth\nKd 0.2 0.4 0.8\n",
        "test/broken/model.obj": b"v 0 0 0\nf 1 2 3\nthis is not obj\n",
    }
    furniture = root / "usr/share/sweethome3d/furniture"
    furniture.mkdir(parents=True)
    with zipfile.ZipFile(furniture / "Test.sh3f", "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    doc = root / "usr/share/doc/sweethome3d-furniture"
    doc.mkdir(parents=True)
    (doc / "copyright").write_text(
        "Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/\n\n"
        "Files: *\nCopyright: 2020, Someone\nLicense: GPL-2+\n\n"
        "Files: Test/*\nCopyright: 2021, Test Artists\nLicense: CC-BY-3.0\n"
    )
    return root


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> tuple[Path, object]:
    base = tmp_path_factory.mktemp("meshlib")
    tree = make_sh3d_tree(base / "tree")
    summary = import_library(base / "lib", ImportConfig(sources=("sweethome3d",)), [tree], log=lambda line: None)
    return base, summary


def test_properties_and_category_map():
    props = parse_properties(b"a=1\nname#2=Caf\\u00e9 \\\n  table\n! comment\nkey\\=x : y\nmodel#2=/m.obj\n")
    assert props["a"] == "1" and props["key=x"] == "y"
    assert indexed_entries(props) == {2: {"name": "Café table", "model": "/m.obj"}}
    assert map_catalog_name("Oak chair") == "chair"
    assert map_catalog_name("Desk lamp") == "lamp"
    assert map_catalog_name("Television cabinet") == "cabinet"
    assert map_catalog_name("Table tennis") == "other:table-tennis"
    assert map_catalog_name("Ford Focus", "Vehicles") == "car"
    assert map_catalog_name("Truck", "Vehicles") == "other:truck"
    assert map_catalog_name("Xylophone") == "other:xylophone"


def test_import_manifest_normalisation_dedup_and_skip(library):
    base, summary = library
    lib = base / "lib"
    manifest = read_library(lib)
    models = {m["id"]: m for m in manifest["models"]}
    assert set(models) == {"sh3d-test-chair-model", "sh3d-test-bed-model"}  # the folder joins the stem when they differ
    chair = models["sh3d-test-chair-model"]
    assert chair["category"] == "chair" and chair["name"] == "Oak chair" and chair["catalog_category"] == "Living room"
    assert chair["creator"] == "Ann Écrivain" and chair["licence"] == "CC-BY-3.0" and chair["library"] == "Test"
    assert chair["triangles"] == 12 and chair["textured_parts"] == 1
    assert models["sh3d-test-bed-model"]["category"] == "other:bunk-bed"
    for m in models.values():
        data = (lib / m["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == m["sha256"]
        vertices = np.concatenate([g.vertices for g in read_glb(data)])
        centre, radius = minimum_ball(vertices)
        assert np.linalg.norm(centre) < 1e-5 and abs(radius - 1.0) < 1e-5
    # the bed's modelRotation (z up -> y up) turns its 0.5 height (file y) into depth
    bed = np.concatenate([g.vertices for g in read_glb((lib / models["sh3d-test-bed-model"]["file"]).read_bytes())])
    ext = bed.max(axis=0) - bed.min(axis=0)
    assert ext[2] == pytest.approx(ext[0] * 0.25, rel=1e-4)
    assert [d["duplicate_of"] for d in manifest["duplicates"]] == ["sh3d-test-chair-model"]
    assert summary.duplicates == 1 and summary.converted == 2
    assert len(manifest["skipped"]) == 1 and "broken/model.obj" in manifest["skipped"][0]["reason"]
    assert "\n" not in manifest["skipped"][0]["reason"]
    assert manifest["counts"] == {"sweethome3d": {"chair": 1, "other": 1}}


def test_import_resumes_without_converting_again(library):
    base, _ = library
    again = import_library(base / "lib", ImportConfig(sources=("sweethome3d",)), [base / "tree"], log=lambda line: None)
    assert again.converted == 0 and again.resumed == 3 and again.duplicates == 0


def test_texture_lookup_known_texel():
    tex = MipTexture.from_image(block_texture(8))
    # texel (col 3, row 2) of a 16 x 16 image: u = 3.5 / 16, v = 1 - 2.5 / 16 (v = 1 is the top row)
    uv = np.array([[3.5 / 16, 1 - 2.5 / 16], [1 + 3.5 / 16, -2.5 / 16], [12.5 / 16, 1 - 13.5 / 16]])
    got = tex.sample(uv) * 255.0
    np.testing.assert_allclose(got[0], BLOCK_COLORS[0, 0], atol=1e-3)  # red block, top left
    np.testing.assert_allclose(got[1], BLOCK_COLORS[0, 0], atol=1e-3)  # the same texel one repeat away
    np.testing.assert_allclose(got[2], BLOCK_COLORS[1, 1], atol=1e-3)  # yellow block, bottom right


def test_render_samples_the_texture_at_the_hit():
    """A textured unit quad facing the camera, unlit (ambient 1): every pixel whose hit lies well
    inside one colour block shows exactly that block's colour, and the blocks land where the UVs
    put them (red top left, yellow bottom right)."""
    quad = trimesh.Trimesh([[-0.7, -0.7, 0], [0.7, -0.7, 0], [0.7, 0.7, 0], [-0.7, 0.7, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    material = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(block_texture(8)), diffuse=(128, 128, 128, 255))
    quad.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    mesh, parts, surface = surface_from_geometries([quad])
    renderer = MeshRenderer(mesh, parts, surface)
    camera = make_view(64, 0.0, 0.0, 3.0, 40.0)
    flat = Appearance(np.zeros((1, 3)), 1.0, 0.0, 0.0, 1.0, 0.0, np.zeros((0, 3)), np.zeros(0))
    view = renderer.render(camera, flat, np.array([0.0, 0.0, -1.0]), np.zeros((64, 64, 3), np.uint8))
    hits = renderer.cast(camera)
    u = (hits.points[:, 0] + 0.7) / 1.4
    v = (hits.points[:, 1] + 0.7) / 1.4
    inside = (np.abs(u - 0.5) > 0.1) & (np.abs(v - 0.5) > 0.1) & (np.minimum(u, v) > 0.05) & (np.maximum(u, v) < 0.95)
    expect = BLOCK_COLORS[(v < 0.5).astype(int), (u >= 0.5).astype(int)]  # v < 0.5 is the bottom (image row 1)
    rgb = view.rgb[view.mask]
    assert inside.sum() > 500
    np.testing.assert_array_equal(rgb[inside], expect[inside])
    # orientation: the hit nearest the quad's upper-left quarter centre is red and in the image's upper left
    rows, cols = np.nonzero(view.mask)
    k = int(np.argmin(np.linalg.norm(hits.points[:, :2] - (-0.35, 0.35), axis=1)))
    assert rows[k] < 32 and cols[k] < 32 and (view.rgb[rows[k], cols[k]] == BLOCK_COLORS[0, 0]).all()


def test_render_split_by_model_and_mix(library, tmp_path):
    base, _ = library
    cfg = dataclasses_replace_views(SynthConfig(size=32), 2)
    summary = render_library(base / "lib", tmp_path / "real", cfg)
    assert summary.written == 2 and not summary.failed
    manifest = read_manifest(tmp_path / "real")
    assert manifest["categories"] == ["chair", "other"]
    for entry in manifest["objects"]:
        assert entry["split"] == model_split(cfg.seed, entry["model_id"], cfg.split)
    ids_per_split = {s: {e["model_id"] for e in manifest["objects"] if e["split"] == s} for s in ("train", "val", "test")}
    assert sum(len(v) for v in ids_per_split.values()) == len(set().union(*ids_per_split.values()))
    # the rule's fractions over many ids (a split never depends on views)
    splits = [model_split(0, f"sh3d-lib-model{i}", SplitConfig()) for i in range(3000)]
    assert abs(splits.count("train") / 3000 - 0.8) < 0.03 and abs(splits.count("val") / 3000 - 0.1) < 0.03
    chair = SynthDataset(tmp_path / "real", manifest["objects"][0]["split"], preload=False)
    assert chair[0]["image"].shape == (3, 32, 32)
    # mixed with a procedural set at real share 0.5: one procedural chair per real chair
    synth_cfg = SynthConfig(size=32, objects_per_category=6, categories=("chair", "table"), camera=cfg.camera)
    synthesize(tmp_path / "synth", synth_cfg)
    mixed = mix_datasets(tmp_path / "synth", tmp_path / "real", tmp_path / "mix", MixConfig(real_share=0.5))
    per = mixed["mix"]["per_category_source"]
    real_chairs = sum(1 for e in manifest["objects"] if e["category"] == "chair")
    assert per["chair"]["real"] == real_chairs and per["chair"]["synth"] == real_chairs
    assert per["table"] == {"synth": 6, "real": 0}  # only one set has tables: taken whole
    assert per["other"] == {"synth": 0, "real": 1}
    for split in ("train", "val", "test"):
        n = mixed["counts"]["per_split"][split]
        if n:
            ds = SynthDataset(tmp_path / "mix", split, preload=False)
            assert len(ds) == 2 * n and ds[0]["image"].shape == (3, 32, 32)


def test_missing_apt_get_and_missing_from_are_one_line_errors(tmp_path, monkeypatch):
    import pc_from_image.data.meshlib.packages as packages

    monkeypatch.setattr(packages.shutil, "which", lambda name: None)
    with pytest.raises(PackageUnavailable, match="apt-get is not installed.*--from") as err:
        locate_package("torcs-data", tmp_path / "cache")
    assert "\n" not in str(err.value)
    with pytest.raises(PackageUnavailable, match=r"no torcs-data_\*\.deb or unpacked tree"):
        locate_package("torcs-data", tmp_path / "cache", [tmp_path])


def test_cli_import_and_errors(library, tmp_path):
    base, _ = library
    result = runner.invoke(app, ["meshes", "import", "--out", str(tmp_path / "lib"), "--from", str(base / "tree"), "--sources", "sweethome3d"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "lib/manifest.json").is_file()
    bad = runner.invoke(app, ["meshes", "import", "--out", str(tmp_path / "x"), "--sources", "blender"])
    assert bad.exit_code == 2 and "sources must be a non-empty subset" in bad.output
    missing = runner.invoke(app, ["meshes", "import", "--out", str(tmp_path / "y"), "--from", str(tmp_path / "nope")])
    assert missing.exit_code == 2 and "no such file or folder" in missing.output


def _ac3d_box(path: Path, texture: str) -> None:
    """A textured box in AC3D text (the fixture's own writer; the importer never parses AC3D)."""
    box = trimesh.creation.box(extents=(2.0, 0.6, 1.0))
    uv = planar_uv(box.vertices)
    lines = ["AC3Db", 'MATERIAL "ac3dmat1" rgb 1 1 1  amb 0.2 0.2 0.2  emis 0 0 0  spec 0.5 0.5 0.5  shi 10  trans 0',
             "OBJECT world", "kids 1", "OBJECT poly", 'name "body"', f'texture "{texture}"', f"numvert {len(box.vertices)}"]
    lines += [f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in box.vertices]
    lines.append(f"numsurf {len(box.faces)}")
    for face in box.faces:
        lines += ["SURF 0x10", "mat 0", "refs 3"] + [f"{i} {uv[i, 0]:.6f} {uv[i, 1]:.6f}" for i in face]
    lines.append("kids 0")
    path.write_text("\n".join(lines) + "\n")


def test_ac3d_car_converted_with_assimp(tmp_path):
    assimp = find_assimp()
    if assimp is None:
        pytest.skip("no assimp command (install assimp-utils or set PCFI_ASSIMP=/path/to/assimp)")
    car = tmp_path / "tree/usr/share/games/torcs/cars/mycar"
    car.mkdir(parents=True)
    _ac3d_box(car / "mycar.acc", "mycar.png")
    _ac3d_box(car / "mycar-lod1.acc", "mycar.png")
    Image.fromarray(block_texture(8)).save(car / "mycar.png")
    doc = tmp_path / "tree/usr/share/doc/torcs-data"
    doc.mkdir(parents=True)
    (doc / "copyright").write_text("Files: *\nCopyright: 2000, Racers\nLicense: GPL-2+\n")
    summary = import_library(tmp_path / "lib", ImportConfig(sources=("torcs",)), [tmp_path / "tree"], log=lambda line: None)
    manifest = read_library(tmp_path / "lib")
    assert summary.converted == 1 and manifest["lod_variants"] == ["mycar-lod1.acc"]
    (model,) = manifest["models"]
    assert model["category"] == "car" and model["triangles"] == 12 and model["textured_parts"] == 1 and model["licence"] == "GPL-2+"
    geoms = read_glb((tmp_path / "lib" / model["file"]).read_bytes())
    _, _, surface = surface_from_geometries(geoms)
    assert surface.textures[0] is not None and surface.textures[0].size == (16, 16)


def test_cli_render_meshes_sheet_and_mix_errors(library, tmp_path):
    base, _ = library
    out = tmp_path / "real"
    result = runner.invoke(app, ["render", "--meshes", str(base / "lib"), "--out", str(out), "--views", "2", "--size", "32"])
    assert result.exit_code == 0, result.output
    assert "model-id hash" in result.output and read_manifest(out)["counts"]["objects"] == 2
    both = runner.invoke(app, ["render", "--meshes", str(base / "lib"), "--shapenet", str(tmp_path), "--out", str(tmp_path / "x")])
    assert both.exit_code == 2 and "exactly one of --shapenet ROOT and --meshes LIBRARY" in both.output
    sheet = runner.invoke(app, ["meshes", "sheet", "--data", str(out), "--out", str(tmp_path / "s.png"), "--columns", "2", "--rows", "1", "--tile", "32", "--palette"])
    assert sheet.exit_code == 0, sheet.output
    assert Image.open(tmp_path / "s.png").size == (2 * 34 + 2, 34 + 2)
    synth_cfg = SynthConfig(size=48, objects_per_category=2, categories=("chair",))
    synthesize(tmp_path / "synth48", dataclasses_replace_views(synth_cfg, 2))
    bad = runner.invoke(app, ["meshes", "mix", "--synth", str(tmp_path / "synth48"), "--real", str(out), "--out", str(tmp_path / "m")])
    assert bad.exit_code == 2 and "size differs" in bad.output


def dataclasses_replace_views(cfg: SynthConfig, views: int) -> SynthConfig:
    import dataclasses

    return dataclasses.replace(cfg, camera=dataclasses.replace(cfg.camera, views=views))


def test_split_seed_keeps_each_model_in_its_split():
    ids = [f"sh3d-lib-model{i}" for i in range(400)]
    pinned = SplitConfig(seed=0)
    assert [model_split(7, m, pinned) for m in ids] == [model_split(0, m, SplitConfig()) for m in ids]
    assert [model_split(7, m, SplitConfig()) for m in ids] != [model_split(0, m, SplitConfig()) for m in ids]
    from pc_from_image.data.format import assign_splits

    objects = [("chair", i) for i in range(200)]
    assert assign_splits(objects, 5, pinned) == assign_splits(objects, 0, SplitConfig())


def test_mix_pools_two_renders_of_one_library(library, tmp_path):
    import json

    base, _ = library
    cfg = dataclasses_replace_views(SynthConfig(size=32), 2)
    render_library(base / "lib", tmp_path / "real", cfg)
    # a second render with new cameras and materials (seed 1) but the first one's split hash
    result = runner.invoke(app, ["render", "--meshes", str(base / "lib"), "--out", str(tmp_path / "real-s1"), "--views", "2",
                                 "--size", "32", "--seed", "1", "--split-seed", "0"])
    assert result.exit_code == 0, result.output
    first, second = read_manifest(tmp_path / "real"), read_manifest(tmp_path / "real-s1")
    assert {e["model_id"]: e["split"] for e in first["objects"]} == {e["model_id"]: e["split"] for e in second["objects"]}
    a = np.load(tmp_path / "real" / first["objects"][0]["file"])
    b = np.load(tmp_path / "real-s1" / second["objects"][0]["file"])
    assert not np.array_equal(a["rgb"], b["rgb"])  # other views of the same model
    synthesize(tmp_path / "synth", SynthConfig(size=32, objects_per_category=6, categories=("chair",), camera=cfg.camera))
    mix = runner.invoke(app, ["meshes", "mix", "--synth", str(tmp_path / "synth"), "--real", str(tmp_path / "real"),
                              "--real", str(tmp_path / "real-s1"), "--real-share", "0.5", "--out", str(tmp_path / "mix")])
    assert mix.exit_code == 0, mix.output
    mixed = read_manifest(tmp_path / "mix")
    real_ids = sorted(e["id"] for e in mixed["objects"] if e["mix_source"] == "real")
    assert real_ids == sorted([f"real:{e['id']}" for e in first["objects"]] + [f"real2:{e['id']}" for e in second["objects"]])
    assert len({e["file"] for e in mixed["objects"]}) == len(mixed["objects"])
    per = mixed["mix"]["per_category_source"]
    assert per["chair"] == {"real": 2, "synth": 2}  # two real chair renders -> two procedural chairs at share 0.5
    # the same mix from one real set is the first set's part of this one (a larger set extends a smaller mix)
    single = mix_datasets(tmp_path / "synth", tmp_path / "real", tmp_path / "mix1", MixConfig(real_share=1.0))
    assert {e["id"] for e in single["objects"]} <= {e["id"] for e in mixed["objects"]}
    # a render whose split hash put a model elsewhere is refused: its views would leak across splits
    moved = json.loads((tmp_path / "real-s1" / "manifest.json").read_text())
    entry = moved["objects"][0]
    entry["split"] = "test" if entry["split"] != "test" else "train"
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "manifest.json").write_text(json.dumps(moved))
    with pytest.raises(ValueError, match="--split-seed 0"):
        mix_datasets(tmp_path / "synth", [tmp_path / "real", tmp_path / "bad"], tmp_path / "mix2")
