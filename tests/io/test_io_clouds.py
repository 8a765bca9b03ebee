"""Point-cloud files: round trips, cross-library reads, atomicity, one-line load errors."""

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from pc_from_image.io import cloud_formats
from pc_from_image.io.clouds import CloudFileError, load_cloud, save_cloud


@pytest.fixture
def cloud():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(257, 3)) * np.array([1.0, 10.0, 0.01])
    pts[5] = pts[3]  # duplicates must survive (no vertex merging)
    cols = rng.integers(0, 256, size=(257, 3), dtype=np.uint8)
    return pts, cols


@pytest.mark.parametrize("fmt", ["ply", "ply-ascii"])
def test_ply_round_trip_is_float32_exact(tmp_path, cloud, fmt):
    pts, cols = cloud
    path = save_cloud(tmp_path / "c.ply", pts, cols, format=fmt)
    back = load_cloud(path)
    assert back.dtype == np.float64 and back.shape == pts.shape
    f32 = pts.astype(np.float32).astype(np.float64)
    if fmt == "ply":
        np.testing.assert_array_equal(back, f32)
    else:  # trimesh prints the float32 values with 8 decimals and reads them back as float32
        eps32 = np.finfo(np.float32).eps
        assert (np.abs(back - f32) <= 5e-9 + eps32 * np.abs(f32)).all()
        assert not np.array_equal(back, pts)  # and it is not float64-exact
    head = path.read_bytes()[:40]
    assert (b"ascii" in head) == (fmt == "ply-ascii")


def test_obj_round_trip(tmp_path, cloud):
    pts, _ = cloud
    back = load_cloud(save_cloud(tmp_path / "c.obj", pts))
    # trimesh writes 8 decimals: at least as precise as float32 for |x| <= ~100
    np.testing.assert_allclose(back, pts, rtol=np.finfo(np.float32).eps, atol=5e-9)
    text = (tmp_path / "c.obj").read_text()
    assert "\nf " not in text and text.count("\nv ") == len(pts)


def test_npz_round_trip_is_lossless(tmp_path, cloud):
    pts, cols = cloud
    path = save_cloud(tmp_path / "c.npz", pts.astype(np.float32), cols)
    back = load_cloud(path)
    np.testing.assert_array_equal(back, pts.astype(np.float32))
    with np.load(path) as z:
        assert z["points"].dtype == np.float64
        np.testing.assert_array_equal(z["colors"], cols)
    save_cloud(tmp_path / "d.npz", pts)
    np.testing.assert_array_equal(load_cloud(tmp_path / "d.npz"), pts)


def test_npz_alternative_keys(tmp_path, cloud):
    pts, _ = cloud
    np.savez(tmp_path / "v.npz", vertices=pts, faces_unused=np.zeros(1))
    np.testing.assert_array_equal(load_cloud(tmp_path / "v.npz"), pts)
    np.savez(tmp_path / "one.npz", pts)
    np.testing.assert_array_equal(load_cloud(tmp_path / "one.npz"), pts)
    np.savez(tmp_path / "two.npz", a=pts, b=pts)
    with pytest.raises(CloudFileError, match="no 'points' array"):
        load_cloud(tmp_path / "two.npz")


@pytest.mark.parametrize("name,fmt", [("c.ply", "ply"), ("a.ply", "ply-ascii"), ("c.obj", "obj")])
def test_written_files_read_by_trimesh_directly(tmp_path, cloud, name, fmt):
    pts, cols = cloud
    save_cloud(tmp_path / name, pts, cols, format=fmt)
    loaded = trimesh.load(tmp_path / name, process=False)
    assert isinstance(loaded, trimesh.PointCloud)
    np.testing.assert_allclose(loaded.vertices, pts, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(loaded.colors)[:, :3], cols)


def test_float_colors_are_scaled(tmp_path, cloud):
    pts, _ = cloud
    fc = np.linspace(0, 1, len(pts) * 3).reshape(-1, 3)
    save_cloud(tmp_path / "c.ply", pts, fc)
    loaded = trimesh.load(tmp_path / "c.ply", process=False)
    np.testing.assert_array_equal(np.asarray(loaded.colors)[:, :3], np.round(fc * 255).astype(np.uint8))


def test_reads_foreign_ply_with_double_vertices(tmp_path, cloud):
    pts, _ = cloud
    # a PLY written by trimesh itself from a Trimesh with no faces
    (tmp_path / "t.ply").write_bytes(trimesh.PointCloud(pts).export(file_type="ply"))
    np.testing.assert_array_equal(load_cloud(tmp_path / "t.ply"), pts.astype(np.float32))


def test_save_validation(tmp_path):
    good = np.zeros((2, 3))
    for bad, msg in [(np.zeros((2, 2)), r"\(N, 3\)"), (np.zeros((0, 3)), "at least one"),
                     (np.array([[0, 0, np.nan], [1, 1, 1]]), "1 of 2 rows")]:
        with pytest.raises(ValueError, match=msg):
            save_cloud(tmp_path / "x.ply", bad)
    with pytest.raises(ValueError, match="colors must have shape"):
        save_cloud(tmp_path / "x.ply", good, np.zeros((3, 3), np.uint8))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        save_cloud(tmp_path / "x.ply", good, np.full((2, 3), 2.0))
    with pytest.raises(ValueError, match="suffix '.xyz'"):
        save_cloud(tmp_path / "x.xyz", good)
    with pytest.raises(ValueError, match="ends in '.ply'"):
        save_cloud(tmp_path / "x.ply", good, format="npz")
    with pytest.raises(ValueError, match="unknown point-cloud format"):
        save_cloud(tmp_path / "x.ply", good, format="las")
    assert os.listdir(tmp_path) == []


