import dataclasses
import math

import pytest
import torch
from torch import nn

from pc_from_image.config import DepthNetConfig, get_preset
from pc_from_image.models.depth import DepthNet, center_features, center_from_code, code_from_center
from pc_from_image.models.vgg import VGGEncoder, load_torchvision_vgg16


def test_shapes_and_mask(tiny):
    torch.manual_seed(0)
    net = DepthNet(tiny.depth)
    img = torch.randn(2, 3, 32, 32)
    mask = torch.zeros(2, 1, 32, 32)
    mask[:, :, 8:24, 4:20] = 1
    depth, code = net(img, mask)
    assert depth.shape == (2, 1, 32, 32) and code.shape == (2, 3)
    assert bool((depth[mask == 0] == 0).all()) and bool((depth[mask == 1] != 0).any())
    with pytest.raises(ValueError, match=r"image must be \(B, 3, 32, 32\)"):
        net(torch.randn(2, 3, 64, 64), mask)


def test_encoder_resolutions_at_224():
    cfg = DepthNetConfig(input_size=224, width=0.125)
    enc = VGGEncoder(cfg, 3)
    skips, bottleneck = enc(torch.randn(1, 3, 224, 224))
    assert [s.shape[-1] for s in skips] == [224, 112, 56, 28, 14]  # conv1_2 ... conv5_3
    assert bottleneck.shape == (1, 64, 7, 7)  # pool5: the paper's "512 feature maps of size 7x7" at width 1/8


def test_paper_encoder_is_vgg16():
    # torchvision's vgg16 `features` has 14,714,688 parameters (13 convs with biases).
    cfg = dataclasses.replace(get_preset("paper").depth, norm="none")
    enc = VGGEncoder(cfg, 3)
    assert sum(p.numel() for p in enc.parameters()) == 14_714_688
    assert [c.out_channels for c in enc.convs()] == [64, 64, 128, 128, 256, 256, 256, 512, 512, 512, 512, 512, 512]


def test_center_code_rule():
    K = torch.tensor([[100.0, 90.0, 31.0, 33.0], [50.0, 50.0, 32.0, 32.0]])
    c = center_from_code(torch.zeros(2, 3), K, 64)
    assert torch.allclose(c, torch.tensor([[32.0, 32.0, 2 * 100 / 64], [32.0, 32.0, 2 * 50 / 64]]))
    code = torch.tensor([[0.1, -0.2, 0.3], [-0.5, 0.25, -0.1]])
    c = center_from_code(code, K, 64)
    assert torch.allclose(c[0], torch.tensor([32 + 3.2, 32 - 6.4, 2 * 100 / 64 * math.exp(0.3)]))
    assert torch.allclose(code_from_center(c, K, 64), code, atol=1e-6)
    # A 20 % longer focal length moves the object 20 % further along the ray.
    c2 = center_from_code(code, K * torch.tensor([1.2, 1.2, 1.0, 1.0]), 64)
    assert torch.allclose(c2[:, 2], 1.2 * c[:, 2])


def test_center_depth_fit_blends_head_and_focal():
    K = torch.tensor([[100.0, 90.0, 31.0, 33.0], [50.0, 50.0, 32.0, 32.0], [80.0, 80.0, 30.0, 30.0]])
    code = torch.tensor([[0.1, -0.2, 0.3], [-0.5, 0.25, -0.1], [0.0, 0.0, 0.0]])
    fit = (0.25, 0.05, 0.8)
    c = center_from_code(code, K, 64, fit)
    head = center_from_code(code, K, 64)
    for i in range(3):
        z_head = 2 * float(K[i, 0]) / 64 * math.exp(float(code[i, 2]))
        expected = math.exp(0.25 * math.log(z_head) + 0.05 * math.log(2 * float(K[i, 0]) / 64) + 0.8)
        assert math.isclose(float(c[i, 2]), expected, rel_tol=1e-5)
    # the fit changes the depth only, and the inverse with the same fit returns the code
    torch.testing.assert_close(c[:, :2], head[:, :2])
    torch.testing.assert_close(code_from_center(c, K, 64, fit), code, atol=1e-5, rtol=0)
    # a = 1, b = c = 0 is the head alone
    torch.testing.assert_close(center_from_code(code, K, 64, (1.0, 0.0, 0.0)), head)


def test_centre_head_starts_at_prior(tiny):
    net = DepthNet(tiny.depth)
    _, code = net(torch.randn(3, 3, 32, 32), torch.ones(3, 1, 32, 32))
    assert 0 < code.abs().max().item() < 0.05


