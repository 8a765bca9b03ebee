"""The one input check every metric applies to a single cloud."""

from __future__ import annotations

import numpy as np


def as_cloud(name: str, x) -> np.ndarray:
    """x: (N, 3) array or tensor, N >= 1, finite -> (N, 3) float64 numpy array; else ValueError naming `name`."""
    arr = x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (N, 3) cloud, got shape {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr
