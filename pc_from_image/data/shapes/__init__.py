"""Procedural shapes in the 13 ShapeNet categories, built from primitives.

    from pc_from_image.data.shapes import CATEGORIES, generate_shape, Shape
    shape = generate_shape("chair", index=3, seed=0)

Each category module draws discrete part configurations and continuous proportions from
`np.random.default_rng([seed, category_id, index])` (never global state), builds named parts,
and the result is normalised to the unit minimum bounding sphere at the origin (+y up, front
+z). See docs/shapes.md for the variants of every category.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
import trimesh

from . import airplane, bench, cabinet, car, chair, display, lamp, loudspeaker, rifle, sofa, table, telephone, watercraft
from .bounding_sphere import normalise_vertices
from .params import Params
from .shape import Shape

__all__ = ["CATEGORIES", "Shape", "generate_shape", "variant_options"]

CATEGORIES = ("airplane", "bench", "cabinet", "car", "chair", "display", "lamp", "loudspeaker", "rifle",
              "sofa", "table", "telephone", "watercraft")

_MODULES: dict[str, ModuleType] = {
    "airplane": airplane, "bench": bench, "cabinet": cabinet, "car": car, "chair": chair,
    "display": display, "lamp": lamp, "loudspeaker": loudspeaker, "rifle": rifle, "sofa": sofa,
    "table": table, "telephone": telephone, "watercraft": watercraft,
}


def _check_category(category: str) -> int:
    if category not in _MODULES:
        raise ValueError(f"unknown category {category!r}; valid categories: {', '.join(CATEGORIES)}")
    return CATEGORIES.index(category)


def _check_count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def variant_options(category: str) -> dict[str, tuple]:
    """The top-level discrete choices of a category: name -> options (every shape records these)."""
    _check_category(category)
    return dict(_MODULES[category].VARIANTS)


def generate_shape(category: str, index: int, seed: int) -> Shape:
    """The `index`-th shape of `category` for `seed`; identical output for identical arguments."""
    category_id = _check_category(category)
    index = _check_count("index", index)
    seed = _check_count("seed", seed)
    params = Params(np.random.default_rng([seed, category_id, index]))
    assembly = _MODULES[category].build(params)
    mesh, part_ids, part_names = assembly.build()
    vertices, _, radius = normalise_vertices(mesh.vertices)
    mesh = trimesh.Trimesh(vertices, mesh.faces, process=False)
    variant = dict(params.values)
    variant["scale"] = radius
    return Shape(mesh=mesh, part_ids=part_ids, part_names=part_names, variant=variant,
                 category=category, index=index, seed=seed)
