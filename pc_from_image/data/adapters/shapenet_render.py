"""Render a ShapeNetCore tree into the `pcfi synth` on-disk format (`pcfi render --shapenet`).

Everything but the shapes is the synthetic pipeline's: data.synth.synthesize renders each
category (cameras, materials, lights, backgrounds, GT samples from SeedSequence(seed, category,
index)), writes the object files atomically and resumes; object index = the model's rank among
the synset's sorted ids. Afterwards the manifest is rewritten for all categories with the 3D-R2N2
split (which the synthetic split rules cannot express: it truncates 0.8 n), the model ids, and a
`source` block. SynthDataset reads the result like any `pcfi synth` output.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from pc_from_image.data.adapters.meshes import PART_SPLITS
from pc_from_image.data.adapters.shapenet import (
    CATEGORY_NAMES,
    MODEL_FILES,
    TO_CANONICAL,
    ShapeNetShapes,
    ShapeNetTree,
    scan_shapenet,
)
from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.format import MANIFEST_NAME, atomic_write_bytes, object_id, object_relpath, relabel_objects, write_manifest

SPLIT_RULES = ("r2n2",)
SOURCE_NAME = "source.json"


@dataclass(frozen=True)
class ShapeNetConfig:
    """Which ShapeNet tree layout and how its meshes become canonical shapes."""

    version: str = "auto"  # "auto" (from the files present), "v1" (model.obj) or "v2" (models/model_normalized.obj)
    split: str = "r2n2"  # per synset: sorted model ids, first int(0.8 n) train, the rest test
    part_split: str = "material"  # part ids from OBJ material groups, "object", "group" or "none"
    canonicalize: bool = True  # rotate to +y up / front +z (False: keep ShapeNet's axes, still unit sphere)

    def __post_init__(self) -> None:
        if self.version not in ("auto", *TO_CANONICAL):
            raise ValueError(f"version must be 'auto', 'v1' or 'v2', got {self.version!r}")
        if self.split not in SPLIT_RULES:
            raise ValueError(f"split must be one of {SPLIT_RULES}, got {self.split!r}")
        if self.part_split not in PART_SPLITS:
            raise ValueError(f"part_split must be one of {PART_SPLITS}, got {self.part_split!r}")


@dataclass
class ShapeNetRenderSummary:
    """What one render_shapenet call did."""

    root: Path
    version: str
    planned: int  # models with an OBJ in the selected categories
    written: int = 0
    skipped: int = 0  # already on disk (resumed)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (object id, error)
    missing: list[str] = field(default_factory=list)  # "<synset>/<model_id>" folders without the OBJ
    views_written: int = 0
    bytes_written: int = 0
    seconds: float = 0.0
    total_bytes: int = 0
    split_counts: dict = field(default_factory=dict)

    @property
    def views_per_second(self) -> float:
        return self.views_written / self.seconds if self.seconds > 0 else 0.0


def _model_list_digests(tree: ShapeNetTree) -> dict[str, str]:
    """sha256 of each category's sorted model ids: object index i means the same model only while it is unchanged."""
    out = {}
    for cat in tree.categories:
        ids = "\n".join(m.model_id for m in tree.models if m.category == cat)
        out[cat] = hashlib.sha256(ids.encode()).hexdigest()
    return out


def _source_block(tree: ShapeNetTree, cfg: ShapeNetConfig) -> dict:
    return {
        "kind": "shapenet",
        "root": str(tree.root),
        "version": tree.version,
        "split_rule": cfg.split,
        "part_split": cfg.part_split,
        "canonicalized": cfg.canonicalize,
        "to_canonical": TO_CANONICAL[tree.version].tolist() if cfg.canonicalize else None,
        "model_lists": _model_list_digests(tree),
        "missing": [f"{m.synset}/{m.model_id}" for m in tree.missing()],
    }


def _check_source(out: Path, source: dict) -> None:
    """Refuse an output folder that holds another data set, or one rendered with other settings / another tree.

    DIR/source.json is written before any object (data.synth rewrites the manifest during the run),
    so an interrupted ShapeNet run is recognised as such.
    """
    marker = Path(out, SOURCE_NAME)
    if not marker.is_file():
        if Path(out, MANIFEST_NAME).is_file():
            raise ValueError(f"{out} holds a data set not rendered from ShapeNet (no {SOURCE_NAME}); use a new output folder")
        return
    old = json.loads(marker.read_text())
    keys = ("kind", "version", "split_rule", "part_split", "canonicalized")
    diff = [k for k in keys if old.get(k) != source.get(k)]
    changed = [c for c, h in source["model_lists"].items() if c in old.get("model_lists", {}) and old["model_lists"][c] != h]
    if diff:
        raise ValueError(
            f"{out} holds a data set rendered from ShapeNet with different settings (differs in: {', '.join(diff)}); "
            "use a new output folder or the same options to resume"
        )
    if changed:
        raise ValueError(
            f"{out} was rendered from a ShapeNet tree with other model folders in {', '.join(changed)} "
            "(object indices would name other models); use a new output folder"
        )


