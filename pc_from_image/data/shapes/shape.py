"""The generated object: a normalised mesh with per-face part ids and the variant that built it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh


@dataclass(frozen=True)
class Shape:
    """One procedural object in the canonical mesh frame.

    mesh: parts concatenated (each part closed), unit bounding sphere centred at the origin,
      +y up, front facing +z. part_ids: (F,) int64, the part (material) of each face, in
      0..len(part_names)-1. part_names: name of each part id. variant: every discrete choice
      and continuous parameter drawn (in generator units, before normalisation) plus
      'scale' (the bounding-sphere radius before normalisation). category, index, seed: the
      arguments that reproduce it.
    """

    mesh: trimesh.Trimesh
    part_ids: np.ndarray
    part_names: tuple[str, ...]
    variant: dict[str, Any]
    category: str
    index: int
    seed: int
