"""A mesh library rendered into the `pcfi synth` on-disk format (`pcfi render --meshes DIR`).

Like the ShapeNet adapter, everything but the shapes is data.synth's pipeline (cameras, lights,
backgrounds, material *coefficients*, GT samples from SeedSequence(seed, category, index), atomic
object files, resume); the surface colours are the model's own (data.surface). Categories are the
13 ShapeNet ones plus "other" (every `other:<name>` model; the name stays in the object entry).
Object index = rank of the model id among the category's sorted ids. Split: by model id with a
hash (u = sha256("seed/model id") in [0, 1): train below 0.8, val below 0.9, else test), so the
views of one model are never in two splits, and a model keeps its split when the library grows.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.format import MANIFEST_NAME, atomic_write_bytes, hash_unit, relabel_objects, write_manifest
from pc_from_image.data.meshlib.categories import SHAPENET_CATEGORIES, render_category
from pc_from_image.data.meshlib.library import read_library
from pc_from_image.data.meshlib.textured import read_glb
from pc_from_image.data.surface import SurfaceMaterials, surface_from_geometries

RENDER_CATEGORIES = (*SHAPENET_CATEGORIES, "other")
SOURCE_NAME = "source.json"


@dataclass(frozen=True)
class LibraryShape:
    """What data.synth.render_object needs, plus the mesh's own surface."""

    mesh: object
    part_ids: np.ndarray
    part_names: list[str]
    variant: dict
    surface: SurfaceMaterials


@functools.lru_cache(maxsize=4)
def library_index(root: str) -> dict[str, list[dict]]:
    """Render category -> the library's model entries sorted by id (cached per process)."""
    out: dict[str, list[dict]] = {c: [] for c in RENDER_CATEGORIES}
    for m in read_library(root)["models"]:
        out[render_category(m["category"])].append(m)
    return {c: sorted(ms, key=lambda m: m["id"]) for c, ms in out.items()}


@dataclass(frozen=True)
class LibraryShapes:
    """Shape function for data.synth: (category, index, seed) -> the index-th library model of
    the category (holds only the root, so it pickles small for worker processes)."""

    root: str

    def __call__(self, category: str, index: int, seed: int) -> LibraryShape:
        models = library_index(self.root).get(category, [])
        if not 0 <= index < len(models):
            raise ValueError(f"{category}: index {index} out of range for {len(models)} library models")
        entry = models[index]
        geoms = read_glb(Path(self.root, entry["file"]).read_bytes())
        mesh, part_ids, surface = surface_from_geometries(geoms)
        variant = {k: entry[k] for k in ("id", "source", "library", "name", "category", "creator", "licence", "sha256")}
        return LibraryShape(mesh, part_ids, [f"part{i:03d}" for i in range(len(geoms))], variant, surface)


@dataclass
class LibraryRenderSummary:
    """What one render_library call did."""

    root: Path
    planned: int
    written: int = 0
    skipped: int = 0  # already on disk (resumed)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (object id, error)
    views_written: int = 0
    seconds: float = 0.0
    total_bytes: int = 0
    split_counts: dict = field(default_factory=dict)
    category_counts: dict = field(default_factory=dict)

    @property
    def views_per_second(self) -> float:
        return self.views_written / self.seconds if self.seconds > 0 else 0.0


def model_split(seed: int, model_id: str, split: SplitConfig) -> str:
    """train / val / test of one library model (hash of the model id; never of a view).

    split.seed, when set, replaces seed, so renders with other --seed values keep each model's split.
    """
    u = hash_unit(seed if split.seed is None else split.seed, model_id)
    return "train" if u < split.train else ("val" if u < split.train + split.val else "test")


def _source_block(root: Path, index: dict[str, list[dict]], categories: tuple[str, ...]) -> dict:
    lists = {c: hashlib.sha256("\n".join(m["id"] for m in index[c]).encode()).hexdigest() for c in categories}
    return {"kind": "meshlib", "root": str(root), "split_rule": "hash-model-id", "model_lists": lists}


