"""Measure how varied the generated shapes are: Chamfer spreads and a 1-NN category classifier.

Chamfer here is the paper's eq. 4 (squared form): mean over P of the squared distance to the
nearest point of Q, plus the same from Q to P, on clouds in the unit-sphere canonical frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from .shape import Shape


def sample_points(mesh: trimesh.Trimesh, count: int, seed: int) -> np.ndarray:
    """Area-uniform surface samples (count, 3) drawn with np.random.default_rng(seed)."""
    if count <= 0:
        raise ValueError(f"count must be positive, got {count}")
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=np.random.default_rng(seed))
    return np.asarray(points, dtype=np.float64)


def chamfer_squared(p: np.ndarray, q: np.ndarray, tree_p: cKDTree | None = None,
                    tree_q: cKDTree | None = None) -> float:
    """Squared Chamfer distance between clouds p (N, 3) and q (M, 3); trees may be passed to reuse them."""
    if p.ndim != 2 or q.ndim != 2 or p.shape[1] != 3 or q.shape[1] != 3 or len(p) == 0 or len(q) == 0:
        raise ValueError(f"clouds must be (N>0, 3) and (M>0, 3), got {p.shape} and {q.shape}")
    tree_p = tree_p if tree_p is not None else cKDTree(p)
    tree_q = tree_q if tree_q is not None else cKDTree(q)
    d_pq, _ = tree_q.query(p)
    d_qp, _ = tree_p.query(q)
    return float(np.mean(d_pq ** 2) + np.mean(d_qp ** 2))


@dataclass(frozen=True)
class VarietyReport:
    """Per-category spread and the 1-NN classifier result.

    spread: category -> mean pairwise Chamfer between distinct instances. noise: category -> mean
    Chamfer between two independent samplings of one instance. confusion: (C, C) counts, row =
    true category of a query, column = category of its nearest reference. accuracy: trace / total.
    """

    categories: tuple[str, ...]
    spread: dict[str, float]
    noise: dict[str, float]
    confusion: np.ndarray
    accuracy: float

    def ratio(self, category: str) -> float:
        return self.spread[category] / self.noise[category]


def _clouds(shapes: list[Shape], n_points: int, seed: int, salt: int) -> list[tuple[np.ndarray, cKDTree]]:
    """One sampling per shape, each with its own generator seeded from (seed, salt, position)."""
    out = []
    for i, s in enumerate(shapes):
        x = sample_points(s.mesh, n_points, int(np.random.SeedSequence([seed, salt, i]).generate_state(1)[0]))
        out.append((x, cKDTree(x)))
    return out


def spread_and_noise(shapes: list[Shape], n_points: int, seed: int = 0) -> tuple[float, float]:
    """(mean pairwise Chamfer over distinct shapes, mean Chamfer between two samplings of the same shape)."""
    if len(shapes) < 2:
        raise ValueError(f"need at least 2 shapes, got {len(shapes)}")
    first, second = _clouds(shapes, n_points, seed, 0), _clouds(shapes, n_points, seed, 1)
    pairs = [chamfer_squared(a, b, ta, tb) for i, (a, ta) in enumerate(first) for (b, tb) in first[i + 1:]]
    same = [chamfer_squared(a, b, ta, tb) for (a, ta), (b, tb) in zip(first, second)]
    return float(np.mean(pairs)), float(np.mean(same))


def nearest_instance_confusion(shapes: dict[str, list[Shape]], n_points: int, n_reference: int,
                               seed: int = 0) -> np.ndarray:
    """1-NN by Chamfer: the first n_reference shapes of each category are references, the rest queries.

    shapes: category -> list (longer than n_reference). -> confusion (C, C) int64 counts, row = true
    category, column = category of the nearest reference, in the order of `shapes`.
    """
    cats = tuple(shapes)
    refs, queries = [], []
    for ci, c in enumerate(cats):
        if n_reference < 1 or len(shapes[c]) <= n_reference:
            raise ValueError(f"{c}: need more than n_reference={n_reference} shapes, got {len(shapes[c])}")
        clouds = _clouds(shapes[c], n_points, seed, 2 + ci)
        refs += [(ci, x, t) for x, t in clouds[:n_reference]]
        queries += [(ci, x, t) for x, t in clouds[n_reference:]]
    confusion = np.zeros((len(cats), len(cats)), dtype=np.int64)
    for ci, x, t in queries:
        dists = [chamfer_squared(x, y, t, ty) for _, y, ty in refs]
        confusion[ci, refs[int(np.argmin(dists))][0]] += 1
    return confusion


def measure_variety(shapes: dict[str, list[Shape]], n_points: int, n_reference: int, seed: int = 0) -> VarietyReport:
    """Spread / noise over all shapes of each category, and the 1-NN confusion (see above)."""
    cats = tuple(shapes)
    spread, noise = {}, {}
    for c in cats:
        spread[c], noise[c] = spread_and_noise(shapes[c], n_points, seed)
    confusion = nearest_instance_confusion(shapes, n_points, n_reference, seed)
    return VarietyReport(cats, spread, noise, confusion, float(np.trace(confusion) / confusion.sum()))
