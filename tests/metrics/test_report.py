"""compare_clouds: keys, raw vs scaled values, EMD resampling rules."""

import numpy as np
import pytest
import torch

from pc_from_image.metrics.chamfer import chamfer_distance
from pc_from_image.metrics.emd import emd_exact
from pc_from_image.metrics.iou import voxel_iou
from pc_from_image.metrics.report import compare_clouds, resample


@pytest.fixture
def clouds():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(400, 3))
    gt = 0.9 * v / np.linalg.norm(v, axis=1, keepdims=True)
    pred = gt[:300] * 0.95 + 0.01 * rng.normal(size=(300, 3))
    return pred, gt


def test_keys_and_values_match_the_metric_functions(clouds):
    pred, gt = clouds
    r = compare_clouds(pred, gt, protocol="none", n_emd=128)
    assert r["protocol"] == "none" and r["n_pred"] == 300 and r["n_gt"] == 400
    for key in ("chamfer_l2", "chamfer_l1", "precision@0.01", "recall@0.01", "fscore@0.01", "emd", "iou_32"):
        assert isinstance(r[key], float), key
    p, g = torch.tensor(pred)[None], torch.tensor(gt)[None]
    assert r["chamfer_l2"] == pytest.approx(chamfer_distance(p, g).item(), rel=1e-12)
    assert r["chamfer_l1"] == pytest.approx(chamfer_distance(p, g, squared=False).item(), rel=1e-12)
    assert r["iou_32"] == pytest.approx(voxel_iou(pred, gt))
    assert r["emd_points"] == 128
    assert r["emd"] == pytest.approx(emd_exact(resample(pred, 128, 0), resample(gt, 128, 1)), rel=1e-12)
    assert r["scaled"] == {"CD x1000": pytest.approx(1000 * r["chamfer_l2"]), "EMD x1000": pytest.approx(1000 * r["emd"])}
    assert set(r["scaled"]) | {"chamfer_l2", "emd"} <= set(r["conventions"])


def test_tau_appears_in_key_names(clouds):
    r = compare_clouds(*clouds, fscore_tau=0.05, n_emd=64)
    assert "fscore@0.05" in r and "fscore@0.01" not in r
    f, p, rec = r["fscore@0.05"], r["precision@0.05"], r["recall@0.05"]
    assert f == pytest.approx(2 * p * rec / (p + rec))


def test_equal_sizes_are_used_as_is_and_results_are_deterministic(clouds):
    pred, gt = clouds
    r = compare_clouds(pred, gt[:300], protocol="none", n_emd=1024)
    assert r["emd_points"] == 300
    assert r["emd"] == pytest.approx(emd_exact(pred, gt[:300]), rel=1e-12)
    again = compare_clouds(pred, gt[:300], protocol="none", n_emd=1024)
    assert again == r


def test_resample_rules():
    pts = np.arange(30, dtype=float).reshape(10, 3)
    assert resample(pts, 10, 0) is pts
    sub = resample(pts, 4, 0)
    assert sub.shape == (4, 3) and len({tuple(x) for x in sub}) == 4
    up = resample(pts, 25, 0)
    assert up.shape == (25, 3) and {tuple(x) for x in up} == {tuple(x) for x in pts}
    np.testing.assert_array_equal(resample(pts, 25, 0), up)
    assert not np.array_equal(resample(pts, 25, 1), up)


def test_identical_clouds_are_perfect():
    gt = np.random.default_rng(1).uniform(-0.5, 0.5, size=(200, 3))
    r = compare_clouds(gt, gt.copy(), protocol="object")
    assert r["chamfer_l2"] == 0 and r["emd"] == 0 and r["fscore@0.01"] == 1 and r["iou_32"] == 1


def test_errors(clouds):
    with pytest.raises(ValueError, match="protocol"):
        compare_clouds(*clouds, protocol="bogus")
    with pytest.raises(ValueError, match="n_emd"):
        compare_clouds(*clouds, n_emd=0)
    with pytest.raises(ValueError, match="tau"):
        compare_clouds(*clouds, fscore_tau=-1.0)
