"""Where the evaluated views come from: ``--data DIR`` / ``synth:DIR`` (a rendered data set) or ``pix3d:ROOT``.

The value is parsed by data.sources.parse_data_spec (the grammar train and finetune share) with
EVAL_DATA_KINDS. A source yields the *raw* view data set (items as data.dataset.SynthDataset
documents them: image, mask, depth, K, center_uvz, points in the view object frame, category,
object), plus what the report header needs and a name for every view. The network inputs are
made from these items by training.samples.TrainingSamples, exactly as in training.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pc_from_image.data.sources import DataSpec

EVAL_DATA_KINDS = ("synth", "pix3d")  # folder:DIR has no 3D ground truth to score against
PIX3D_CATEGORY = "chair"  # the paper evaluates the chair subset of Pix3D (§4)
SYNTH_SPLITS = ("train", "val", "test")
PIX3D_SPLITS = ("train", "test")


@dataclass
class ViewSource:
    """An opened data set split: the views, their names and categories, and a header description."""

    views: Any  # torch Dataset of raw items (SynthDataset or Pix3DDataset)
    names: list[str]  # one name per item, e.g. "chair-00007/view03" or Pix3D's img path
    categories: list[str]  # one category name per item
    category_order: list[str]  # the data set's category order (table columns follow it)
    info: dict[str, Any]  # what the report header says about the data set


def open_source(
    spec: DataSpec, split: str, input_size: int, gt_points: int = 0, categories: tuple[str, ...] = (), pix3d_train_count: int = 3000
) -> ViewSource:
    """Open ``split`` of the data set; gt_points 0 = every stored GT point (Pix3D: 16384 sampled).
    input_size is the crop side Pix3D photos are cut to (synth views are resized by
    TrainingSamples). Raises FileNotFoundError / ValueError naming the data set on any problem."""
    if spec.kind not in EVAL_DATA_KINDS:
        raise ValueError(f"{spec.root}: {spec.kind} data cannot be evaluated (no 3D ground truth); give one of {EVAL_DATA_KINDS}")
    if spec.kind == "synth":
        return _open_synth(spec.root, split, gt_points, categories)
    if categories and tuple(categories) != (PIX3D_CATEGORY,):
        raise ValueError(f"{spec.root}: Pix3D is evaluated on its {PIX3D_CATEGORY!r} subset only, got categories {list(categories)}")
    return _open_pix3d(spec.root, split, input_size, gt_points, pix3d_train_count)


def _open_synth(root: Path, split: str, gt_points: int, categories: tuple[str, ...]) -> ViewSource:
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.data.format import read_manifest

    if split not in SYNTH_SPLITS:
        raise ValueError(f"{root}: split must be one of {SYNTH_SPLITS}, got {split!r}")
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such data set folder; give a folder written by `pcfi synth` / `pcfi render` (or pix3d:ROOT)")
    manifest = read_manifest(root)
    stored = int(manifest["gt_points"])
    if gt_points > stored:
        raise ValueError(f"{root}: gt_points {gt_points} is more than the {stored} GT points stored per object")
    ds = SynthDataset(root, split, categories=list(categories) or None, preload=False, n_points=gt_points or stored)
    if len(ds) == 0:
        raise ValueError(f"{root}: split {split!r} holds no views (splits: {manifest['counts']['per_split']})")
    names, cats = [], []
    for i in range(len(ds)):
        o, v = ds.locate(i)
        names.append(f"{ds.objects[o]['id']}/view{v:02d}")
        cats.append(ds.objects[o]["category"])
    info = {
        "kind": "synth",
        "root": str(root),
        "split": split,
        "manifest_seed": manifest.get("seed"),
        "status": manifest.get("status"),
        "size": int(manifest["size"]),
        "views_per_object": ds.views,
        "objects": len(ds.objects),
        "views": len(ds),
        "gt_points_stored": stored,
        "objects_per_category": {c: sum(1 for e in ds.objects if e["category"] == c) for c in ds.category_names if c in set(cats)},
    }
    return ViewSource(ds, names, cats, list(ds.category_names), info)


def _open_pix3d(root: Path, split: str, input_size: int, gt_points: int, train_count: int) -> ViewSource:
    from pc_from_image.data.adapters.pix3d import Pix3DConfig, Pix3DDataset
    from pc_from_image.data.adapters.view_crop import CropConfig

    if split not in PIX3D_SPLITS:
        raise ValueError(f"{root}: Pix3D has the splits {PIX3D_SPLITS} (paper: first 3000 chairs train, the rest test), got {split!r}")
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such Pix3D folder; give the folder holding pix3d.json")
    cfg = Pix3DConfig(train_count=train_count, crop=CropConfig(size=int(input_size)), n_points=gt_points or 16384)
    ds = Pix3DDataset(root, split, PIX3D_CATEGORY, cfg)  # its errors name pix3d.json / the missing files
    if len(ds) == 0:
        raise ValueError(f"{root}: Pix3D split {split!r} holds no {PIX3D_CATEGORY} records (the first {train_count} are train)")
    names = [str(rec["img"]) for rec in ds.records]
    info = {
        "kind": "pix3d",
        "root": str(root),
        "split": split,
        "category": PIX3D_CATEGORY,
        "train_count": cfg.train_count,
        "views": len(ds),
        "gt_points_sampled": cfg.n_points,
        "gt_seed": cfg.seed,
    }
    return ViewSource(ds, names, [PIX3D_CATEGORY] * len(ds), [PIX3D_CATEGORY], info)
