"""Collect named parts and join them into one mesh with a per-face part id."""

from __future__ import annotations

import numpy as np
import trimesh


class Assembly:
    """Named parts in order of first use; several meshes may share one part (e.g. four legs)."""

    def __init__(self) -> None:
        self._parts: dict[str, list[trimesh.Trimesh]] = {}

    def add(self, name: str, *meshes: trimesh.Trimesh) -> None:
        """Append meshes to part `name` (created on first use)."""
        if not meshes:
            raise ValueError(f"part {name!r}: no meshes given")
        self._parts.setdefault(name, []).extend(meshes)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._parts)

    def build(self) -> tuple[trimesh.Trimesh, np.ndarray, tuple[str, ...]]:
        """-> (mesh with F faces, part_ids (F,) int64 in 0..n_parts-1, part names (n_parts,))."""
        if not self._parts:
            raise ValueError("assembly has no parts")
        verts, faces, ids = [], [], []
        offset = 0
        for pid, meshes in enumerate(self._parts.values()):
            for m in meshes:
                verts.append(np.asarray(m.vertices, dtype=np.float64))
                faces.append(np.asarray(m.faces, dtype=np.int64) + offset)
                ids.append(np.full(len(m.faces), pid, dtype=np.int64))
                offset += len(m.vertices)
        mesh = trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)
        return mesh, np.concatenate(ids), self.names
