"""Depth noise at a PSNR and focal errors (evaluation/perturb.py), alone and through evaluate()."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pc_from_image.evaluation.perturb import PerturbedForward, add_depth_noise, noise_sigma_for_psnr, scale_focal


def _depth_and_mask(b=3, h=40, w=50, seed=0):
    g = torch.Generator().manual_seed(seed)
    depth = torch.randn(b, 1, h, w, generator=g, dtype=torch.float64)
    mask = torch.rand(b, 1, h, w, generator=g) > 0.4
    return depth, mask


def test_sigma_matches_a_loop_over_views():
    depth, mask = _depth_and_mask()
    mask[2] = False  # an empty mask gets no noise
    got = noise_sigma_for_psnr(depth, mask, 30.0)
    for i in range(depth.shape[0]):
        inside = [float(depth[i, 0, y, x]) for y in range(depth.shape[2]) for x in range(depth.shape[3]) if mask[i, 0, y, x]]
        want = (max(inside) - min(inside)) / 10 ** (30.0 / 20.0) if inside else 0.0
        assert float(got[i]) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("psnr", [20.0, 30.0, 45.0])
def test_noisy_depth_has_the_requested_psnr(psnr):
    depth, mask = _depth_and_mask(b=2, h=300, w=300)
    noisy = add_depth_noise(depth, mask, psnr, torch.Generator().manual_seed(1))
    for i in range(2):
        m = mask[i, 0]
        err = (noisy[i, 0] - depth[i, 0])[m]
        peak = float(depth[i, 0][m].max() - depth[i, 0][m].min())
        measured = 20 * math.log10(peak / float(err.pow(2).mean().sqrt()))
        assert measured == pytest.approx(psnr, abs=0.1)
        assert torch.equal(noisy[i, 0][~m], depth[i, 0][~m])  # background untouched


def test_noise_is_reproducible_from_the_generator():
    depth, mask = _depth_and_mask()
    a = add_depth_noise(depth, mask, 25.0, torch.Generator().manual_seed(3))
    b = add_depth_noise(depth, mask, 25.0, torch.Generator().manual_seed(3))
    c = add_depth_noise(depth, mask, 25.0, torch.Generator().manual_seed(4))
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_scale_focal_changes_only_the_focal_lengths():
    K = torch.tensor([[100.0, 110.0, 32.0, 30.0], [50.0, 50.0, 16.0, 16.0]])
    out = scale_focal(K, 1.2)
    assert torch.allclose(out[:, :2], K[:, :2] * 1.2) and torch.equal(out[:, 2:], K[:, 2:])
    assert torch.equal(K[0], torch.tensor([100.0, 110.0, 32.0, 30.0]))  # input not modified
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="focal_scale"):
            scale_focal(K, bad)


def test_bad_shapes_are_value_errors():
    with pytest.raises(ValueError, match="depth_rel must be"):
        noise_sigma_for_psnr(torch.zeros(2, 5, 5), torch.zeros(2, 5, 5, dtype=torch.bool), 30.0)
    with pytest.raises(ValueError, match="mask must match"):
        noise_sigma_for_psnr(torch.zeros(2, 1, 5, 5), torch.zeros(2, 1, 4, 5, dtype=torch.bool), 30.0)


def _tiny_batch(model, seed=0):
    s = model.config.depth.input_size
    g = torch.Generator().manual_seed(seed)
    mask = torch.zeros(2, 1, s, s)
    mask[:, :, s // 4 : 3 * s // 4, s // 4 : 3 * s // 4] = 1.0
    K = torch.tensor([[1.2 * s, 1.2 * s, s / 2, s / 2]] * 2)
    return {"image": torch.randn(2, 3, s, s, generator=g), "mask": mask, "K": K}


def _tiny_model():
    from pc_from_image.config import get_preset
    from pc_from_image.models.pipeline import DepthIntermediationNet
    from pc_from_image.training.config import apply_overrides
    from tiny_model import TINY_OVERRIDES

    torch.manual_seed(0)
    return DepthIntermediationNet(apply_overrides(get_preset("cpu"), TINY_OVERRIDES)).eval()


def test_unperturbed_forward_equals_the_model_and_the_focal_error_moves_the_centre():
    model = _tiny_model()
    batch = _tiny_batch(model)
    with torch.inference_mode():
        ref = model(batch["image"], batch["mask"], batch["K"])
        same = PerturbedForward(model)(batch)
        longer = PerturbedForward(model, focal_scale=1.3)(batch)
        noisy = PerturbedForward(model, psnr_db=20.0, seed=1)(batch)
    for key in ("depth_rel", "center", "partial", "points"):
        assert torch.equal(ref[key], same[key]), key
    assert torch.allclose(longer["center"][:, 2], ref["center"][:, 2] * 1.3)
    assert torch.equal(longer["depth_rel"], ref["depth_rel"])
    assert not torch.equal(noisy["depth_rel"], ref["depth_rel"])
    assert torch.equal(noisy["center"], ref["center"])


def test_evaluate_applies_and_reports_the_perturbation(eval_data, weights, fast_options):
    from pc_from_image.evaluation.evaluate import evaluate
    from pc_from_image.evaluation.tables import header_lines

    kw = dict(split="test", limit=4, batch_size=4, device="cpu", seed=0, **fast_options)
    clean = evaluate([weights["joint"]], str(eval_data), **kw)
    noisy = evaluate([weights["joint"]], str(eval_data), depth_noise_psnr=15.0, **kw)
    again = evaluate([weights["joint"]], str(eval_data), depth_noise_psnr=15.0, **kw)
    assert clean.header["perturbation"] is None
    assert noisy.header["perturbation"] == {"depth_noise_psnr": 15.0, "focal_scale": 1.0}
    assert any("15 dB PSNR" in line for line in header_lines(noisy))
    cd = lambda r: [s["chamfer_l2"] for s in r.methods[0].samples]  # noqa: E731
    assert cd(noisy) == cd(again)  # seeded
    assert not np.allclose(cd(noisy), cd(clean))
    with pytest.raises(ValueError, match="not a psgn one"):
        evaluate([weights["psgn"]], str(eval_data), focal_scale=1.2, **kw)
    with pytest.raises(ValueError, match="focal_scale must be a positive"):
        evaluate([weights["joint"]], str(eval_data), focal_scale=0.0, **kw)


def test_depth_source_gt_completes_the_ground_truth_partial_cloud(eval_data, weights, fast_options):
    from pc_from_image.evaluation.evaluate import evaluate
    from pc_from_image.evaluation.tables import header_lines

    kw = dict(split="test", limit=4, batch_size=4, device="cpu", seed=0, **fast_options)
    pred = evaluate([weights["joint"]], str(eval_data), **kw)
    oracle = evaluate([weights["joint"], weights["pcn"]], str(eval_data), depth_source="gt", **kw)
    assert oracle.header["depth_source"] == "gt" and any("ground truth" in line for line in header_lines(oracle))
    for m in oracle.methods:
        assert all(s["depth_mae"] is None and s["chamfer_l2"] is not None for s in m.samples)
    assert [s["chamfer_l2"] for s in oracle.methods[0].samples] != [s["chamfer_l2"] for s in pred.methods[0].samples]
    with pytest.raises(ValueError, match="not a psgn one"):
        evaluate([weights["psgn"]], str(eval_data), depth_source="gt", **kw)
    with pytest.raises(ValueError, match="cannot be combined"):
        evaluate([weights["joint"]], str(eval_data), depth_source="gt", focal_scale=1.1, **kw)
    with pytest.raises(ValueError, match="depth_source must be one of"):
        evaluate([weights["joint"]], str(eval_data), depth_source="lidar", **kw)


def test_swapped_depth_forward_takes_the_truth_for_exactly_one_half():
    from pc_from_image.evaluation.perturb import SwappedDepthForward
    from pc_from_image.geometry.projection import backproject_object

    model = _tiny_model()
    batch = _tiny_batch(model)
    s = model.config.depth.input_size
    batch["gt_depth_rel"] = torch.rand(batch["mask"].shape) * (batch["mask"] > 0.5)
    batch["gt_center"] = torch.tensor([[s / 2 + 1.0, s / 2 - 2.0, 3.0]]).expand(batch["mask"].shape[0], 3).clone()
    with torch.inference_mode():
        ref = model(batch["image"], batch["mask"], batch["K"])
        true_center = SwappedDepthForward(model, "shape")(batch)
        true_depth = SwappedDepthForward(model, "center")(batch)
    assert torch.allclose(true_center["center"], batch["gt_center"], atol=1e-5)
    assert torch.equal(true_center["depth_rel"], ref["depth_rel"])
    assert torch.equal(true_depth["depth_rel"], batch["gt_depth_rel"])
    assert torch.allclose(true_depth["center"], ref["center"])
    # the partial cloud is the back-projection of the swapped pair
    partial, _ = backproject_object(batch["gt_depth_rel"][:, 0], batch["mask"][:, 0] > 0.5, batch["K"], ref["center"])
    assert torch.allclose(true_depth["partial"], partial, atol=1e-5)
    with pytest.raises(ValueError, match="keep must be one of"):
        SwappedDepthForward(model, "both")


def test_depth_source_gt_center_is_evaluated_and_named_in_the_header(eval_data, weights, fast_options):
    from pc_from_image.evaluation.evaluate import evaluate
    from pc_from_image.evaluation.tables import header_lines

    kw = dict(split="test", limit=4, batch_size=4, device="cpu", seed=0, **fast_options)
    pred = evaluate([weights["joint"]], str(eval_data), **kw)
    swapped = evaluate([weights["joint"]], str(eval_data), depth_source="gt-center", **kw)
    assert any("ground-truth centre" in line for line in header_lines(swapped))
    assert [s["chamfer_l2"] for s in swapped.methods[0].samples] != [s["chamfer_l2"] for s in pred.methods[0].samples]
    with pytest.raises(ValueError, match="cannot be combined"):
        evaluate([weights["joint"]], str(eval_data), depth_source="gt-depth", depth_noise_psnr=20.0, **kw)
