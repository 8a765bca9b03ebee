"""Net2WiderNet for the depth network: the wider network computes the same function."""

from __future__ import annotations

import pytest
import torch

from pc_from_image.config import DepthNetConfig
from pc_from_image.models.depth import DepthNet
from pc_from_image.models.widen import ChannelMap, widen_depth_net


def _trained_looking(cfg: DepthNetConfig) -> DepthNet:
    """A depth network whose BatchNorm statistics and centre head are not at their initial values."""
    torch.manual_seed(0)
    net = DepthNet(cfg)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-1, 1)
                m.running_var.uniform_(0.5, 2)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.5, 0.5)
        net.center_head[-1].weight.normal_()
        if net.offset_head is not None:
            net.offset_head[-1].weight.normal_()
            net.offset_head[-1].bias.fill_(0.3)
    return net


def _inputs(s: int) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(3)
    return torch.randn(3, 3, s, s, generator=g), (torch.rand(3, 1, s, s, generator=g) > 0.3).float()


@pytest.mark.parametrize("norm", ["batch", "none"])
@pytest.mark.parametrize("pool", ["mean", "grid"])
@pytest.mark.parametrize("mode", ["eval", "train"])
@pytest.mark.parametrize("offset", [False, True])
def test_widened_depth_net_computes_the_same_function(norm, pool, mode, offset):
    net = _trained_looking(DepthNetConfig(input_size=32, width=0.0625, center_pool=pool, norm=norm, center_hidden=8,
                                          offset_head=offset, offset_hidden=8))
    getattr(net, mode)()
    wide = widen_depth_net(net, 0.15, noise=0.0)
    assert wide.training == net.training and wide.cfg.width == 0.15
    assert sum(p.numel() for p in wide.parameters()) > 4 * sum(p.numel() for p in net.parameters())
    image, mask = _inputs(32)
    with torch.no_grad():
        (d0, c0), (d1, c1) = net(image, mask), wide(image, mask)
    torch.testing.assert_close(d1, d0, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(c1, c0, rtol=1e-4, atol=1e-4)


def test_noise_breaks_the_symmetry_of_copies_and_leaves_the_originals():
    net = _trained_looking(DepthNetConfig(input_size=32, width=0.0625, center_hidden=8)).eval()
    wide = widen_depth_net(net, 0.125, noise=0.01, seed=1)
    old_w, new_w = net.encoder.stages[0][0][0].weight.detach(), wide.encoder.stages[0][0][0].weight.detach()
    n = old_w.shape[0]
    assert torch.equal(new_w[:n], old_w)  # the narrow layer's own channels are not perturbed
    copies = new_w[n:]
    sources = [int(torch.argmin((old_w - c).flatten(1).norm(dim=1))) for c in copies]
    assert all(not torch.equal(c, old_w[j]) for c, j in zip(copies, sources))  # but their copies are
    assert all(torch.allclose(c, old_w[j], atol=0.1 * float(old_w.std())) for c, j in zip(copies, sources))
    image, mask = _inputs(32)
    with torch.no_grad():
        d0, d1 = net(image, mask)[0], wide(image, mask)[0]
    assert 0 < float((d0 - d1).abs().mean()) < 0.05 * float(d0.abs().mean())


def test_channel_map_counts_copies():
    m = ChannelMap.widen(3, 8, torch.Generator().manual_seed(0))
    assert m.old[:3].tolist() == [0, 1, 2] and m.n_old == 3 and len(m) == 8
    for j in range(8):
        assert m.count[j] == int((m.old == m.old[j]).sum())
    # consumers divide by the copies: the sum over the copies of every old channel is one
    assert torch.allclose(torch.zeros(3).index_add_(0, m.old, 1 / m.count), torch.ones(3))
    cat = m.then(ChannelMap.identity(2), offset=3)
    assert cat.old.tolist()[-2:] == [3, 4] and len(cat) == 10


def test_widen_refuses_what_it_cannot_preserve():
    net = DepthNet(DepthNetConfig(input_size=32, width=0.0625, center_hidden=8))
    with pytest.raises(ValueError, match="only grow"):
        widen_depth_net(net, 0.03)
    with pytest.raises(ValueError, match="noise"):
        widen_depth_net(net, 0.125, noise=-1)
    with pytest.raises(ValueError, match="group"):
        widen_depth_net(DepthNet(DepthNetConfig(input_size=32, width=0.0625, center_hidden=8, norm="group")), 0.125)
    with pytest.raises(ValueError, match="narrow"):
        ChannelMap.widen(4, 2, torch.Generator())
