"""``pc_from_image.load``: the one-call entry point of the Python API."""

from __future__ import annotations

import os

from pc_from_image.inference.reconstructor import Reconstructor


def load(weights: str | os.PathLike[str] | None = None, device: str = "auto", batch_size: int = 16) -> Reconstructor:
    """The reconstructor for a checkpoint, loaded once; call ``.reconstruct(image, mask)`` on it.

    weights: a checkpoint file; None = $PCFI_WEIGHTS, else the shipped weights/pcfi-cpu-surface-mix50.pt.
    device: "auto" (CUDA when torch sees a GPU), "cpu" or "cuda". batch_size: photos per forward
    pass of ``run``. Raises ValueError (CheckpointError, one line naming the file) for a missing
    or unusable checkpoint or device.
    """
    return Reconstructor(weights, device=device, batch_size=batch_size)
