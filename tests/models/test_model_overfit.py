"""The whole pipeline can fit a few samples: the joint loss drives Chamfer down by >= 90 %."""

import dataclasses

import pytest
import torch

from pc_from_image.losses.joint import LossWeights, joint_loss
from pc_from_image.metrics.chamfer import chamfer_distance
from pc_from_image.models.pipeline import DepthIntermediationNet


@pytest.mark.slow
def test_overfit_four_ellipsoids(make_config, ellipsoids):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # faster than 2 on a shared 2-core machine, and reproducible
    try:
        torch.manual_seed(0)
        cfg = make_config(m=64)
        cfg.completion = dataclasses.replace(cfg.completion, width=0.5, deconv_kernel=2)
        net = DepthIntermediationNet(cfg)
        b = ellipsoids
        steps = 300
        opt = torch.optim.Adam(net.parameters(), lr=3e-3)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)

        def chamfer() -> float:
            net.eval()
            with torch.no_grad():
                out = net(b["image"], b["mask"], b["K"])
            net.train()
            return chamfer_distance(out["points"], b["gt_points"]).mean().item()

        before = chamfer()
        for _ in range(steps):
            loss, _ = joint_loss(net(b["image"], b["mask"], b["K"]), b, LossWeights.joint())
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        after = chamfer()
    finally:
        torch.set_num_threads(threads)
    assert after <= 0.1 * before, (before, after)
