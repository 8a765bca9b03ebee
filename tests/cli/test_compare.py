"""`pcfi compare` through typer's CliRunner: table, JSON equal to compare_clouds, one-line errors."""

import json

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.io.clouds import load_cloud, save_cloud

runner = CliRunner(env={"COLUMNS": "160"})  # rich wraps to the terminal width


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


@pytest.fixture
def clouds(tmp_path):
    rng = np.random.default_rng(0)
    gt = rng.normal(size=(128, 3))
    gt /= np.linalg.norm(gt, axis=1, keepdims=True)
    pred = gt + 0.02 * rng.normal(size=gt.shape)
    return save_cloud(tmp_path / "pred.ply", pred), save_cloud(tmp_path / "gt.npz", gt)


def _run(*args):
    return runner.invoke(app, ["compare", *map(str, args)])


@pytest.mark.parametrize("protocol", ["object", "pix3d", "none"])
def test_json_equals_compare_clouds(clouds, protocol):
    from pc_from_image.metrics.report import compare_clouds

    pred, gt = clouds
    res = _run(pred, gt, "--json", "--protocol", protocol, "--tau", "0.05")
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    want = compare_clouds(load_cloud(pred), load_cloud(gt), protocol=protocol, fscore_tau=0.05)
    want_leaves = dict(_leaves(want))
    got_leaves = dict(_leaves(got))
    assert set(got_leaves) == set(want_leaves)
    numeric = [k for k, v in want_leaves.items() if isinstance(v, (int, float, np.number)) and not isinstance(v, bool)]
    assert numeric  # there is something to compare
    for key in numeric:
        assert got_leaves[key] == pytest.approx(float(want_leaves[key]), rel=1e-12, abs=0), key
    assert "scaled" in got


def test_tau_changes_fscore(clouds):
    pred, gt = clouds  # pred = gt + 0.02 noise on the unit sphere
    tight = json.loads(_run(pred, gt, "--json", "--tau", "0.001").stdout)
    loose = json.loads(_run(pred, gt, "--json", "--tau", "0.5").stdout)
    assert loose["fscore@0.5"] == 1.0
    assert 0.0 <= tight["fscore@0.001"] < 0.5
    assert tight["chamfer_l2"] == loose["chamfer_l2"]


def test_identical_clouds_give_zero_chamfer(clouds):
    _, gt = clouds
    res = _run(gt, gt, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for key in ["chamfer_l2", "chamfer_l1", "emd"]:
        assert out[key] == pytest.approx(0.0, abs=1e-12), key
    assert out["scaled"]["CD x1000"] == pytest.approx(0.0, abs=1e-9)
    assert out["scaled"]["EMD x1000"] == pytest.approx(0.0, abs=1e-9)
    assert out["fscore@0.01"] == 1.0 and out["iou_32"] == pytest.approx(1.0)


def test_scaled_is_raw_times_1000(clouds):
    pred, gt = clouds
    out = json.loads(_run(pred, gt, "--json").stdout)
    assert out["chamfer_l2"] > 0
    assert out["scaled"]["CD x1000"] == pytest.approx(1000 * out["chamfer_l2"], rel=1e-12)
    assert out["scaled"]["EMD x1000"] == pytest.approx(1000 * out["emd"], rel=1e-12)


def test_table_lists_metrics(clouds):
    pred, gt = clouds
    res = _run(pred, gt)
    assert res.exit_code == 0, res.output
    assert "metric" in res.stdout and "convention" in res.stdout
    assert "pred.ply vs gt.npz" in res.stdout
    from pc_from_image.metrics.report import compare_clouds

    want = compare_clouds(load_cloud(pred), load_cloud(gt), protocol="object", fscore_tau=0.01)
    for key, value in _leaves(want):
        if key.startswith("conventions."):
            continue
        assert key.split(".")[-1] in res.stdout, key
        if isinstance(value, float):
            assert f"{value:.6g}" in res.stdout, key
    assert "paper eq. 4" in res.stdout  # the convention column is filled from compare_clouds


def _assert_one_line_error(res, path):
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: {path}: ")
    assert "Traceback" not in res.output
    assert res.stdout == ""


def test_missing_file(clouds, tmp_path):
    pred, _ = clouds
    missing = tmp_path / "nope.ply"
    _assert_one_line_error(_run(pred, missing), missing)


def test_bad_files(clouds, tmp_path):
    pred, gt = clouds
    (tmp_path / "junk.ply").write_text("not a ply\n")
    _assert_one_line_error(_run(tmp_path / "junk.ply", gt), tmp_path / "junk.ply")
    trimesh.creation.box().export(tmp_path / "box.obj")
    res = _run(pred, tmp_path / "box.obj")
    _assert_one_line_error(res, tmp_path / "box.obj")
    assert "is a mesh" in res.stderr
    nan = load_cloud(gt)
    nan[0, 0] = np.nan
    np.savez(tmp_path / "nan.npz", points=nan)
    _assert_one_line_error(_run(tmp_path / "nan.npz", gt), tmp_path / "nan.npz")


def test_bad_options(clouds):
    pred, gt = clouds
    res = _run(pred, gt, "--tau", "-1")
    assert res.exit_code == 2 and res.stderr.startswith("error: --tau:") and len(res.stderr.strip().splitlines()) == 1
    res = _run(pred, gt, "--protocol", "nyu")
    assert res.exit_code == 2  # typer's usage error


def test_unmeasurable_pair_is_a_one_line_error(tmp_path):
    # loads fine, but a single point has no bounding sphere to normalise by
    one = save_cloud(tmp_path / "one.ply", np.zeros((1, 3)))
    res = _run(one, one)
    assert res.exit_code == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {one} vs {one}: ")