def _torchvision_layout(bn: bool) -> nn.Sequential:
    """The module layout of torchvision's vgg16(_bn).features, built here (torchvision is not installed)."""
    layers, cin = [], 3
    for v in [64, 64, "M", 128, 128, "M", 256, 256, 256, "M", 512, 512, 512, "M", 512, 512, 512, "M"]:
        if v == "M":
            layers.append(nn.MaxPool2d(2, 2))
        else:
            layers.append(nn.Conv2d(cin, v, 3, padding=1))
            if bn:
                layers.append(nn.BatchNorm2d(v))
            layers.append(nn.ReLU(inplace=True))
            cin = v
    return nn.Sequential(*layers)


@pytest.mark.parametrize("bn", [False, True])
def test_load_torchvision_vgg16_reproduces_features(bn):
    torch.manual_seed(0)
    ref = _torchvision_layout(bn).eval()
    with torch.no_grad():
        for m in ref.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.uniform_(-0.1, 0.1)
                m.running_var.uniform_(0.5, 1.5)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.1, 0.1)
            if isinstance(m, nn.Conv2d):
                m.bias.uniform_(-0.1, 0.1)
    state = {f"features.{k}": v for k, v in ref.state_dict().items()}
    cfg = DepthNetConfig(input_size=32, norm="batch" if bn else "none", mask_channel=True)
    enc = VGGEncoder(cfg, 4)
    load_torchvision_vgg16(enc, state)
    enc.eval()
    x = torch.randn(1, 3, 32, 32)
    with torch.no_grad():
        skips, bottleneck = enc(torch.cat([x, torch.rand(1, 1, 32, 32)], dim=1))  # mask channel starts at zero weight
        want = ref(x)
        want_conv5_3 = ref[:-1](x)
    assert torch.allclose(bottleneck, want, atol=1e-5, rtol=1e-4)
    assert torch.allclose(skips[4], want_conv5_3, atol=1e-5, rtol=1e-4)


def test_load_rejects_mismatch():
    state = {f"features.{k}": v for k, v in _torchvision_layout(False).state_dict().items()}
    with pytest.raises(ValueError, match="BatchNorms"):
        load_torchvision_vgg16(VGGEncoder(DepthNetConfig(input_size=32, norm="batch"), 3), state)
    with pytest.raises(ValueError, match="width = 1.0"):
        load_torchvision_vgg16(VGGEncoder(DepthNetConfig(input_size=32, width=0.5, norm="none"), 3), state)


def test_pretrained_path_is_loaded(tmp_path):
    state = {f"features.{k}": v for k, v in _torchvision_layout(False).state_dict().items()}
    path = tmp_path / "vgg16.pth"
    torch.save(state, path)
    net = DepthNet(DepthNetConfig(input_size=32, norm="none", mask_channel=False, pretrained=str(path)))
    assert torch.equal(net.encoder.convs()[0].weight, state["features.0.weight"])


def _flip_net(tiny, flip: bool) -> DepthNet:
    torch.manual_seed(0)
    return DepthNet(dataclasses.replace(tiny.depth, flip_test=flip)).eval()


def _asymmetric_input(size: int = 32):
    g = torch.Generator().manual_seed(1)
    img = torch.randn(2, 3, size, size, generator=g)
    mask = torch.zeros(2, 1, size, size)
    mask[:, :, 6:26, 3:21] = 1  # off-centre, so the mirror image is a different input
    return img, mask


def test_flip_test_is_the_mean_of_both_passes_mapped_back(tiny):
    img, mask = _asymmetric_input()
    plain, flip = _flip_net(tiny, False), _flip_net(tiny, True)
    flip.load_state_dict(plain.state_dict())
    with torch.no_grad():
        d0, c0 = plain(img, mask)
        dm, cm = plain(img.flip(-1), mask.flip(-1))
        d, c = flip(img, mask)
    torch.testing.assert_close(d, 0.5 * (d0 + dm.flip(-1)))
    torch.testing.assert_close(c[:, 0], 0.5 * (c0[:, 0] - cm[:, 0]))  # du is mirrored
    torch.testing.assert_close(c[:, 1:], 0.5 * (c0[:, 1:] + cm[:, 1:]))
    assert not torch.allclose(d, d0)  # the two passes differ on this input, so the test can see a wrong map-back


