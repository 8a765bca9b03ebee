"""Earth Mover's Distance between equal-size clouds (paper eq. 5).

EMD(a, b) = min over bijections phi of (1/s) * sum_x |x - phi(x)|^2 (mean *squared* distance).

``emd_exact`` solves the assignment with scipy's ``linear_sum_assignment`` (a shortest-augmenting-path
Jonker-Volgenant solver) on the float64 squared-distance matrix; use it for every reported number.

``emd_approx`` is a training loss: a cheap bijection found without gradient, then the mean squared
distance of the matched pairs with gradient. Because any bijection costs at least the optimum,
``emd_approx >= emd_exact`` always. The bijection: split both clouds together by a balanced k-d
partition (each cell receives the same number of points of each cloud, split at each cloud's own
median), solve every 32-point cell exactly, then ``passes`` times re-solve groups of 128 matched pairs
exactly, the groups being k-d cells of the pair midpoints in a random rotation (seeded: deterministic).
Each re-solve can only lower the cost. Measured on 1024-point pairs (bench/metrics.py, 10 random
cube pairs: mean excess over exact 4.2 %, worst 7.3 %; 10 pairs of independent surface samplings of
procedural shapes: mean 5.3 %, worst 13.5 %) at 19 ms against 53 ms for the exact solver; we state
the bound as <= 20 % (tests check it).
Alternatives measured and rejected: a vectorised torch auction with epsilon-scaling is accurate
(< 1e-4 relative) but needs thousands of bidding rounds, 5-8x slower than exact on this CPU;
Sinkhorn is 5-10x slower (docs/metrics.md); scipy's sparse LAPJVsp on k-NN graphs is no faster.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist
from scipy.spatial.transform import Rotation

from pc_from_image.metrics.validation import as_cloud

APPROX_MAX_RELATIVE_EXCESS = 0.20
"""Stated bound: (emd_approx - emd_exact) / emd_exact <= this on clouds like the bench's (measured <= 12 %)."""


def _check_equal(a: np.ndarray, b: np.ndarray) -> None:
    if a.shape[0] != b.shape[0]:
        raise ValueError(
            f"EMD needs clouds of equal size, got {a.shape[0]} and {b.shape[0]} points; "
            "resample them to a common size first (metrics.report does so with a seed)"
        )


def exact_matching(a, b) -> np.ndarray:
    """a, b: (N, 3) -> perm (N,) int64 with b[perm[i]] matched to a[i] under the optimal bijection."""
    a, b = as_cloud("a", a), as_cloud("b", b)
    _check_equal(a, b)
    rows, cols = linear_sum_assignment(cdist(a, b, "sqeuclidean"))
    perm = np.empty(a.shape[0], dtype=np.int64)
    perm[rows] = cols
    return perm


def emd_exact(a, b) -> float:
    """a, b: (N, 3) array or tensor -> exact EMD (mean squared distance under the optimal bijection)."""
    a, b = as_cloud("a", a), as_cloud("b", b)
    _check_equal(a, b)
    cost = cdist(a, b, "sqeuclidean")
    rows, cols = linear_sum_assignment(cost)
    return float(cost[rows, cols].mean())


def emd_exact_batch(a, b) -> np.ndarray:
    """a, b: (B, N, 3) -> (B,) float64 exact EMD per pair."""
    an = a.detach().cpu().numpy() if isinstance(a, torch.Tensor) else np.asarray(a)
    bn = b.detach().cpu().numpy() if isinstance(b, torch.Tensor) else np.asarray(b)
    if an.ndim != 3 or bn.ndim != 3 or an.shape[0] != bn.shape[0]:
        raise ValueError(f"a and b must be (B, N, 3) with the same B, got {an.shape} and {bn.shape}")
    return np.array([emd_exact(x, y) for x, y in zip(an, bn)], dtype=np.float64)


def _solve_cells(a, b, cells_a, cells_b, perm) -> None:
    for ia, ib in zip(cells_a, cells_b):
        rows, cols = linear_sum_assignment(cdist(a[ia], b[ib], "sqeuclidean"))
        perm[ia[rows]] = ib[cols]


def _joint_cells(a, b, leaf):
    """Balanced k-d split applied to both clouds at once -> matching lists of index arrays."""
    cells_a, cells_b = [], []
    stack = [(np.arange(len(a)), np.arange(len(b)))]
    while stack:
        ia, ib = stack.pop()
        if len(ia) <= leaf:
            cells_a.append(ia)
            cells_b.append(ib)
            continue
        pa, pb = a[ia], b[ib]
        axis = int(np.argmax(np.maximum(pa.max(0), pb.max(0)) - np.minimum(pa.min(0), pb.min(0))))
        h = len(ia) // 2
        oa, ob = np.argpartition(pa[:, axis], h), np.argpartition(pb[:, axis], h)
        stack.append((ia[oa[:h]], ib[ob[:h]]))
        stack.append((ia[oa[h:]], ib[ob[h:]]))
    return cells_a, cells_b


def _kd_cells(x, leaf):
    cells = []
    stack = [np.arange(len(x))]
    while stack:
        ii = stack.pop()
        if len(ii) <= leaf:
            cells.append(ii)
            continue
        p = x[ii]
        axis = int(np.argmax(p.max(0) - p.min(0)))
        h = len(ii) // 2
        o = np.argpartition(p[:, axis], h)
        stack.append(ii[o[:h]])
        stack.append(ii[o[h:]])
    return cells


def approx_matching(a, b, passes: int = 3, seed: int = 0, leaf: int = 32, group: int = 128) -> np.ndarray:
    """a, b: (N, 3) -> perm (N,) int64, a bijection close to optimal (see the module docstring)."""
    a, b = as_cloud("a", a), as_cloud("b", b)
    _check_equal(a, b)
    if passes < 0 or leaf < 1 or group < 2:
        raise ValueError(f"need passes >= 0, leaf >= 1, group >= 2; got {passes}, {leaf}, {group}")
    perm = np.empty(a.shape[0], dtype=np.int64)
    _solve_cells(a, b, *_joint_cells(a, b, leaf), perm)
    rng = np.random.default_rng(seed)
    for _ in range(passes):
        rot = Rotation.random(random_state=rng).as_matrix()
        cells = _kd_cells(((a + b[perm]) * 0.5) @ rot.T, group)
        _solve_cells(a, b, cells, [perm[c] for c in cells], perm)
    return perm


def emd_approx(a: torch.Tensor, b: torch.Tensor, passes: int = 3, seed: int = 0) -> torch.Tensor:
    """a, b: (B, N, 3) tensors -> (B,) approximate EMD >= exact, differentiable w.r.t. a and b."""
    for name, x in (("a", a), ("b", b)):
        if not isinstance(x, torch.Tensor) or x.dim() != 3 or x.shape[2] != 3 or not x.is_floating_point():
            raise ValueError(f"{name} must be a floating (B, N, 3) tensor, got {getattr(x, 'shape', type(x))}")
    if a.shape != b.shape:
        raise ValueError(f"a and b must have the same (B, N, 3) shape, got {tuple(a.shape)} and {tuple(b.shape)}")
    if a.shape[0] == 0:
        raise ValueError("a and b hold no cloud (B = 0)")
    perms = [approx_matching(x, y, passes=passes, seed=seed) for x, y in zip(a.detach(), b.detach())]
    idx = torch.from_numpy(np.stack(perms)).to(a.device)
    matched = torch.gather(b, 1, idx.unsqueeze(-1).expand(-1, -1, 3))
    return (a - matched).pow(2).sum(-1).mean(1)