def _check_and_write_source(out: Path, source: dict) -> None:
    """Refuse a folder holding another data set, or one rendered from a library whose model list
    changed (an object index would name another model); then record this run's lists."""
    marker = out / SOURCE_NAME
    if not marker.is_file():
        if (out / MANIFEST_NAME).is_file():
            raise ValueError(f"{out} holds a data set not rendered from a mesh library (no {SOURCE_NAME}); use a new output folder")
        merged = dict(source)
    else:
        old = json.loads(marker.read_text())
        if old.get("kind") != "meshlib":
            raise ValueError(f"{out} holds a data set rendered from {old.get('kind')!r}, not a mesh library; use a new output folder")
        changed = [c for c, h in source["model_lists"].items() if c in old["model_lists"] and old["model_lists"][c] != h]
        if changed:
            raise ValueError(
                f"{out} was rendered from a library with other models in {', '.join(changed)} (object indices would name "
                "other models); use a new output folder"
            )
        merged = {**source, "model_lists": {**old["model_lists"], **source["model_lists"]}}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(marker, (json.dumps(merged, indent=1, sort_keys=True) + "\n").encode())


def render_library(
    library: str | Path,
    out: str | Path,
    cfg: SynthConfig,
    workers: int = 1,
    progress: Callable[[int, int, str], None] | None = None,
) -> LibraryRenderSummary:
    """Render every library model (of cfg.categories, empty = every category present) missing under out.

    cfg gives seed, size, views, GT points, rendering and cfg.split's fractions (its rule is
    replaced by the model-id hash); objects_per_category is decided by the library.
    """
    from pc_from_image.data.synth import build_manifest, synthesize

    library = Path(library).resolve()
    out = Path(out)
    index = library_index(str(library))
    unknown = [c for c in cfg.categories if c not in RENDER_CATEGORIES]
    if unknown:
        raise ValueError(f"unknown categories {unknown}; choose from {', '.join(RENDER_CATEGORIES)}")
    categories = tuple(c for c in (cfg.categories or RENDER_CATEGORIES) if index[c])
    if not categories:
        raise ValueError(f"{library}: the library holds no model of {', '.join(cfg.categories or RENDER_CATEGORIES)}")
    source = _source_block(library, index, categories)
    _check_and_write_source(out, source)
    shapes = LibraryShapes(str(library))
    base = dataclasses.replace(cfg, split=dataclasses.replace(cfg.split, rule="hash"))
    counts = {c: len(index[c]) for c in categories}
    # one synthesize call for all categories: one worker pool instead of one per category
    sub = dataclasses.replace(base, objects_per_category=max(counts.values()), categories=categories)
    part = synthesize(out, sub, workers=workers, progress=progress, shape_fn=shapes, category_names=RENDER_CATEGORIES, counts=counts)
    summary = LibraryRenderSummary(out, planned=sum(counts.values()))
    summary.failed.extend(part.failed)
    summary.written = part.written
    summary.views_written = part.views_written
    summary.seconds = part.seconds
    summary.skipped = summary.planned - summary.written - len(summary.failed)
    # the manifest synthesize wrote splits by object id; the final one splits by model id
    manifest = build_manifest(out, sub, categories, RENDER_CATEGORIES, "complete" if not summary.failed else "incomplete")
    labels = {
        (c, i): {"split": model_split(cfg.seed, m["id"], cfg.split), "model_id": m["id"], "library_category": m["category"],
                 "model_source": m["source"]}
        for c in categories for i, m in enumerate(index[c])
    }
    manifest = relabel_objects(manifest, labels, source)
    write_manifest(out, manifest)
    summary.total_bytes = manifest["counts"]["bytes"]
    summary.split_counts = manifest["counts"]["per_split"]
    summary.category_counts = {c: sum(v.values()) for c, v in manifest["counts"]["per_category"].items()}
    return summary