def test_flip_test_output_is_mirror_equivariant(tiny):
    # Mirroring the input mirrors the averaged depth and the centre's u about the crop's middle:
    # u_c(mirrored) = S - u_c, which a sign error in du or a missing flip-back would break.
    img, mask = _asymmetric_input()
    net = _flip_net(tiny, True)
    K = torch.tensor([[40.0, 40.0, 16.0, 16.0]]).repeat(2, 1)
    with torch.no_grad():
        d, c = net(img, mask)
        dm, cm = net(img.flip(-1), mask.flip(-1))
    torch.testing.assert_close(dm.flip(-1), d, rtol=1e-5, atol=1e-6)
    u, um = center_from_code(c, K, 32), center_from_code(cm, K, 32)
    torch.testing.assert_close(um[:, 0], 32 - u[:, 0], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(um[:, 1:], u[:, 1:], rtol=1e-5, atol=1e-6)


def test_flip_test_leaves_training_passes_alone(tiny):
    img, mask = _asymmetric_input()
    plain, flip = _flip_net(tiny, False).train(), _flip_net(tiny, True).train()
    flip.load_state_dict(plain.state_dict())
    d0, c0 = plain(img, mask)
    d, c = flip(img, mask)
    torch.testing.assert_close(d, d0)
    torch.testing.assert_close(c, c0)


def test_center_features_against_loops():
    x = torch.randn(2, 3, 2, 2, dtype=torch.float64)
    mean = torch.tensor([[sum(float(x[b, c, i, j]) for i in range(2) for j in range(2)) / 4 for c in range(3)] for b in range(2)], dtype=torch.float64)
    torch.testing.assert_close(center_features(x, "mean"), mean)
    # grid: channel-major, then row, then column (the order the head's weights were fitted in)
    grid = torch.tensor([[float(x[b, c, i, j]) for c in range(3) for i in range(2) for j in range(2)] for b in range(2)], dtype=torch.float64)
    torch.testing.assert_close(center_features(x, "grid"), grid)
    with pytest.raises(ValueError, match="pool must be"):
        center_features(x, "max")


def test_grid_center_head_sees_where_things_are(tiny):
    # The grid head's input is the whole pool5 map (c5 x (S/32)^2 values): at S = 64 a 2 x 2 map.
    cfg = dataclasses.replace(tiny.depth, input_size=64, center_pool="grid")
    net = DepthNet(cfg).eval()
    c5 = net.encoder.out_channels
    assert net.center_head[0].in_features == c5 * 4
    assert DepthNet(dataclasses.replace(cfg, center_pool="mean")).center_head[0].in_features == c5
    with pytest.raises(ValueError, match="depth.center_pool must be one of"):
        DepthNet(dataclasses.replace(cfg, center_pool="max"))


@pytest.mark.parametrize("pool", ["mean", "grid"])
@pytest.mark.parametrize("flip", [False, True])
def test_center_code_is_the_forward_code(tiny, pool, flip):
    # The centre stage trains through center_code (no decoder): it must give exactly the code the
    # pipeline's forward uses, flip-averaged or not.
    torch.manual_seed(0)
    net = DepthNet(dataclasses.replace(tiny.depth, center_pool=pool, flip_test=flip)).eval()
    img, mask = _asymmetric_input()
    with torch.no_grad():
        _, code = net(img, mask)
        alone = net.center_code(img, mask)
    torch.testing.assert_close(alone, code)
    if flip:
        with torch.no_grad():
            single = net._center_code(img, mask)
        assert not torch.allclose(alone, single)  # the flip pass is really in it


@pytest.mark.parametrize("fit", [(0.0, 0.1, 0.8), (-0.2, 0.0, 1.0), (1.0, float("nan"), 0.0), (1.0, 0.0)])
def test_center_depth_fit_is_validated(tiny, fit):
    with pytest.raises(ValueError, match="depth.center_depth_fit must be 3 finite numbers"):
        dataclasses.replace(tiny.depth, center_depth_fit=fit).validate()


def test_offset_head_starts_as_the_network_without_it_and_adds_one_value_inside_the_mask(tiny):
    torch.manual_seed(0)
    plain = DepthNet(dataclasses.replace(tiny.depth, input_size=64)).eval()
    cfg = dataclasses.replace(tiny.depth, input_size=64, offset_head=True, offset_hidden=8)
    net = DepthNet(cfg).eval()
    c5 = net.encoder.out_channels
    assert net.offset_head[0].in_features == c5 * 4  # the pool5 map flattened, whatever the centre head pools
    missing, unexpected = net.load_state_dict(plain.state_dict(), strict=False)
    assert all(k.startswith("offset_head.") for k in missing) and missing and not unexpected
    img, mask = _asymmetric_input(64)
    with torch.no_grad():
        d0, c0 = plain(img, mask)
        d1, c1 = net(img, mask)
    torch.testing.assert_close(d1, d0)  # a zero head at the start: nothing changes
    torch.testing.assert_close(c1, c0)
    with torch.no_grad():
        net.offset_head[-1].bias.fill_(0.25)
        d2, _ = net(img, mask)
    inside = mask.bool()
    torch.testing.assert_close(d2[inside], d0[inside] + 0.25)
    assert (d2[~inside] == 0).all()
    # the last layer learns from the first step (its weight's gradient is not zero)
    net.train()
    net.offset_head[-1].bias.data.zero_()
    depth, _ = net(img, mask)
    depth.sum().backward()
    assert net.offset_head[-1].weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="depth.offset_hidden must be >= 1"):
        DepthNet(dataclasses.replace(cfg, offset_hidden=0))
