import dataclasses

import pytest
import torch

from pc_from_image.config import get_preset
from pc_from_image.geometry.projection import backproject_object
from pc_from_image.losses.joint import LossWeights, joint_loss
from pc_from_image.models.pipeline import DepthIntermediationNet, centre_for_empty


def _run(net, batch):
    return net(batch["image"], batch["mask"], batch["K"])


def test_forward_shapes(tiny, ellipsoids):
    torch.manual_seed(0)
    out = _run(DepthIntermediationNet(tiny), ellipsoids)
    shapes = {k: tuple(v.shape) for k, v in out.items()}
    assert shapes == {
        "depth_rel": (4, 1, 32, 32),
        "center_code": (4, 3),
        "center": (4, 3),
        "partial": (4, 1024, 3),
        "partial_valid": (4, 1024),
        "encoding": (4, 4096, 3),
        "delta": (4, 4096, 3),
        "coarse": (4, 4096, 3),
        "confidence": (4, 4096),
        "keypoint_index": (4, 32),
        "keypoints": (4, 32, 3),
        "points": (4, 128, 3),
    }
    assert torch.equal(out["partial_valid"], ellipsoids["mask"].reshape(4, -1) > 0.5)
    assert bool((out["partial"][~out["partial_valid"]] == 0).all())


def test_partial_is_the_backprojected_prediction(tiny, ellipsoids):
    net = DepthIntermediationNet(tiny).eval()
    with torch.no_grad():
        out = _run(net, ellipsoids)
        want, _ = backproject_object(out["depth_rel"][:, 0], ellipsoids["mask"][:, 0] > 0.5, ellipsoids["K"], out["center"])
    assert torch.equal(out["partial"], want)


def test_complete_entry_on_ground_truth_partial(tiny, ellipsoids):
    net = DepthIntermediationNet(tiny)
    b = ellipsoids
    partial, valid = backproject_object(b["gt_depth_rel"][:, 0], b["mask"][:, 0] > 0.5, b["K"], b["gt_center"])
    out = net.complete(partial, valid)
    assert out["points"].shape == (4, 128, 3) and out["encoding"].shape == (4, 4096, 3)
    dense = net.complete(torch.rand(2, 50, 3) * 2 - 1)  # valid=None: all points valid
    assert dense["keypoints"].shape == (2, 32, 3)
    with pytest.raises(ValueError, match=r"partial must be \(B, P, 3\)"):
        net.complete(torch.zeros(2, 50))


def test_pcn_completion_kind(make_config, ellipsoids):
    cfg = dataclasses.replace(make_config(), completion_kind="pcn")
    out = _run(DepthIntermediationNet(cfg), ellipsoids)
    assert out["points"].shape == (4, 128, 3) and out["keypoints"].shape == (4, 32, 3)
    assert "encoding" not in out and "confidence" not in out


@pytest.mark.parametrize("name", ["paper", "cpu"])
def test_presets_forward_batch_one(name):
    cfg = get_preset(name)
    s = cfg.depth.input_size
    torch.manual_seed(0)
    net = DepthIntermediationNet(cfg).eval()
    mask = torch.zeros(1, 1, s, s)
    mask[:, :, s // 4 : 3 * s // 4, s // 3 : 2 * s // 3] = 1
    K = torch.tensor([[1.2 * s, 1.2 * s, s / 2, s / 2]])
    with torch.no_grad():
        out = net(torch.randn(1, 3, s, s), mask, K)
    assert out["depth_rel"].shape == (1, 1, s, s) and out["partial"].shape == (1, s * s, 3)
    assert out["encoding"].shape == out["coarse"].shape == (1, 32**3, 3)
    assert out["keypoints"].shape == (1, 256, 3) and out["points"].shape == (1, 1024, 3)
    assert torch.isfinite(out["points"]).all()


def test_every_parameter_gets_gradient_from_joint_loss(tiny, ellipsoids):
    torch.manual_seed(0)
    net = DepthIntermediationNet(tiny).train()
    total, parts = joint_loss(_run(net, ellipsoids), ellipsoids, LossWeights.joint())
    assert set(parts) == {"depth", "center", "chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection"}
    total.backward()
    dead = [n for n, p in net.named_parameters() if p.grad is None or not bool((p.grad != 0).any())]
    assert dead == []


@pytest.mark.parametrize("term", ["chamfer", "partial_to_full", "projection", "delta"])
def test_later_losses_reach_the_depth_network(tiny, ellipsoids, term):
    torch.manual_seed(0)
    net = DepthIntermediationNet(tiny).train()
    weights = LossWeights(**{n: 0.0 for n in ("depth", "center", "chamfer", "keypoint_chamfer", "delta", "confidence", "partial_to_full", "projection")})
    setattr(weights, term, 1.0)
    out = _run(net, ellipsoids)
    out["depth_rel"].retain_grad()
    total, _ = joint_loss(out, ellipsoids, weights)
    total.backward()
    assert out["depth_rel"].grad.abs().sum().item() > 0
    assert net.depth_net.encoder.convs()[0].weight.grad.abs().sum().item() > 0


def test_for_inference_uses_channels_last_and_gives_the_same_outputs(tiny, ellipsoids):
    torch.manual_seed(0)
    net = DepthIntermediationNet(tiny).eval()
    for m in net.modules():  # trained-looking BatchNorm statistics, so that folding them matters
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    n_bn = sum(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in net.modules())
    with torch.inference_mode():
        ref = _run(net, ellipsoids)
    assert not net.depth_net._channels_last()
    assert net.for_inference() is net and not net.training
    assert net.depth_net._channels_last()
    assert n_bn > 0 and not any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in net.modules())  # all folded
    with torch.inference_mode():
        fast = _run(net, ellipsoids)
    for key in ("depth_rel", "center", "points"):
        torch.testing.assert_close(fast[key], ref[key], rtol=1e-4, atol=1e-5)


def test_a_view_with_an_empty_mask_is_completed_from_the_centre(tiny, ellipsoids):
    net = DepthIntermediationNet(tiny).eval()
    b = ellipsoids
    partial, valid = backproject_object(b["gt_depth_rel"][:, 0], b["mask"][:, 0] > 0.5, b["K"], b["gt_center"])
    partial = partial + 0.5  # invalid points off the origin, so the fill must set the coordinate itself
    valid = valid.clone()
    valid[1] = False
    with torch.no_grad():
        out = net.complete(partial, valid)
        alone = net.complete(torch.zeros(1, 1, 3))
        others = net.complete(partial[[0, 2, 3]], valid[[0, 2, 3]])
    assert torch.equal(out["encoding"][1], alone["encoding"][0])
    assert torch.allclose(out["points"][[0, 2, 3]], others["points"], atol=1e-6)
    fixed, fixed_valid = centre_for_empty(partial, valid)
    assert fixed_valid[1].tolist() == [True] + [False] * (valid.shape[1] - 1)
    assert torch.equal(fixed[1, 0], torch.zeros(3)) and torch.equal(fixed[1, 1:], partial[1, 1:])
    assert torch.equal(fixed[[0, 2, 3]], partial[[0, 2, 3]]) and torch.equal(fixed_valid[[0, 2, 3]], valid[[0, 2, 3]])
