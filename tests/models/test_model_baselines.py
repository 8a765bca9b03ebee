import dataclasses

import pytest
import torch

from pc_from_image.config import get_preset
from pc_from_image.models.baselines.pcn import PCNCompletion, subsample_valid
from pc_from_image.models.baselines.psgn import PSGN


def test_psgn_shapes_and_branches(make_config):
    cfg = make_config()
    net = PSGN(cfg)
    img, mask = torch.randn(2, 3, 32, 32), torch.ones(2, 1, 32, 32)
    out = net(img, mask)
    assert out["points"].shape == (2, 128, 3)
    assert net.n_fc == 128 - 16
    fc_only = PSGN(dataclasses.replace(cfg, psgn=dataclasses.replace(cfg.psgn, deconv_grid=0)))
    assert fc_only(img, mask)["points"].shape == (2, 128, 3) and not hasattr(fc_only, "deconv")
    out["points"].square().sum().backward()
    assert all(p.grad is not None and bool((p.grad != 0).any()) for p in net.parameters())
    with pytest.raises(ValueError, match="deconv_grid must be 0 or a positive multiple of 4"):
        PSGN(dataclasses.replace(cfg, psgn=dataclasses.replace(cfg.psgn, deconv_grid=6)))


def test_psgn_preset_parameter_counts():
    for name in ("paper", "cpu"):
        net = PSGN(get_preset(name))
        n = sum(p.numel() for p in net.parameters())
        assert 5e6 < n < 5e7


def test_subsample_valid_matches_loop():
    torch.manual_seed(0)
    pts = torch.randn(3, 30, 3)
    valid = torch.rand(3, 30) > 0.5
    valid[2] = False
    valid[2, 7] = True  # a single valid point: repeated
    got = subsample_valid(pts, valid, 8)
    for b in range(3):
        ids = [i for i in range(30) if valid[b, i]]
        want = [ids[(j * len(ids)) // 8] for j in range(8)]
        assert torch.equal(got[b], pts[b, want])
    valid[1] = False
    with pytest.raises(ValueError, match=r"empty clouds at \[1\]"):
        subsample_valid(pts, valid, 8)


def test_pcn_shapes_and_ignores_invalid_points(make_config):
    cfg = make_config()
    net = PCNCompletion(cfg.pcn, cfg.completion).eval()
    torch.manual_seed(1)
    pts = torch.randn(2, 300, 3)
    valid = torch.rand(2, 300) > 0.3
    out = net(pts, valid)
    assert out["coarse"].shape == (2, 32, 3) and out["points"].shape == (2, 128, 3)
    junk = pts.clone()
    junk[~valid] = 100.0
    assert torch.equal(net(junk, valid)["points"], out["points"])
    assert not torch.equal(net(pts, torch.ones_like(valid))["points"], out["points"])
