import math

import pytest
import torch

from pc_from_image.losses.depth import center_loss, depth_grad_loss, depth_l1_loss, depth_loss


def _masked_case(seed, shape, keep_above, bad, dtype=torch.float32):
    """(pred, target, mask, target with ``bad`` outside the mask): random maps of ``shape``."""
    torch.manual_seed(seed)
    pred, target = torch.randn(*shape, dtype=dtype), torch.randn(*shape, dtype=dtype)
    mask = torch.rand(*shape) > keep_above
    target_bad = target.clone()
    target_bad[~mask] = bad
    return pred, target, mask, target_bad


def test_depth_loss_matches_loop_and_ignores_outside():
    pred, target, mask, target_bad = _masked_case(0, (2, 1, 5, 6), 0.4, float("nan"))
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
    pred, target, mask, target_bad = _masked_case(1, (2, 1, 4, 5), 0.3, float("inf"), torch.float64)
    pixels = torch.nonzero(mask).tolist()
    want = sum(abs((pred[tuple(i)] - target[tuple(i)]).item()) for i in pixels) / len(pixels)
    assert math.isclose(depth_l1_loss(pred, target_bad, mask).item(), want, rel_tol=1e-12)
    pred.requires_grad_(True)
    depth_l1_loss(pred, target_bad, mask).backward()
    sign = torch.sign(pred.detach() - target) / len(pixels)
    assert torch.allclose(pred.grad[mask], sign[mask]) and bool((pred.grad[~mask] == 0).all())
    assert depth_l1_loss(pred, target, torch.zeros_like(mask)).item() == 0.0


def _grad_loss_loop(pred, target, mask, scales):
    """depth_grad_loss written out pixel by pixel: pairs of stride-s neighbours inside the mask."""
    b, _, h, w = pred.shape
    per_scale = []
    for s in scales:
        total, count = 0.0, 0
        for n in range(b):
            for y in range(0, h, s):
                for x in range(0, w, s):
                    for y2, x2 in ((y, x + s), (y + s, x)):
                        if y2 < h and x2 < w and mask[n, 0, y, x] and mask[n, 0, y2, x2]:
                            r1 = pred[n, 0, y, x].item() - target[n, 0, y, x].item()
                            r2 = pred[n, 0, y2, x2].item() - target[n, 0, y2, x2].item()
                            total += abs(r1 - r2)
                            count += 1
        per_scale.append(total / count if count else 0.0)
    return sum(per_scale) / len(per_scale)


def test_depth_grad_loss_matches_loop_and_gradcheck():
    pred, target, mask, target_bad = _masked_case(2, (2, 1, 9, 11), 0.3, float("nan"), torch.float64)
    for scales in ((1,), (1, 2, 4), (3, 8)):
        want = _grad_loss_loop(pred, target, mask, scales)
        assert math.isclose(depth_grad_loss(pred, target_bad, mask, scales).item(), want, rel_tol=1e-12)
    # A residual constant over the object (a pure offset along the ray) costs nothing; a tilt does.
    assert depth_grad_loss(target + 0.3, target_bad, mask).item() < 1e-12
    tilt = torch.arange(11, dtype=torch.float64).expand(2, 1, 9, 11) * 0.01
    assert depth_grad_loss(target + tilt, target_bad, mask).item() > 0.01
    p = pred.clone().requires_grad_(True)
    # Away from |0| kinks (random residual differences almost surely are), the term is differentiable.
    assert torch.autograd.gradcheck(lambda q: depth_grad_loss(q, target, mask, (1, 2)), (p,))
    depth_grad_loss(p, target_bad, mask.float()).backward()
    assert torch.isfinite(p.grad).all() and bool((p.grad[~mask] == 0).all())
    assert depth_grad_loss(pred, target, torch.zeros_like(mask)).item() == 0.0
    with pytest.raises(ValueError, match="positive integers"):
        depth_grad_loss(pred, target, mask, (0,))


def test_center_loss_formula():
    K = torch.tensor([[100.0, 80.0, 16.0, 16.0]])
    t = torch.tensor([[16.0, 16.0, 3.0]])
    p = torch.tensor([[18.0, 15.0, 3.3]])
    want = (2 * 3 / 100) ** 2 + (-1 * 3 / 80) ** 2 + math.log(1.1) ** 2
    assert math.isclose(center_loss(p, t, K).item(), want, rel_tol=1e-5)
    assert center_loss(t, t, K).item() == 0.0
    with pytest.raises(ValueError, match="positive"):
        center_loss(torch.tensor([[16.0, 16.0, -1.0]]), t, K)