def test_failing_write_leaves_no_file_and_no_temp(tmp_path, cloud, monkeypatch):
    pts, _ = cloud
    save_cloud(tmp_path / "keep.ply", pts[:3])
    before = (tmp_path / "keep.ply").read_bytes()

    def broken_write(path, data):  # the library's bytes, half written into the temporary file
        data = data.encode("utf-8") if isinstance(data, str) else data
        Path(path).write_bytes(data[: len(data) // 2])
        raise OSError("disk full")

    monkeypatch.setattr(cloud_formats, "write_bytes", broken_write)
    for name in ["new.obj", "new.glb"]:
        with pytest.raises(OSError, match="disk full"):
            save_cloud(tmp_path / name, pts)
    assert sorted(os.listdir(tmp_path)) == ["keep.ply"]

    import point_cloud_utils as pcu

    def broken_ply(path, v, *colors):
        Path(path).write_bytes(b"ply\nformat binary_little_endian 1.0\n")
        raise OSError("disk full")

    monkeypatch.setattr(pcu, "save_mesh_v", broken_ply)
    monkeypatch.setattr(pcu, "save_mesh_vc", broken_ply)
    for name in ["new.ply", "keep.ply"]:
        with pytest.raises(OSError, match="disk full"):
            save_cloud(tmp_path / name, pts, None if name == "new.ply" else np.zeros((len(pts), 3), np.uint8))
    assert sorted(os.listdir(tmp_path)) == ["keep.ply"]
    assert (tmp_path / "keep.ply").read_bytes() == before

    monkeypatch.setattr(np, "savez", lambda f, **kw: (f.write(b"PK partial"), 1 / 0))
    with pytest.raises(ZeroDivisionError):
        save_cloud(tmp_path / "new.npz", pts)
    assert sorted(os.listdir(tmp_path)) == ["keep.ply"]


def _assert_one_line(err: CloudFileError, path) -> None:
    msg = str(err)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: ")
    assert "; " in msg  # reason; fix


def test_load_errors_are_one_line_and_name_the_file(tmp_path):
    cases = {}
    cases["missing.ply"] = ("no such file", None)
    (tmp_path / "garbage.ply").write_text("hello\nworld\n")
    cases["garbage.ply"] = ("cannot be read", None)
    (tmp_path / "empty.ply").write_bytes(
        trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), int)).export(file_type="ply")
    )
    cases["empty.ply"] = ("contains no points", None)
    (tmp_path / "blank.obj").write_text("")
    cases["blank.obj"] = ("contains no points", None)
    trimesh.creation.box().export(tmp_path / "box.ply")
    cases["box.ply"] = ("is a mesh", "sample its surface")
    nan = np.random.default_rng(1).normal(size=(6, 3))
    nan[2, 1] = np.nan
    nan[4, 0] = np.inf
    (tmp_path / "nan.ply").write_bytes(trimesh.PointCloud(nan).export(file_type="ply"))
    cases["nan.ply"] = ("2 of 6 points are NaN or inf", None)
    np.savez(tmp_path / "nan.npz", points=nan)
    cases["nan.npz"] = ("2 of 6 points", None)
    np.savez(tmp_path / "shape.npz", points=np.zeros((4, 2)))
    cases["shape.npz"] = (r"shape \(4, 2\)", None)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    cases["bad.npz"] = ("cannot be read as NPZ", None)
    (tmp_path / "c.txt").write_text("1 2 3")
    cases["c.txt"] = ("unsupported file type '.txt'", None)
    (tmp_path / "adir.ply").mkdir()
    cases["adir.ply"] = ("is a directory", None)
    for name, (reason, fix) in cases.items():
        with pytest.raises(CloudFileError, match=reason) as info:
            load_cloud(tmp_path / name)
        _assert_one_line(info.value, tmp_path / name)
        assert isinstance(info.value, ValueError)
        if fix:
            assert fix in info.value.fix


def test_mesh_vertices_opt_in(tmp_path):
    box = trimesh.creation.box()
    box.export(tmp_path / "box.obj")
    np.testing.assert_allclose(load_cloud(tmp_path / "box.obj", mesh_vertices=True), box.vertices)


@pytest.mark.parametrize("with_colors", [False, True])
def test_binary_ply_is_what_trimesh_writes(tmp_path, with_colors):
    """point-cloud-utils writes the binary PLY: the same bytes as trimesh's exporter, less its comment line."""
    import trimesh

    rng = np.random.default_rng(5)
    for n in (1, 2, 300):
        pts = rng.normal(size=(n, 3))
        cols = np.stack([np.arange(n) % 256, (7 * np.arange(n)) % 256, np.full(n, 255)], 1).astype(np.uint8) if with_colors else None
        ours = save_cloud(tmp_path / f"c{n}.ply", pts, cols).read_bytes()
        theirs = trimesh.PointCloud(pts, colors=cols).export(file_type="ply")
        assert ours == theirs.replace(b"comment https://github.com/mikedh/trimesh\n", b"")
