import math

import pytest
import torch
from torch.nn import functional as F

from pc_from_image.encoding.bps import grid_points
from pc_from_image.losses.grid_targets import confidence_loss, delta_loss, grid_targets


def test_targets_match_brute_force():
    torch.manual_seed(0)
    k = 4
    gt = torch.rand(2, 13, 3) * 2 - 1
    delta, conf = grid_targets(gt, k)
    grid = grid_points(k, None, torch.float32)
    sigma = 2.0 / k
    assert delta.shape == (2, 64, 3) and conf.shape == (2, 64)
    for b in range(2):
        for j in range(64):
            d2 = [float(((gt[b, i] - grid[j]) ** 2).sum()) for i in range(13)]
            i = min(range(13), key=lambda t: d2[t])
            assert torch.allclose(delta[b, j], gt[b, i] - grid[j], atol=1e-6)
            assert math.isclose(conf[b, j].item(), math.exp(-d2[i] / (2 * sigma**2)), rel_tol=1e-5, abs_tol=1e-7)
    _, conf_wide = grid_targets(gt, k, sigma=1.0)
    assert bool((conf_wide >= conf).all())
    with pytest.raises(ValueError, match="sigma must be > 0"):
        grid_targets(gt, k, sigma=0.0)


def test_target_is_one_on_grid_points():
    k = 4
    gt = grid_points(k, None, torch.float32)[None]
    delta, conf = grid_targets(gt, k)
    assert torch.allclose(delta, torch.zeros_like(delta)) and torch.allclose(conf, torch.ones_like(conf))


def test_head_losses():
    torch.manual_seed(1)
    pred, target = torch.randn(2, 8, 3), torch.randn(2, 8, 3)
    want = sum(float(((pred[b, j] - target[b, j]) ** 2).sum()) for b in range(2) for j in range(8)) / 16
    assert math.isclose(delta_loss(pred, target).item(), want, rel_tol=1e-6)
    logits, soft = torch.randn(2, 8), torch.rand(2, 8)
    p = torch.sigmoid(logits)
    want = -(soft * torch.log(p) + (1 - soft) * torch.log(1 - p)).mean()
    assert math.isclose(confidence_loss(logits, soft).item(), want.item(), rel_tol=1e-5)
    assert torch.allclose(confidence_loss(logits, soft), F.binary_cross_entropy(p, soft))


def test_surface_target_marks_exactly_the_cells_holding_a_sample():
    torch.manual_seed(2)
    k = 4
    gt = torch.rand(1, 9, 3) * 2 - 1
    _, conf = grid_targets(gt, k, rule="surface")
    grid = grid_points(k, None, torch.float32)
    half = 1.0 / k
    for j in range(k**3):
        holds = any(bool(((gt[0, i] - grid[j]).abs() <= half).all()) for i in range(9))
        assert conf[0, j].item() == float(holds)
    assert 0 < conf.sum() <= 9  # each sample lies in one cell (or on a shared face)
    with pytest.raises(ValueError, match="confidence target must be one of"):
        grid_targets(gt, k, rule="nearest")


def test_weighted_delta_loss_matches_loop():
    torch.manual_seed(3)
    k = 4
    target = torch.randn(2, k**3, 3) * 0.6
    pred = torch.randn(2, k**3, 3)
    far_w, cell = 0.1, 2.0 / k
    num = den = 0.0
    for b in range(2):
        for j in range(k**3):
            w = 1.0 if float(target[b, j].norm()) <= 2 * cell else far_w
            num += w * float(((pred[b, j] - target[b, j]) ** 2).sum())
            den += w
    assert math.isclose(delta_loss(pred, target, far_weight=far_w).item(), num / den, rel_tol=1e-5)
    assert math.isclose(delta_loss(pred, target, far_weight=1.0).item(), delta_loss(pred, target).item())
    with pytest.raises(ValueError, match="far_weight"):
        delta_loss(pred, target, far_weight=-1.0)


def test_pos_weight_scales_the_positive_part_only():
    torch.manual_seed(4)
    logits, target = torch.randn(3, 10), (torch.rand(3, 10) > 0.7).float()
    p = torch.sigmoid(logits)
    want = -(5.0 * target * torch.log(p) + (1 - target) * torch.log(1 - p)).mean()
    assert math.isclose(confidence_loss(logits, target, pos_weight=5.0).item(), want.item(), rel_tol=1e-5)
    logits.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: confidence_loss(x, target.double(), 3.0), (logits.detach().double().requires_grad_(),))