def _write_source(out: Path, source: dict) -> None:
    marker = Path(out, SOURCE_NAME)
    merged = dict(source)
    if marker.is_file():  # keep the digests of categories rendered earlier into the same folder
        merged["model_lists"] = {**json.loads(marker.read_text()).get("model_lists", {}), **source["model_lists"]}
    atomic_write_bytes(marker, (json.dumps(merged, indent=1, sort_keys=True) + "\n").encode())


def apply_r2n2_manifest(manifest: dict, tree: ShapeNetTree, source: dict) -> dict:
    """Rewrite the splits, counts and object entries of a data.synth manifest for a ShapeNet tree."""
    labels = {
        (m.category, m.index): {"split": m.split, "synset": m.synset, "model_id": m.model_id} for m in tree.models
    }
    return relabel_objects(manifest, labels, source)


def render_shapenet(
    root: str | Path,
    out: str | Path,
    cfg: SynthConfig,
    shapenet: ShapeNetConfig = ShapeNetConfig(),
    workers: int = 1,
    progress: Callable[[int, int, str], None] | None = None,
) -> ShapeNetRenderSummary:
    """Render every model (of cfg.categories, empty = all 13 present) missing under `out`.

    cfg gives seed, size, views (cfg.camera), GT points and rendering; its objects_per_category
    and split are replaced (the tree decides the objects, R2N2 the split).
    """
    from pc_from_image.data.synth import build_manifest, synthesize

    out = Path(out)
    tree = scan_shapenet(root, shapenet.version, cfg.categories or None)
    present = tree.present()
    if not present:
        raise ValueError(
            f"{tree.root}: no {tree.version} model file ({MODEL_FILES[tree.version]}) in {', '.join(tree.categories)}"
        )
    source = _source_block(tree, shapenet)
    _check_source(out, source)
    _write_source(out, source)
    shapes = ShapeNetShapes(str(tree.root), tree.version, shapenet.part_split, shapenet.canonicalize)
    # "sorted" with val 0 is the closest synthetic rule; apply_r2n2_manifest overrides it anyway.
    base = dataclasses.replace(cfg, split=SplitConfig(train=0.8, val=0.0, rule="sorted"))
    missing_ids = {object_id(m.category, m.index) for m in tree.missing()}
    todo_total = sum(1 for m in present if not Path(out, object_relpath(m.category, m.index)).is_file())
    summary = ShapeNetRenderSummary(tree.root, tree.version, planned=len(present))
    summary.missing = list(source["missing"])
    done_before = 0
    for category in tree.categories:
        sub = dataclasses.replace(base, objects_per_category=tree.count(category), categories=(category,))

        def _progress(done: int, total: int, oid: str, offset: int = done_before) -> None:
            if progress is not None and oid not in missing_ids:
                progress(min(offset + done, todo_total), todo_total, oid)

        part = synthesize(out, sub, workers=workers, progress=_progress, shape_fn=shapes, category_names=CATEGORY_NAMES)
        failed = [(oid, err) for oid, err in part.failed if oid not in missing_ids]
        summary.failed.extend(failed)
        summary.written += part.written
        summary.views_written += part.views_written
        summary.bytes_written += part.bytes_written
        summary.seconds += part.seconds
        done_before += part.written + len(failed)
    # synthesize counts missing models as planned-but-not-on-disk work; they are neither written nor skipped.
    summary.skipped = summary.planned - summary.written - len(summary.failed)
    full = dataclasses.replace(
        base, objects_per_category=max(tree.count(c) for c in tree.categories), categories=tree.categories
    )
    status = "complete" if not summary.failed else "incomplete"
    manifest = build_manifest(out, full, tree.categories, CATEGORY_NAMES, status)
    write_manifest(out, apply_r2n2_manifest(manifest, tree, source))
    summary.total_bytes = manifest["counts"]["bytes"]
    summary.split_counts = manifest["counts"]["per_split"]
    return summary
