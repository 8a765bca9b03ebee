"""training.augment: each photometric op against a per-pixel loop, and the jitter's contract."""

from __future__ import annotations

import pytest
import torch

from pc_from_image.training.augment import LUMA, adjust_contrast, adjust_gamma, adjust_saturation, luma, photometric_jitter


@pytest.fixture
def image() -> torch.Tensor:
    return torch.rand(3, 5, 4, generator=torch.Generator().manual_seed(3), dtype=torch.float64)


def _grey(px):
    return sum(w * c for w, c in zip(LUMA, px))


def test_luma_contrast_saturation_gamma_match_loops(image):
    _, h, w = image.shape
    pixels = {(i, j): [float(image[c, i, j]) for c in range(3)] for i in range(h) for j in range(w)}
    mean = sum(_grey(px) for px in pixels.values()) / len(pixels)
    con, sat, gam = adjust_contrast(image, 1.3), adjust_saturation(image, 0.6), adjust_gamma(image, 0.8)
    lum = luma(image)
    for (i, j), px in pixels.items():
        assert lum[0, i, j].item() == pytest.approx(_grey(px))
        for c in range(3):
            assert con[c, i, j].item() == pytest.approx(mean + 1.3 * (px[c] - mean))
            assert sat[c, i, j].item() == pytest.approx(_grey(px) + 0.6 * (px[c] - _grey(px)))
            assert gam[c, i, j].item() == pytest.approx(px[c] ** 0.8)


def test_saturation_zero_is_grey_and_one_is_identity(image):
    grey = adjust_saturation(image, 0.0)
    assert torch.allclose(grey, luma(image).expand(3, -1, -1))
    assert torch.allclose(adjust_saturation(image, 1.0), image)
    assert torch.allclose(adjust_contrast(image, 1.0), image)


def test_jitter_strength_zero_returns_the_image(image):
    assert photometric_jitter(image, 0.0) is image


def test_jitter_is_seeded_in_range_and_changes_pixels(image):
    a = photometric_jitter(image, 1.0, torch.Generator().manual_seed(5))
    b = photometric_jitter(image, 1.0, torch.Generator().manual_seed(5))
    c = photometric_jitter(image, 1.0, torch.Generator().manual_seed(6))
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert a.shape == image.shape and a.dtype == image.dtype
    assert a.min() >= 0.0 and a.max() <= 1.0
    assert (a - image).abs().mean() > 1e-3


def test_jitter_strength_bounds_the_change():
    # A mid-grey image: every op's effect is bounded by its range times the strength.
    img = torch.full((3, 8, 8), 0.5)
    gen = torch.Generator().manual_seed(0)
    small = torch.stack([(photometric_jitter(img, 0.1, gen) - img).abs().max() for _ in range(50)]).max()
    large = torch.stack([(photometric_jitter(img, 1.0, gen) - img).abs().max() for _ in range(50)]).max()
    assert small < 0.06 < large


@pytest.mark.parametrize("strength", [-0.1, 2.5, float("nan")])
def test_jitter_rejects_bad_strength(image, strength):
    with pytest.raises(ValueError, match="strength"):
        photometric_jitter(image, strength)


def test_jitter_rejects_bad_shape():
    with pytest.raises(ValueError, match=r"\(3, H, W\)"):
        photometric_jitter(torch.rand(1, 4, 4), 1.0)


def test_jittered_samples_keep_the_geometry(tiny_data, tiny_overrides):
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.samples import TrainingSamples
    from pc_from_image.training.stages import model_config_for

    model_cfg = model_config_for(TrainConfig(stage="depth", data=str(tiny_data), out="/tmp/x-never", overrides=tiny_overrides))
    views = SynthDataset(tiny_data, "train", n_points=64)
    plain = TrainingSamples(views, model_cfg)[1]
    torch.manual_seed(0)
    jittered = TrainingSamples(views, model_cfg, color_jitter=1.0)[1]
    assert not torch.equal(plain["image"], jittered["image"])
    for key in ("mask", "K", "gt_center", "gt_depth_rel", "gt_points"):
        assert torch.equal(plain[key], jittered[key]), key


def test_color_jitter_is_a_train_option(tiny_data):
    from typer.testing import CliRunner

    from pc_from_image.cli.app import app
    from pc_from_image.training.config import TrainConfig

    with pytest.raises(ValueError, match="color_jitter"):
        TrainConfig(stage="depth", data=str(tiny_data), out="/tmp/x-never", color_jitter=3.0).validate()
    with pytest.raises(ValueError, match="color_jitter"):
        TrainConfig(stage="completion", data=str(tiny_data), out="/tmp/x-never", color_jitter=0.5, completion_cache="/tmp/c").validate()
    res = CliRunner().invoke(app, ["train", "--stage", "depth", "--data", str(tiny_data), "--out", "/tmp/x-never", "--color-jitter", "-1"])
    assert res.exit_code == 2 and "color_jitter" in res.output
