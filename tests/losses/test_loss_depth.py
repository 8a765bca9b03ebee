import math

import pytest
import torch

from pc_from_image.losses.depth import center_loss, depth_l1_loss, depth_loss


def test_depth_loss_matches_loop_and_ignores_outside():
    torch.manual_seed(0)
    pred, target = torch.randn(2, 1, 5, 6), torch.randn(2, 1, 5, 6)
    mask = torch.rand(2, 1, 5, 6) > 0.4
    target_bad = target.clone()
    target_bad[~mask] = float("nan")
    total, count = 0.0, 0
    for idx in torch.nonzero(mask).tolist():
        total += (pred[tuple(idx)] - target[tuple(idx)]).item() ** 2
        count += 1
    got = depth_loss(pred, target_bad, mask)
    assert math.isclose(got.item(), total / count, rel_tol=1e-6)
    pred.requires_grad_(True)
    depth_loss(pred, target_bad, mask.float()).backward()
    assert torch.isfinite(pred.grad).all() and bool((pred.grad[~mask] == 0).all())
    assert depth_loss(pred, target, torch.zeros_like(mask)).item() == 0.0
    with pytest.raises(ValueError, match="share a shape"):
        depth_loss(pred, target[:, 0], mask)


def test_depth_l1_loss_matches_loop_and_gradient_is_the_sign():
    torch.manual_seed(1)
    pred, target = torch.randn(2, 1, 4, 5, dtype=torch.float64), torch.randn(2, 1, 4, 5, dtype=torch.float64)
    mask = torch.rand(2, 1, 4, 5) > 0.3
    target_bad = target.clone()
    target_bad[~mask] = float("inf")
    pixels = torch.nonzero(mask).tolist()
    want = sum(abs((pred[tuple(i)] - target[tuple(i)]).item()) for i in pixels) / len(pixels)
    assert math.isclose(depth_l1_loss(pred, target_bad, mask).item(), want, rel_tol=1e-12)
    pred.requires_grad_(True)
    depth_l1_loss(pred, target_bad, mask).backward()
    sign = torch.sign(pred.detach() - target) / len(pixels)
    assert torch.allclose(pred.grad[mask], sign[mask]) and bool((pred.grad[~mask] == 0).all())
    assert depth_l1_loss(pred, target, torch.zeros_like(mask)).item() == 0.0


def test_center_loss_formula():
    K = torch.tensor([[100.0, 80.0, 16.0, 16.0]])
    t = torch.tensor([[16.0, 16.0, 3.0]])
    p = torch.tensor([[18.0, 15.0, 3.3]])
    want = (2 * 3 / 100) ** 2 + (-1 * 3 / 80) ** 2 + math.log(1.1) ** 2
    assert math.isclose(center_loss(p, t, K).item(), want, rel_tol=1e-5)
    assert center_loss(t, t, K).item() == 0.0
    with pytest.raises(ValueError, match="positive"):
        center_loss(torch.tensor([[16.0, 16.0, -1.0]]), t, K)
