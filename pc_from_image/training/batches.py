"""The batches of a run: the seeded, resumable data order, picked subsets, moving to the device.

Determinism: the order of epoch e is DistributedSampler(seed, epoch e), and a resumed run skips
the batches already done in its epoch, so (with the same thread count) N + M steps resumed
equal N + M steps in one go.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import torch
from torch.utils.data import DistributedSampler

from pc_from_image.io.errors import InputFileError


def epoch_batches(sampler: DistributedSampler, epoch: int, batch_size: int, skip: int = 0) -> list[list[int]]:
    """This rank's full batches of ``epoch`` (sampler order), without the first ``skip``."""
    sampler.set_epoch(epoch)
    order = list(sampler)
    n = len(order) // batch_size
    return [order[i * batch_size : (i + 1) * batch_size] for i in range(skip, n)]


def evenly_spaced(n_items: int, count: int) -> list[int]:
    """``count`` indices spread over range(n_items) (all of them when count is 0 or >= n_items)."""
    if count <= 0 or count >= n_items:
        return list(range(n_items))
    return sorted(set(np.linspace(0, n_items - 1, count).round().astype(int).tolist()))


def to_device(batch: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """The batch with every tensor on ``device`` (other values as they are)."""
    return {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def batch_len(batch: dict[str, Any]) -> int:
    """Samples in a collated batch: the leading size of its first tensor (batches of different
    sources carry different keys: photos, cached encodings)."""
    return int(next(v for v in batch.values() if isinstance(v, torch.Tensor)).shape[0])


class DataLoadError(ValueError):
    """A data item a DataLoader worker could not load; str() is the worker's own one-line message."""


def worker_error_line(exc: BaseException) -> str | None:
    """The one-line message of an InputFileError (e.g. data.format.ObjectFileError: a damaged
    object file) raised in a DataLoader worker, or None for any other exception.

    torch re-raises a worker's exception in the training process as ``Caught X in DataLoader
    worker process N.`` followed by the worker's traceback, whose last line is ``module.X: message``.
    Other worker exceptions (a bug) keep their traceback.
    """
    lines = [line for line in str(exc).strip().splitlines() if line.strip()]
    caught = re.match(r"Caught (\w+) in DataLoader worker process \d+", lines[0]) if lines else None
    if caught is None or caught.group(1) not in _one_line_errors(InputFileError):
        return None
    head, sep, message = lines[-1].partition(": ")
    return message.strip() if sep and re.fullmatch(r"[\w.]+", head) else None


def _one_line_errors(base: type) -> set[str]:
    # The class names of base and every subclass defined so far (the worker's class is the same one).
    return {base.__name__}.union(*(_one_line_errors(sub) for sub in base.__subclasses__()))
