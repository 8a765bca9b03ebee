"""Where networks run: the `--device` choices and the one rule that turns a choice into a torch device.

Training (one process per GPU under torchrun), evaluation and reconstruction all resolve their
device here. torch is imported inside resolve_device only, so configs can check a device name
without it (training.config and evaluation.config import no torch).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(device: str, local_rank: int = 0) -> torch.device:
    """"auto" -> cuda when torch sees a GPU, else cpu; "cuda" without a GPU is a ValueError.

    local_rank: this process's rank on its node (torchrun's LOCAL_RANK); it picks the GPU,
    modulo the GPUs present.
    """
    import torch

    if device not in DEVICES:
        raise ValueError(f"device must be one of {DEVICES}, got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: torch sees no CUDA GPU here; use --device cpu or auto")
    if device == "cpu" or not torch.cuda.is_available():
        return torch.device("cpu")
    return torch.device("cuda", local_rank % torch.cuda.device_count())
