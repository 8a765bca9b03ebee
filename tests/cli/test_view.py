"""`pcfi view CLOUD --out view.png`: three views or a turntable, one-line errors."""

from __future__ import annotations

import numpy as np
from PIL import Image
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.io.clouds import save_cloud
from pc_from_image.io.preview import render_views

runner = CliRunner(env={"COLUMNS": "200"})


def test_view_writes_the_same_preview(tmp_path):
    pts = np.random.default_rng(0).normal(size=(300, 3))
    cloud = save_cloud(tmp_path / "c.npz", pts)
    res = runner.invoke(app, ["view", str(cloud), "--out", str(tmp_path / "v.png"), "--size", "64"])
    assert res.exit_code == 0, res.output
    assert "wrote" in res.stdout and "300 points" in res.stdout
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "v.png")), render_views(pts, size=64))
    res = runner.invoke(app, ["view", str(cloud), "--out", str(tmp_path / "t.png"), "--turntable", "12", "--size", "64"])
    assert res.exit_code == 0, res.output
    assert Image.open(tmp_path / "t.png").size == (6 * 64 + 7 * 2, 2 * 64 + 3 * 2)


def test_view_errors(tmp_path):
    cloud = save_cloud(tmp_path / "c.ply", np.zeros((5, 3)))
    cases = [
        (["view", str(tmp_path / "none.ply"), "--out", str(tmp_path / "v.png")], f"error: {tmp_path / 'none.ply'}: no such file"),
        (["view", str(cloud), "--out", str(tmp_path / "v.jpg")], "error: " + str(tmp_path / "v.jpg") + ": --out must end in .png"),
        (["view", str(cloud), "--out", str(tmp_path / "no" / "v.png")], f"error: {tmp_path / 'no'}: no such folder"),
        (["view", str(cloud), "--out", str(tmp_path / "v.png"), "--turntable", "-1"], "error: --turntable: must be 0"),
    ]
    for args, start in cases:
        res = runner.invoke(app, args)
        assert res.exit_code == 2, res.output
        assert res.stderr.startswith(start) and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "v.png").exists()


def test_view_draws_the_file_colours(tmp_path):
    pts = np.random.default_rng(1).normal(size=(400, 3))
    green = np.tile(np.array([[0, 200, 0]], np.uint8), (400, 1))
    for suffix in (".ply", ".glb", ".npz"):
        cloud = save_cloud(tmp_path / f"g{suffix}", pts, green)
        out = tmp_path / f"g{suffix}.png"
        res = runner.invoke(app, ["view", str(cloud), "--out", str(out), "--size", "64"])
        assert res.exit_code == 0 and "own colours" in res.stdout, res.output
        sheet = np.asarray(Image.open(out)).astype(int)
        drawn = ~((sheet[..., 0] == sheet[..., 1]) & (sheet[..., 1] == sheet[..., 2]))  # background, frames, labels are grey
        assert drawn.sum() > 100
        pure = (sheet[drawn][:, 0] == 0) & (sheet[drawn][:, 2] == 0) & (sheet[drawn][:, 1] > 0)
        assert pure.mean() > 0.95  # shaded green; the rest is where the panel labels are blended over points
    plain = save_cloud(tmp_path / "plain.ply", pts)
    res = runner.invoke(app, ["view", str(plain), "--out", str(tmp_path / "p.png"), "--size", "64"])
    assert res.exit_code == 0 and "coloured by depth" in res.stdout
