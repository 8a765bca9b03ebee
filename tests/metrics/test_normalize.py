"""Normalisation protocols: definitions and invariances of the metrics they imply."""

import numpy as np
import pytest

from pc_from_image.metrics.normalize import PROTOCOLS, bbox_normalize, get_protocol, normalize_pair
from pc_from_image.metrics.report import compare_clouds


@pytest.fixture
def pair():
    rng = np.random.default_rng(0)
    gt = rng.normal(size=(300, 3)) * [0.5, 0.2, 0.3]
    pred = gt[:256] + 0.03 * rng.normal(size=(256, 3))
    return pred, gt


def test_pix3d_bbox_is_centred_with_longest_side_one(pair):
    for cloud in normalize_pair(*pair, "pix3d"):
        lo, hi = cloud.min(0), cloud.max(0)
        np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-15)
        assert (hi - lo).max() == pytest.approx(1.0)


def test_object_protocol_puts_gt_in_its_unit_sphere_and_moves_pred_alike(pair):
    pred, gt = pair
    p, g = normalize_pair(pred, gt, "object")
    radii = np.linalg.norm(g, axis=1)
    assert radii.max() == pytest.approx(1.0, abs=1e-9)
    # The ball is minimal: at least two GT points touch its surface.
    assert np.count_nonzero(radii > 1 - 1e-9) >= 2
    # One similarity transform for both: relative offsets scale uniformly.
    scale = np.linalg.norm(g[0] - g[1]) / np.linalg.norm(gt[0] - gt[1])
    np.testing.assert_allclose(p - g[:256], (pred - gt[:256]) * scale, atol=1e-12)


def test_object_protocol_is_identity_on_a_cloud_already_in_its_unit_sphere():
    gt = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 0.5, 0], [0, 0, -0.3]])
    pred = np.array([[0.2, 0.1, 0.0]])
    p, g = normalize_pair(pred, gt, "object")
    np.testing.assert_allclose(g, gt, atol=1e-12)
    np.testing.assert_allclose(p, pred, atol=1e-12)


def _metrics(pred, gt, protocol):
    r = compare_clouds(pred, gt, protocol=protocol, fscore_tau=0.05)
    return {k: v for k, v in r.items() if isinstance(v, float)}


def test_pix3d_metrics_ignore_translation_and_scale_of_each_cloud(pair):
    pred, gt = pair
    base = _metrics(pred, gt, "pix3d")
    moved = _metrics(pred * 3.0 + [1, -2, 5], gt * 0.2 - [4, 0, 1], "pix3d")
    assert base.keys() == moved.keys() and len(base) >= 7
    for k in base:
        assert moved[k] == pytest.approx(base[k], rel=1e-9, abs=1e-12), k


def test_object_metrics_ignore_a_common_similarity_but_see_a_relative_offset(pair):
    pred, gt = pair
    base = _metrics(pred, gt, "object")
    both = _metrics(pred * 2.5 + [1, 2, 3], gt * 2.5 + [1, 2, 3], "object")
    for k in base:
        assert both[k] == pytest.approx(base[k], rel=1e-9, abs=1e-12), k
    shifted = _metrics(pred + [0.2, 0, 0], gt, "object")
    assert shifted["chamfer_l2"] > 2 * base["chamfer_l2"]


def test_protocol_registry_and_errors():
    assert get_protocol("object").grid_lo == -1.0 and get_protocol("pix3d").grid_hi == 0.5
    assert set(PROTOCOLS) == {"object", "pix3d", "none"}
    with pytest.raises(ValueError, match="valid: object, pix3d, none"):
        get_protocol("shapenet")
    with pytest.raises(ValueError, match="coincide"):
        bbox_normalize(np.ones((4, 3)))
    with pytest.raises(ValueError, match="radius 0"):
        normalize_pair(np.zeros((2, 3)), np.ones((3, 3)), "object")
    with pytest.raises(ValueError):
        normalize_pair(np.zeros((2, 2)), np.ones((3, 3)), "none")
