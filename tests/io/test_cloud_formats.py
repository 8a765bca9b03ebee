"""A point-cloud format is one registry entry: a toy format registered here is written, read back,
inferred from its suffix and offered by `pcfi reconstruct`'s OutputOptions, and gone once removed."""

from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

import numpy as np
import pytest

from pc_from_image.inference.outputs import OutputOptions, output_paths
from pc_from_image.io.cloud_formats import (
    CLOUD_FORMATS,
    format_for_suffix,
    output_formats,
    register_cloud_format,
    unregister_cloud_format,
)
from pc_from_image.io.clouds import load_colored_cloud, save_cloud


def _read_pts(path: Path, mesh_vertices: bool):
    table = np.loadtxt(path, ndmin=2)
    return table[:, :3], table[:, 3:6].astype(np.uint8)


@pytest.fixture
def toy_format():
    """'pts': one 'x y z r g b' text line per point (numpy's savetxt / loadtxt), registered for one test."""

    @register_cloud_format("pts", suffix=".pts", reader=_read_pts)
    def _write_pts(path, points, colors):
        cols = np.zeros((len(points), 3), np.uint8) if colors is None else colors[:, :3]
        np.savetxt(path, np.hstack([points, cols]), fmt=["%.17g"] * 3 + ["%d"] * 3)

    yield "pts"
    unregister_cloud_format("pts")


@pytest.fixture
def cloud():
    rng = np.random.default_rng(3)
    return rng.normal(size=(50, 3)), rng.integers(0, 256, size=(50, 3), dtype=np.uint8)


def test_a_registered_format_round_trips_through_save_and_load(tmp_path, toy_format, cloud):
    pts, cols = cloud
    path = save_cloud(tmp_path / "c.pts", pts, cols)  # the format from the suffix
    assert path == tmp_path / "c.pts" and format_for_suffix(".PTS").name == "pts"
    back, back_cols = load_colored_cloud(path)
    np.testing.assert_array_equal(back, pts)  # %.17g: float64-exact
    np.testing.assert_array_equal(back_cols, cols)
    save_cloud(tmp_path / "d.pts", pts, format="pts")
    assert sorted(os.listdir(tmp_path)) == ["c.pts", "d.pts"]  # no temporary file left


def test_reconstruct_offers_a_registered_format(tmp_path, toy_format):
    assert output_formats() == ("ply", "obj", "npz", "glb", "pts")
    options = OutputOptions(formats=("ply", "pts"))
    paths = output_paths(tmp_path, PurePosixPath("a/chair"), options.formats)
    assert paths["cloud"] == {"ply": tmp_path / "a" / "chair.ply", "pts": tmp_path / "a" / "chair.pts"}
    assert paths["partial"]["pts"] == tmp_path / "a" / "chair.partial.pts"
    with pytest.raises(ValueError, match="unknown format 'stl'; formats: ply, obj, npz, glb, pts"):
        OutputOptions(formats=("stl",))


def test_a_removed_format_is_unknown_again(tmp_path, cloud):
    @register_cloud_format("pts", suffix=".pts", reader=_read_pts)
    def _write(path, points, colors):
        np.savetxt(path, points)

    unregister_cloud_format("pts")
    assert "pts" not in CLOUD_FORMATS and output_formats() == ("ply", "obj", "npz", "glb")
    with pytest.raises(ValueError, match=r"suffix '.pts'.*use .ply, .obj, .npz or .glb"):
        save_cloud(tmp_path / "c.pts", cloud[0])
    with pytest.raises(ValueError, match="unknown format 'pts'"):
        OutputOptions(formats=("pts",))


def test_a_format_without_colours_drops_them_and_a_failed_writer_leaves_nothing(tmp_path, cloud):
    pts, cols = cloud
    seen = []

    @register_cloud_format("xyz-plain", suffix=".xyzp", colors=False, reader=lambda p, mv: (np.loadtxt(p, ndmin=2), np.zeros((len(pts), 3))))
    def _write(path, points, colors):
        seen.append(colors)
        np.savetxt(path, points)
        if len(seen) > 1:
            raise OSError(28, "No space left on device")

    try:
        save_cloud(tmp_path / "c.xyzp", pts, cols)
        assert seen == [None]
        back, back_cols = load_colored_cloud(tmp_path / "c.xyzp")
        assert back_cols is None and back.shape == pts.shape
        before = (tmp_path / "c.xyzp").read_bytes()
        with pytest.raises(OSError, match="No space left"):
            save_cloud(tmp_path / "c.xyzp", pts[:5])
        assert os.listdir(tmp_path) == ["c.xyzp"] and (tmp_path / "c.xyzp").read_bytes() == before
    finally:
        unregister_cloud_format("xyz-plain")


def test_registration_refuses_clashes():
    def _write(path, points, colors):  # never called
        raise AssertionError

    with pytest.raises(ValueError, match="'ply' is registered already"):
        register_cloud_format("ply", suffix=".ply")(_write)
    with pytest.raises(ValueError, match="suffix .ply already means format 'ply'; register it with by_suffix=False"):
        register_cloud_format("ply-other", suffix=".ply")(_write)
    with pytest.raises(ValueError, match="suffix must be"):
        register_cloud_format("bad", suffix="PLY")
    assert list(CLOUD_FORMATS) == ["ply", "ply-ascii", "obj", "npz", "glb"]
