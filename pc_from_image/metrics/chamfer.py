"""Exact nearest-neighbour distances and the Chamfer distance (paper eq. 4).

Both directions follow the same recipe: the nearest neighbour is found without gradient (scipy
cKDTree in float64 for CPU tensors, about 4x faster there than a dense distance matrix; a chunked
direct-difference ``torch.cdist`` elsewhere, e.g. on a GPU), then the squared distance to the
gathered neighbour is recomputed with gradient. The value is therefore the exact minimum (no
``|a|^2 - 2ab + |b|^2`` cancellation) and the backward pass is a cheap gather, so the functions double
as training losses.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial import cKDTree

_CHUNK_ELEMENTS = 1 << 24  # distance-matrix entries per chunk on the dense path (64 MiB in float32)


def _check_cloud(name: str, x: torch.Tensor, valid: torch.Tensor | None) -> None:
    if not isinstance(x, torch.Tensor) or x.dim() != 3 or x.shape[2] != 3:
        shape = tuple(x.shape) if isinstance(x, torch.Tensor) else type(x).__name__
        raise ValueError(f"{name} must be a (B, N, 3) tensor, got {shape}")
    if not x.is_floating_point():
        raise ValueError(f"{name} must be floating point, got {x.dtype}")
    if valid is not None and (
        not isinstance(valid, torch.Tensor) or valid.dtype != torch.bool or tuple(valid.shape) != tuple(x.shape[:2])
    ):
        got = (tuple(valid.shape), valid.dtype) if isinstance(valid, torch.Tensor) else type(valid).__name__
        raise ValueError(f"valid_{name} must be a bool tensor of shape {tuple(x.shape[:2])}, got {got}")


def _check_pair(a, b, valid_a, valid_b) -> None:
    _check_cloud("a", a, valid_a)
    _check_cloud("b", b, valid_b)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"a and b must have the same batch size, got {a.shape[0]} and {b.shape[0]}")
    if a.device != b.device:
        raise ValueError(f"a and b must be on the same device, got {a.device} and {b.device}")
    if b.shape[1] == 0 or (valid_b is not None and not bool(valid_b.any(1).all())):
        raise ValueError("every cloud in b needs at least one (valid) point")


def _indices_kdtree(a, b, valid_a, valid_b) -> torch.Tensor:
    an = a.detach().cpu().numpy()
    bn = b.detach().cpu().numpy()
    va = None if valid_a is None else valid_a.cpu().numpy()
    vb = None if valid_b is None else valid_b.cpu().numpy()
    out = np.zeros(an.shape[:2], dtype=np.int64)
    for i in range(an.shape[0]):
        keep_b = None if vb is None else np.flatnonzero(vb[i])
        cloud = bn[i] if keep_b is None else bn[i][keep_b]
        rows = slice(None) if va is None else np.flatnonzero(va[i])
        query = an[i][rows]
        if not (np.isfinite(cloud).all() and np.isfinite(query).all()):
            raise ValueError(f"cloud {i} has a NaN or inf coordinate among its valid points")
        if query.shape[0] == 0:
            continue
        _, idx = cKDTree(cloud).query(query)
        out[i, rows] = idx if keep_b is None else keep_b[idx]
    return torch.from_numpy(out).to(a.device)


def _indices_dense(a, b, valid_a, valid_b) -> torch.Tensor:
    bsz, n, _ = a.shape
    m = b.shape[1]
    step = max(1, _CHUNK_ELEMENTS // max(1, bsz * m))
    parts = []
    for s in range(0, n, step):
        d = torch.cdist(a[:, s : s + step], b, compute_mode="donot_use_mm_for_euclid_dist")
        if valid_b is not None:
            d = d.masked_fill(~valid_b[:, None, :], float("inf"))
        parts.append(d.argmin(2))
    return torch.cat(parts, 1)


@torch.no_grad()
def nearest_indices(
    a: torch.Tensor, b: torch.Tensor, valid_a: torch.Tensor | None = None, valid_b: torch.Tensor | None = None
) -> torch.Tensor:
    """Index of the nearest valid b point for every a point, without gradient.

    a: (B, N, 3), b: (B, M, 3), valid_*: (B, N) / (B, M) bool or None -> (B, N) int64. Rows of
    invalid a points are meaningless (0 on CPU).
    """
    _check_pair(a, b, valid_a, valid_b)
    if a.shape[1] == 0:
        return torch.zeros(a.shape[:2], dtype=torch.int64, device=a.device)
    if a.device.type == "cpu":
        return _indices_kdtree(a, b, valid_a, valid_b)
    return _indices_dense(a, b, valid_a, valid_b)


def _zero_invalid(x: torch.Tensor, valid: torch.Tensor | None) -> torch.Tensor:
    # NaN padding in masked-out rows would poison the gradient even when multiplied by 0.
    return x if valid is None else torch.where(valid[..., None], x, torch.zeros((), dtype=x.dtype, device=x.device))


def nearest_sq_dists(
    a: torch.Tensor, b: torch.Tensor, valid_a: torch.Tensor | None = None, valid_b: torch.Tensor | None = None
) -> torch.Tensor:
    """Squared distance from every a point to its nearest valid b point, exact and differentiable.

    a: (B, N, 3), b: (B, M, 3), valid_*: bool masks or None -> (B, N); entries of invalid a points are 0.
    """
    idx = nearest_indices(a, b, valid_a, valid_b)
    a0, b0 = _zero_invalid(a, valid_a), _zero_invalid(b, valid_b)
    nearest = torch.gather(b0, 1, idx.unsqueeze(-1).expand(-1, -1, 3))
    d = (a0 - nearest).pow(2).sum(-1)
    return d if valid_a is None else d * valid_a.to(d.dtype)


def _safe_sqrt(d: torch.Tensor) -> torch.Tensor:
    # sqrt has an infinite derivative at 0 (coincident points); use 0 there instead. d * rsqrt(d)
    # rather than sqrt(d): on CPU torch runs sqrt multi-threaded even for 1k elements, which costs
    # ~7 ms of thread wake-up when the cores are shared; rsqrt and mul stay single-threaded.
    pos = d > 0
    safe = torch.where(pos, d, torch.ones_like(d))
    return torch.where(pos, d * safe.rsqrt(), torch.zeros_like(d))


def _masked_mean(d: torch.Tensor, valid: torch.Tensor | None) -> torch.Tensor:
    if valid is None:
        return d.mean(1)
    return d.sum(1) / valid.sum(1).to(d.dtype)


def chamfer_distance(
    a: torch.Tensor,
    b: torch.Tensor,
    squared: bool = True,
    valid_a: torch.Tensor | None = None,
    valid_b: torch.Tensor | None = None,
) -> torch.Tensor:
    """Symmetric Chamfer distance per cloud pair, (B,), differentiable.

    a: (B, N, 3), b: (B, M, 3), valid_*: (B, N) / (B, M) bool or None (variable sizes).
    squared=True: paper eq. 4, mean_a min_b |a-b|^2 + mean_b min_a |a-b|^2 ("CD-L2"; published tables
    print it x1000, see metrics.report). squared=False: the Euclidean "CD-L1",
    mean_a min_b |a-b| + mean_b min_a |a-b|, the two directions summed as in PCN (Yuan et al. 2018,
    eq. 1); PoinTr / GRNet code halves this sum. The square root has zero gradient at distance 0.
    """
    _check_pair(a, b, valid_a, valid_b)
    if a.shape[1] == 0 or (valid_a is not None and not bool(valid_a.any(1).all())):
        raise ValueError("every cloud in a needs at least one (valid) point")
    d_ab = nearest_sq_dists(a, b, valid_a, valid_b)
    d_ba = nearest_sq_dists(b, a, valid_b, valid_a)
    if not squared:
        d_ab, d_ba = _safe_sqrt(d_ab), _safe_sqrt(d_ba)
    return _masked_mean(d_ab, valid_a) + _masked_mean(d_ba, valid_b)
