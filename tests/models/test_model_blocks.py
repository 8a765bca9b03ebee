"""Conv-BatchNorm folding: same outputs as the unfused blocks, for every conv kind the models use."""

import pytest
import torch
from torch import nn

from pc_from_image.models.blocks import conv2d, conv_block, deconv2d_x2, fuse_conv_batchnorm


def _randomise_bn(module: nn.Module) -> None:
    for m in module.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.running_mean.uniform_(-1.0, 1.0)
            m.running_var.uniform_(0.3, 3.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.5, 0.5)


@pytest.mark.parametrize("make, shape", [
    (lambda: conv2d(3, 5, 3, "batch"), (2, 3, 9, 9)),
    (lambda: deconv2d_x2(4, 6, "batch"), (2, 4, 5, 5)),
    (lambda: conv_block(nn.Conv3d(2, 3, 3, padding=1, bias=False), 3, "batch", 3), (1, 2, 6, 6, 6)),
    (lambda: conv_block(nn.ConvTranspose3d(2, 3, 4, stride=2, padding=1, bias=False), 3, "batch", 3), (1, 2, 4, 4, 4)),
])
def test_folded_blocks_give_the_unfused_outputs(make, shape):
    torch.manual_seed(1)
    block = nn.Sequential(make(), nn.Sequential(nn.Identity()))  # nested, as inside the networks
    _randomise_bn(block)
    block.eval()
    x = torch.randn(*shape)
    with torch.no_grad():
        ref = block(x)
        assert fuse_conv_batchnorm(block) == 1
        got = block(x)
    assert not any(isinstance(m, nn.modules.batchnorm._BatchNorm) for m in block.modules())
    torch.testing.assert_close(got, ref, rtol=1e-5, atol=1e-5)
    assert fuse_conv_batchnorm(block) == 0  # nothing left to fold


def test_group_norm_and_train_mode_are_left_alone():
    block = conv2d(3, 4, 3, "group").eval()
    assert fuse_conv_batchnorm(block) == 0
    with pytest.raises(ValueError, match="eval mode"):
        fuse_conv_batchnorm(conv2d(3, 4, 3, "batch").train())
