"""F-score on hand-computed cases."""

import pytest
import torch

from pc_from_image.metrics.fscore import fscore, precision_recall


def _t(x):
    return torch.tensor([x], dtype=torch.float64)


def test_identical_clouds_score_one():
    a = torch.randn(1, 20, 3, dtype=torch.float64)
    assert fscore(a, a.clone(), 0.01).item() == 1.0


def test_hand_case_precision_recall():
    # pred: 4 points on the x axis; gt: 2 points. tau = 0.5.
    pred = _t([[0.0, 0, 0], [0.3, 0, 0], [2.0, 0, 0], [5.0, 0, 0]])
    gt = _t([[0.0, 0, 0], [2.4, 0, 0]])
    # pred -> gt distances: 0, 0.3, 0.4, 2.6 -> 3 of 4 below 0.5; gt -> pred: 0, 0.4 -> 2 of 2.
    p, r = precision_recall(pred, gt, 0.5)
    assert p.item() == pytest.approx(0.75) and r.item() == pytest.approx(1.0)
    assert fscore(pred, gt, 0.5).item() == pytest.approx(2 * 0.75 * 1.0 / 1.75)


def test_threshold_is_strict():
    pred = _t([[0.0, 0, 0]])
    gt = _t([[0.5, 0, 0]])
    assert fscore(pred, gt, 0.5).item() == 0.0
    assert fscore(pred, gt, 0.5000001).item() == 1.0


def test_disjoint_clouds_score_zero_not_nan():
    pred = _t([[0.0, 0, 0], [0.1, 0, 0]])
    gt = _t([[3.0, 0, 0]])
    assert fscore(pred, gt, 1.0).item() == 0.0


def test_masks_and_batch():
    pred = torch.tensor([[[0.0, 0, 0], [9.0, 9, 9]], [[0.0, 0, 0], [0.0, 0, 0.05]]], dtype=torch.float64)
    gt = torch.tensor([[[0.0, 0, 0.01]], [[5.0, 0, 0]]], dtype=torch.float64)
    vp = torch.tensor([[True, False], [True, True]])
    p, r = precision_recall(pred, gt, 0.1, vp, None)
    assert p.tolist() == [1.0, 0.0] and r.tolist() == [1.0, 0.0]


@pytest.mark.parametrize("tau", [0.0, -1.0, float("nan"), float("inf"), "0.1"])
def test_bad_tau_raises(tau):
    with pytest.raises(ValueError, match="tau"):
        fscore(torch.rand(1, 3, 3), torch.rand(1, 3, 3), tau)
