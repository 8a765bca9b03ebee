"""Mixed precision (``--amp``): the autocast context and float32 losses."""

from __future__ import annotations

import torch


def autocast(device: torch.device, enabled: bool):
    """fp16 on CUDA, bf16 on the CPU (the CPU has no fast fp16 kernels)."""
    dtype = torch.float16 if device.type == "cuda" else torch.bfloat16
    return torch.autocast(device_type=device.type, dtype=dtype, enabled=enabled)


def as_float32(outputs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Losses run in float32 even when the forward ran under autocast."""
    return {k: v.float() if isinstance(v, torch.Tensor) and v.is_floating_point() else v for k, v in outputs.items()}
