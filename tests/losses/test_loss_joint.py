import math

import pytest
import torch

from pc_from_image.losses.chamfer import chamfer_loss
from pc_from_image.losses.depth import center_loss, depth_loss
from pc_from_image.losses.grid_targets import confidence_loss, delta_loss, grid_targets
from pc_from_image.losses.joint import LossWeights, joint_loss
from pc_from_image.losses.refinement import partial_to_full_loss, projection_loss


def _fake(k=4, s=8):
    torch.manual_seed(0)
    outputs = {
        "depth_rel": torch.randn(2, 1, s, s),
        "center": torch.tensor([[4.0, 4.2, 2.5], [3.9, 4.0, 2.8]]),
        "points": torch.randn(2, 16, 3) * 0.7,
        "keypoints": torch.randn(2, 4, 3),
        "delta": torch.randn(2, k**3, 3),
        "coarse": torch.randn(2, k**3, 3),
        "confidence": torch.randn(2, k**3),
        "partial": torch.randn(2, s * s, 3),
        "partial_valid": torch.rand(2, s * s) > 0.5,
    }
    mask = torch.zeros(2, 1, s, s)
    mask[:, :, 2:6, 2:7] = 1
    batch = {
        "mask": mask,
        "K": torch.tensor([[10.0, 10.0, 4.0, 4.0], [9.0, 9.0, 4.0, 4.0]]),
        "gt_depth_rel": torch.randn(2, 1, s, s),
        "gt_center": torch.tensor([[4.0, 4.0, 2.6], [4.0, 4.0, 2.6]]),
        "gt_points": torch.randn(2, 20, 3) * 0.7,
    }
    return outputs, batch


def test_joint_is_weighted_sum_of_terms():
    o, b = _fake()
    w = LossWeights(depth=0.5, center=2.0, chamfer=3.0, keypoint_chamfer=0.25, delta=1.5, confidence=0.7, partial_to_full=0.3, projection=4.0)
    total, parts = joint_loss(o, b, w)
    d_t, c_t = grid_targets(b["gt_points"], 4)
    want = {
        "depth": depth_loss(o["depth_rel"], b["gt_depth_rel"], b["mask"]),
        "center": center_loss(o["center"], b["gt_center"], b["K"]),
        "chamfer": chamfer_loss(o["points"], b["gt_points"]),
        "keypoint_chamfer": chamfer_loss(o["keypoints"], b["gt_points"]),
        "delta": delta_loss(o["delta"], d_t),
        "confidence": confidence_loss(o["confidence"], c_t),
        "partial_to_full": partial_to_full_loss(o["partial"], o["partial_valid"], o["points"]),
        "projection": projection_loss(o["points"], o["center"], b["K"], b["mask"]),
    }
    assert set(parts) == set(want)
    for name, value in want.items():
        assert math.isclose(parts[name].item(), value.item(), rel_tol=1e-6), name
    assert all(v.item() > 0 for v in want.values())
    assert math.isclose(total.item(), sum(getattr(w, n) * v.item() for n, v in want.items()), rel_tol=1e-6)


def test_stage_weights_skip_terms_and_their_keys():
    o, b = _fake()
    _, parts = joint_loss({"depth_rel": o["depth_rel"], "center": o["center"]}, b, LossWeights.depth_stage())
    assert set(parts) == {"depth", "center"}
    comp_out = {k: o[k] for k in ("points", "keypoints", "delta", "coarse", "confidence")}
    _, parts = joint_loss(comp_out, {"gt_points": b["gt_points"]}, LossWeights.completion_stage())
    assert set(parts) == {"chamfer", "keypoint_chamfer", "delta", "confidence"}
    assert set(joint_loss(o, b, LossWeights.joint())[1]) == set(LossWeights.term_names()) - {"coverage", "depth_l1", "depth_grad"}  # coverage, depth_l1, depth_grad: off unless asked


def test_missing_key_and_all_zero_messages():
    o, b = _fake()
    del o["partial"]
    with pytest.raises(ValueError, match="'partial_to_full' has a non-zero weight but outputs has no 'partial'"):
        joint_loss(o, b, LossWeights())
    zero = LossWeights().without_terms()
    with pytest.raises(ValueError, match="all loss weights are zero"):
        joint_loss(o, b, zero)
