import dataclasses

import numpy as np
import pytest
import torch
from torch import nn

from pc_from_image.encoding.bps import grid_points
from pc_from_image.models.completion import GridCompletion, select_keypoints
from pc_from_image.models.folding import FoldingDecoder, _Fold, patch_grid


def test_select_keypoints_matches_brute_force_with_ties():
    torch.manual_seed(0)
    conf = torch.randint(0, 5, (3, 40)).float()  # many ties
    coarse = torch.randn(3, 40, 3)
    kp, idx = select_keypoints(coarse, conf, 10)
    for b in range(3):
        want = sorted(range(40), key=lambda j: (-conf[b, j].item(), j))[:10]  # ties -> lower index
        assert idx[b].tolist() == want
        assert torch.equal(kp[b], coarse[b, want])
    kp2, idx2 = select_keypoints(coarse.clone(), conf.clone(), 10)
    assert torch.equal(idx, idx2) and torch.equal(kp, kp2)


def test_select_keypoints_gradient_reaches_selected_points_only():
    coarse = torch.randn(1, 20, 3, requires_grad=True)
    conf = torch.randn(1, 20, requires_grad=True)
    kp, idx = select_keypoints(coarse, conf, 5)
    kp.sum().backward()
    hit = torch.zeros(20, dtype=torch.bool)
    hit[idx[0]] = True
    assert bool((coarse.grad[0, hit] == 1).all()) and bool((coarse.grad[0, ~hit] == 0).all())
    assert conf.grad is None  # the selection index carries no gradient
    with pytest.raises(ValueError, match="m must be in"):
        select_keypoints(coarse, conf, 21)


@pytest.mark.parametrize("variant", [{}, {"skip": False}, {"deconv_kernel": 2}, {"norm": "group"}])
def test_grid_completion_shapes(make_config, variant):
    cfg = dataclasses.replace(make_config().completion, **variant)
    net = GridCompletion(cfg)
    enc = torch.randn(2, 16**3, 3)
    out = net(enc)
    assert out["delta"].shape == out["coarse"].shape == (2, 4096, 3)
    assert out["confidence"].shape == (2, 4096)
    assert out["keypoints"].shape == (2, 32, 3) and out["keypoint_index"].shape == (2, 32)
    assert out["points"].shape == (2, 128, 3)
    assert torch.allclose(out["coarse"], grid_points(16, None, torch.float32)[None] + out["delta"])
    assert torch.equal(out["keypoints"], out["coarse"].gather(1, out["keypoint_index"][..., None].expand(-1, -1, 3)))


def test_three_level_completion_on_k8(make_config):
    cfg = dataclasses.replace(
        make_config().completion, grid_k=8, conv_channels=(32, 64, 128), deconv_channels=(64, 32, 32), fc_sizes=(1024, 1024)
    )
    out = GridCompletion(cfg)(torch.randn(1, 512, 3))
    assert out["points"].shape == (1, 128, 3)


def test_unfolded_completion_outputs_its_key_points(make_config):
    cfg = dataclasses.replace(make_config().completion, fold=False, patch_u=1, num_keypoints=128, num_points=128)
    net = GridCompletion(cfg)
    assert not hasattr(net, "folding")
    out = net(torch.randn(2, 16**3, 3))
    assert out["points"].shape == (2, 128, 3) and torch.equal(out["points"], out["keypoints"])
    with pytest.raises(ValueError, match="patch_u must be 1"):
        dataclasses.replace(cfg, patch_u=2, num_points=512).validate()


def test_patch_grid():
    g = patch_grid(2, 0.05)
    assert torch.allclose(g, torch.tensor([[-0.05, -0.05], [0.05, -0.05], [-0.05, 0.05], [0.05, 0.05]]))
    assert patch_grid(3, 1.0).shape == (9, 2)


def test_fold_equals_linear_on_concatenation():
    torch.manual_seed(0)
    fold = _Fold(2, 7, (16, 8))
    local, key, feat = torch.randn(2, 5, 2), torch.randn(2, 5, 3), torch.randn(2, 7)
    lin = nn.Linear(12, 16)
    with torch.no_grad():
        lin.weight.copy_(torch.cat([fold.point_in.weight, fold.feature_in.weight], dim=1))
        lin.bias.copy_(fold.point_in.bias)
    want = fold.rest(torch.relu(lin(torch.cat([local, key, feat[:, None].expand(2, 5, 7)], dim=-1))))
    assert torch.allclose(fold(local, key, feat), want, atol=1e-6)


def test_folding_patches_belong_to_their_keypoint():
    dec = FoldingDecoder(6, 4, 2, (8,), 0.05)
    last = dec.fold2.rest.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    kp = torch.randn(2, 4, 3)
    out = dec(kp, torch.randn(2, 6))
    assert torch.equal(out, kp.repeat_interleave(4, dim=1))
    with pytest.raises(ValueError, match=r"keypoints must be \(B, 4, 3\)"):
        dec(torch.randn(2, 5, 3), torch.randn(2, 6))


def test_farthest_point_order_matches_brute_force():
    from pc_from_image.geometry.sampling import farthest_point_order

    rng = np.random.default_rng(0)
    pts = rng.normal(size=(30, 3))
    got = farthest_point_order(pts, 8)
    want = [0]
    for _ in range(7):
        dist = [min(float(((pts[j] - pts[i]) ** 2).sum()) for i in want) for j in range(30)]
        want.append(max(range(30), key=lambda j: (dist[j], -j)))
    assert got.tolist() == want


def test_spread_keypoints_cover_two_clusters_that_top_m_does_not(make_config):
    from pc_from_image.models.completion import select_spread_keypoints

    # 20 confident points in one tight cluster, 20 slightly less confident far away
    coarse = torch.cat([torch.randn(1, 20, 3) * 0.01, torch.randn(1, 20, 3) * 0.01 + 1.0], dim=1).requires_grad_(True)
    conf = torch.cat([torch.full((1, 20), 2.0), torch.full((1, 20), 1.0)], dim=1)
    _, top = select_keypoints(coarse, conf, 10)
    # with only 10 confident cells (logit > 0), FPS is not used: the unconfident ones are outliers
    few = torch.where(torch.arange(40) < 10, 1.0, -1.0)[None]
    _, idx_few = select_spread_keypoints(coarse, few, 10, 40)
    assert sorted(idx_few[0].tolist()) == list(range(10))
    assert bool((top < 20).all())
    kp, idx = select_spread_keypoints(coarse, conf, 10, 40)
    assert bool((idx < 20).any()) and bool((idx >= 20).any())
    assert torch.equal(kp, coarse.gather(1, idx[..., None].expand(-1, -1, 3)))
    kp.sum().backward()
    assert float(coarse.grad.sum()) == 30.0  # 10 points x 3 coordinates
    cfg = dataclasses.replace(make_config().completion, keypoint_pool=2.0)
    out = GridCompletion(cfg)(torch.randn(2, 16**3, 3))
    assert out["keypoints"].shape == (2, 32, 3) and len(set(out["keypoint_index"][0].tolist())) == 32
