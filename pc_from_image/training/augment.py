"""Photometric augmentation of training images (``TrainConfig.color_jitter``).

The depth network memorises its train objects' appearance (docs/results.md §11: the train error
falls seven times as fast as the held-out one), and real photos differ from renders in exposure,
white balance, contrast and noise. Jittering those per sample changes only the pixels, never the
geometry: mask, depth, intrinsics and GT points stay exact, so every target is still right.

All functions take and return images (3, H, W) float in [0, 1]. ``photometric_jitter`` draws one
set of factors per call from a torch generator (the global one by default, which the training
loop's checkpoints capture, so a resumed run draws the same factors).
"""

from __future__ import annotations

import math

import torch

# Rec. 601 luma weights, the grey that contrast and saturation blend towards.
LUMA = (0.299, 0.587, 0.114)

# Half-widths of the factors' ranges at strength 1: brightness and contrast x [0.7, 1.3], saturation
# x [0.6, 1.4], per-channel gain x [0.9, 1.1], gamma exp([-0.25, 0.25]), noise sigma up to 0.02.
RANGES = {"brightness": 0.3, "contrast": 0.3, "saturation": 0.4, "gain": 0.1, "log_gamma": 0.25, "noise": 0.02}


def _check_image(image: torch.Tensor) -> None:
    if image.dim() != 3 or image.shape[0] != 3:
        raise ValueError(f"image must be (3, H, W), got {tuple(image.shape)}")


def luma(image: torch.Tensor) -> torch.Tensor:
    """Grey value of every pixel: image (3, H, W) -> (1, H, W)."""
    _check_image(image)
    w = image.new_tensor(LUMA).reshape(3, 1, 1)
    return (image * w).sum(dim=0, keepdim=True)


def adjust_contrast(image: torch.Tensor, factor: float) -> torch.Tensor:
    """Blend with the image's mean grey: mean + factor (image - mean); image (3, H, W) -> (3, H, W)."""
    mean = luma(image).mean()
    return mean + factor * (image - mean)


def adjust_saturation(image: torch.Tensor, factor: float) -> torch.Tensor:
    """Blend every pixel with its own grey: grey + factor (image - grey); image (3, H, W) -> (3, H, W)."""
    grey = luma(image)
    return grey + factor * (image - grey)


def adjust_gamma(image: torch.Tensor, gamma: float) -> torch.Tensor:
    """image ** gamma on the [0, 1] range (clamped first); image (3, H, W) -> (3, H, W)."""
    return image.clamp(0.0, 1.0).pow(gamma)


def photometric_jitter(image: torch.Tensor, strength: float, generator: torch.Generator | None = None) -> torch.Tensor:
    """One random photometric change of image (3, H, W) in [0, 1] -> (3, H, W) in [0, 1].

    strength scales every range of ``RANGES`` (0 = the image unchanged, returned as is; 1 = the
    ranges as listed). Order: per-channel gain and brightness, contrast, saturation, gamma, noise.
    """
    if not 0.0 <= strength <= 2.0:  # also refuses NaN
        raise ValueError(f"color jitter strength must be in [0, 2], got {strength}")
    _check_image(image)
    if strength == 0.0:
        return image

    def uniform(half: float, n: int = 1) -> torch.Tensor:
        return (torch.rand(n, generator=generator) * 2.0 - 1.0) * half * strength

    gain = 1.0 + uniform(RANGES["gain"], 3).to(image.dtype).reshape(3, 1, 1)
    brightness = 1.0 + float(uniform(RANGES["brightness"]))
    contrast = 1.0 + float(uniform(RANGES["contrast"]))
    saturation = 1.0 + float(uniform(RANGES["saturation"]))
    gamma = math.exp(float(uniform(RANGES["log_gamma"])))
    sigma = float(torch.rand(1, generator=generator)) * RANGES["noise"] * strength
    out = (image * gain * brightness).clamp(0.0, 1.0)
    out = adjust_contrast(out, contrast).clamp(0.0, 1.0)
    out = adjust_saturation(out, saturation).clamp(0.0, 1.0)
    out = adjust_gamma(out, gamma)
    noise = torch.randn(image.shape, generator=generator, dtype=image.dtype) * sigma
    return (out + noise).clamp(0.0, 1.0)
