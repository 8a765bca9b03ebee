"""Ground-truth surface samples of an object, in its canonical frame."""

from __future__ import annotations

import numpy as np
import trimesh


def sample_surface_points(
    mesh: trimesh.Trimesh, count: int, rng: np.random.Generator, part_ids: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted i.i.d. surface samples in random order, so every prefix is itself a uniform sample.

    mesh: canonical-frame mesh with F faces; part_ids: (F,) int or None. Returns
    points (count, 3) float32 and parts (count,) int16 (the part of the face each point lies on; 0 if
    part_ids is None). Deterministic given the state of `rng`.
    """
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError("sample_surface_points needs a non-empty trimesh.Trimesh")
    if not mesh.area > 0:
        raise ValueError("mesh has zero surface area")
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=rng)
    if part_ids is None:
        parts = np.zeros(count, dtype=np.int16)
    else:
        part_ids = np.asarray(part_ids)
        if part_ids.shape != (len(mesh.faces),):
            raise ValueError(f"part_ids must have shape ({len(mesh.faces)},), got {part_ids.shape}")
        parts = part_ids[faces].astype(np.int16)
    order = rng.permutation(count)  # trimesh's sample order is not promised to be random
    return np.ascontiguousarray(points[order], dtype=np.float32), parts[order]
