"""Per-view numbers: depth errors against a pixel loop, point metrics against compare_clouds."""

import math

import numpy as np
import pytest
import torch

from pc_from_image.evaluation.per_view import POINT_KEYS, depth_errors, point_metrics
from pc_from_image.metrics.report import compare_clouds


def _naive_depth(pred_rel, pred_zc, gt_rel, gt_zc, mask):
    out_abs, out_rel = [], []
    b, _, h, w = pred_rel.shape
    for i in range(b):
        a_sum = r_sum = 0.0
        n = 0
        for y in range(h):
            for x in range(w):
                gz = float(gt_rel[i, 0, y, x]) + float(gt_zc[i])
                if not bool(mask[i, 0, y, x]) or not gz > 0:
                    continue
                pz = float(pred_rel[i, 0, y, x]) + float(pred_zc[i])
                a_sum += abs(pz - gz)
                r_sum += abs(float(pred_rel[i, 0, y, x]) - float(gt_rel[i, 0, y, x]))
                n += 1
        out_abs.append(a_sum / n if n else math.nan)
        out_rel.append(r_sum / n if n else math.nan)
    return out_abs, out_rel


def test_depth_errors_match_a_pixel_loop():
    g = torch.Generator().manual_seed(0)
    b, s = 3, 6
    pred_rel = torch.randn(b, 1, s, s, generator=g)
    gt_rel = torch.rand(b, 1, s, s, generator=g) * 2 - 1
    pred_zc = torch.tensor([2.5, 3.0, 2.0])
    gt_zc = torch.tensor([2.7, 3.1, 2.2])
    mask = torch.rand(b, 1, s, s, generator=g) > 0.4
    # Pixels in the mask without GT depth (a Pix3D mask over a spot the model misses): z = 0.
    gt_rel[0, 0, 0, :] = -gt_zc[0]
    mask[0, 0, 0, :] = True
    mask[2] = False  # a view with nothing to measure
    mae, rel = depth_errors(pred_rel, pred_zc, gt_rel, gt_zc, mask)
    want_abs, want_rel = _naive_depth(pred_rel, pred_zc, gt_rel, gt_zc, mask)
    assert mae[:2].tolist() == pytest.approx(want_abs[:2], rel=1e-12)
    assert rel[:2].tolist() == pytest.approx(want_rel[:2], rel=1e-12)
    assert math.isnan(mae[2]) and math.isnan(rel[2])
    # The centre offset enters the absolute error only.
    mae2, rel2 = depth_errors(pred_rel, pred_zc + 0.5, gt_rel, gt_zc, mask)
    assert torch.equal(rel2[:2], rel[:2]) and not torch.allclose(mae2[:2], mae[:2])


def test_depth_errors_of_the_truth_are_zero():
    gt_rel = torch.rand(2, 1, 4, 4) - 0.5
    zc = torch.tensor([3.0, 2.0])
    mask = torch.ones(2, 1, 4, 4, dtype=torch.bool)
    mae, rel = depth_errors(gt_rel, zc, gt_rel, zc, mask)
    assert mae.tolist() == [0.0, 0.0] and rel.tolist() == [0.0, 0.0]


@pytest.mark.parametrize(
    "shapes, message",
    [
        (((2, 4, 4), (2,), (2, 4, 4), (2,), (2, 4, 4)), "pred_rel must be"),
        (((2, 1, 4, 4), (2,), (2, 1, 4, 3), (2,), (2, 1, 4, 4)), "gt_rel and mask"),
        (((2, 1, 4, 4), (3,), (2, 1, 4, 4), (2,), (2, 1, 4, 4)), "pred_zc and gt_zc"),
    ],
)
def test_depth_errors_reject_bad_shapes(shapes, message):
    args = [torch.zeros(s) for s in shapes]
    args[4] = args[4].bool()
    with pytest.raises(ValueError, match=message):
        depth_errors(*args)


def test_depth_errors_need_a_bool_mask():
    z = torch.zeros(1, 1, 2, 2)
    with pytest.raises(ValueError, match="mask must be bool"):
        depth_errors(z, torch.ones(1), z, torch.ones(1), z)


@pytest.mark.parametrize("protocol", ["object", "pix3d"])
def test_point_metrics_are_compare_clouds_renamed(protocol):
    rng = np.random.default_rng(1)
    gt = rng.normal(size=(300, 3))
    gt /= np.linalg.norm(gt, axis=1, keepdims=True)
    pred = gt[:100] * 1.1 + 0.05 * rng.normal(size=(100, 3))
    got = point_metrics(pred, gt, protocol, 0.05, 64, 3, 16)
    want = compare_clouds(pred, gt, protocol=protocol, fscore_tau=0.05, n_emd=64, seed=3, iou_resolution=16)
    assert set(got) == set(POINT_KEYS)
    for key, src in [("chamfer_l2", "chamfer_l2"), ("chamfer_l1", "chamfer_l1"), ("emd", "emd"), ("iou", "iou_16"),
                     ("fscore", "fscore@0.05"), ("precision", "precision@0.05"), ("recall", "recall@0.05")]:
        assert got[key] == want[src], key
    assert 0 < got["fscore"] < 1 and got["chamfer_l2"] > 0  # a case where the numbers mean something
