"""Cached inputs of the completion stage: grid encodings of partial clouds and grid targets.

The completion stage trains on partial clouds back-projected from ground-truth depth, or, with
``CacheSpec.depth_from``, from the depth and centre a frozen trained depth network predicts (the
inputs the completion meets in the full pipeline, errors included). Their BPS
encoding and the grid-head targets of the complete cloud are deterministic per view, and
computing them cost more than the 3D CNN's step (0.75 s + 0.59 s of a 2.5 s batch of 8, measured
on the first shipped model). A cache computes them once and stores them as memory-mapped arrays,
so a completion step is the network and its losses only.

Layout of one split folder (V cached views, k^3 grid cells, P Chamfer points):

    encoding.npy (V, k^3, 3) float16   BPS encoding of the partial cloud (view object frame)
    delta.npy    (V, k^3, 3) float16   BPS encoding of the GT complete cloud (the delta target;
                                       the confidence target is a function of it)
    points.npy   (V, P, 3) float16     GT surface samples for the Chamfer terms
    category.npy (V,) int64, source.npy (V,) int64 (index of the view in the data set's split)
    meta.json    what was cached from which data set, and how many views are done (resume)

float16 keeps ~3 significant digits: 1e-3 object units at most here, 1/60 of a cell at k = 32.
The targets use ``TARGET_POINTS`` stored surface samples, denser than the 2 048 a training step
reads: about 4 per surface cell of a 32^3 grid, so a cell "holds surface" when it does.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.encoding.bps import bps_encode
from pc_from_image.geometry.projection import backproject_object

_ARRAYS = ("encoding", "delta", "points")
TARGET_POINTS = 4096  # GT samples the grid targets come from (at most the data set's stored count)
META = "meta.json"


@dataclass
class CacheSpec:
    """What one split of a completion cache holds; a cache is reused only when this matches."""

    data: str  # the data set folder it was computed from (as given)
    split: str  # train | val | test
    grid_k: int  # k of the grid encoding
    views_per_object: int  # evenly spaced views of each object (0 = all)
    target_points: int  # GT samples the grid targets are computed from
    points: int  # GT samples stored per view for the Chamfer terms
    max_encoded_points: int  # as CompletionConfig.max_encoded_points (0 = every partial point)
    input_size: int  # S of the depth maps that are back-projected (the model's input size)
    depth_from: str = ""  # checkpoint whose depth network (eval mode) predicts the partial clouds; "" = ground-truth depth and centre


def picked_views(n_objects: int, views: int, per_object: int) -> np.ndarray:
    """Data-set indices of ``per_object`` evenly spaced views of each object (object-major); 0 = all."""
    if per_object < 0 or per_object > views:
        raise ValueError(f"views_per_object must be in 0..{views}, got {per_object}")
    take = np.arange(views) if per_object in (0, views) else np.linspace(0, views - 1, per_object).round().astype(np.int64)
    return (np.arange(n_objects)[:, None] * views + take[None, :]).reshape(-1)


def build_split(
    spec: CacheSpec, folder: Path, model_cfg: Any, progress: Callable[[int, int], None] | None = None, chunk: int = 64
) -> Path:
    """Compute (or finish) one split of the cache in ``folder``; returns the folder.

    Resumable: meta.json counts the views written so far, and a rerun with the same spec continues
    there. A folder holding another spec is a ValueError (delete it or pick another folder).
    """
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.samples import TrainingSamples

    folder.mkdir(parents=True, exist_ok=True)
    meta_path = folder / META
    views = SynthDataset(spec.data, spec.split, preload=False, n_points=spec.target_points)
    samples = TrainingSamples(views, model_cfg)
    index = picked_views(len(views.objects), views.views, spec.views_per_object)
    n, k3 = len(index), spec.grid_k**3
    done = 0
    if meta_path.exists():
        meta = json.loads(meta_path.read_text())
        if not _same_spec(meta.get("spec"), spec):
            raise ValueError(
                f"{folder} holds a completion cache of {meta.get('spec')}, not {asdict(spec)}; delete it or pick another folder"
            )
        done = int(meta["done"])
    shapes = {"encoding": (n, k3, 3), "delta": (n, k3, 3), "points": (n, spec.points, 3)}
    mode = "r+" if done else "w+"
    arrays = {name: np.lib.format.open_memmap(folder / f"{name}.npy", mode=mode, dtype=np.float16, shape=shapes[name]) for name in _ARRAYS}
    depth_model = _frozen_pipeline(spec) if spec.depth_from else None
    for i in range(done, n, chunk):
        for j in range(i, min(i + chunk, n)):
            item = samples[int(index[j])]
            partial, valid = _partial(item, depth_model)
            enc = bps_encode(partial, spec.grid_k, valid, workers=1, max_points=spec.max_encoded_points)
            dense = item["gt_points"][None]
            delta = bps_encode(dense, spec.grid_k, None, workers=1)
            arrays["encoding"][j] = enc[0].numpy()
            arrays["delta"][j] = delta[0].numpy()
            # The first P of the shuffled stored samples are an unbiased subset of the surface.
            arrays["points"][j] = dense[0, : spec.points].numpy()
        end = min(i + chunk, n)
        for a in arrays.values():
            a.flush()
        _write_meta(meta_path, spec, end, n)
        if progress is not None:
            progress(end, n)
    _write_meta(meta_path, spec, n, n)  # also for an empty split, which the loop never reaches
    # The categories are cheap to recompute and stored whole at the end so a resumed build has them.
    np.save(folder / "category.npy", np.asarray(views.item_categories())[index])
    np.save(folder / "source.npy", index)
    return folder


def _frozen_pipeline(spec: CacheSpec) -> torch.nn.Module:
    """The network of the checkpoint ``spec.depth_from``, eval mode (a CheckpointError names a bad file)."""
    from pc_from_image.models.build import load_model

    model, _ = load_model(spec.depth_from)
    size = model.config.depth.input_size
    if size != spec.input_size:
        raise ValueError(f"{spec.depth_from}: its depth network takes {size}x{size} images, this cache {spec.input_size}; use a checkpoint of the same preset")
    return model


@torch.no_grad()
def _partial(item: dict[str, torch.Tensor], model: torch.nn.Module | None) -> tuple[torch.Tensor, torch.Tensor]:
    """(partial (1, S*S, 3), valid (1, S*S)) of one training sample: from its ground-truth depth and
    centre, or from what ``model``'s depth network predicts for its image and mask, back-projected as
    the pipeline does (DepthIntermediationNet.partial_from_depth)."""
    mask, K = item["mask"][None], item["K"][None]
    if model is None:
        return backproject_object(item["gt_depth_rel"][None, 0], mask[:, 0], K, item["gt_center"][None])
    depth, code = model.depth_net(item["image"][None], mask.float())
    _, partial, valid = model.partial_from_depth(depth, code, mask.float(), K)
    return partial, valid


def _same_spec(stored: dict[str, Any] | None, spec: CacheSpec) -> bool:
    """True when a meta.json's spec describes ``spec`` (fields added later take their defaults)."""
    try:
        return stored is not None and CacheSpec(**stored) == spec
    except TypeError:
        return False


def _write_meta(path: Path, spec: CacheSpec, done: int, total: int) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"spec": asdict(spec), "done": done, "views": total}, indent=1))
    os.replace(tmp, path)


def is_complete(folder: Path, spec: CacheSpec) -> bool:
    """True when ``folder`` holds a finished cache of exactly ``spec``."""
    meta_path = folder / META
    if not meta_path.exists() or not (folder / "category.npy").exists():
        return False
    meta = json.loads(meta_path.read_text())
    return _same_spec(meta.get("spec"), spec) and int(meta["done"]) == int(meta["views"])


class CachedCompletionSamples(Dataset):
    """One finished cache split as completion-stage samples.

    Item: encoding (k^3, 3), grid_delta (k^3, 3), grid_confidence (k^3,) (``rule`` / ``sigma`` of
    losses.grid_targets.confidence_target), gt_points (P, 3), all float32; category (int64).
    """

    def __init__(self, folder: str | Path, rule: str = "gaussian", sigma: float | None = None) -> None:
        from pc_from_image.losses.grid_targets import CONFIDENCE_TARGETS

        self.folder = Path(folder)
        meta_path = self.folder / META
        if not meta_path.exists():
            raise ValueError(f"{self.folder} is not a completion cache (no {META}); build it with stage completion and --completion-cache")
        meta = json.loads(meta_path.read_text())
        if int(meta["done"]) != int(meta["views"]):
            raise ValueError(f"{self.folder}: the cache is unfinished ({meta['done']} of {meta['views']} views); rerun to finish it")
        if rule not in CONFIDENCE_TARGETS:
            raise ValueError(f"confidence target must be one of {CONFIDENCE_TARGETS}, got {rule!r}")
        self.spec = CacheSpec(**meta["spec"])
        self.rule, self.sigma = rule, sigma
        self.arrays = {name: np.load(self.folder / f"{name}.npy", mmap_mode="r") for name in _ARRAYS}
        self.category = np.load(self.folder / "category.npy")

    def __len__(self) -> int:
        return int(self.category.shape[0])

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        from pc_from_image.losses.grid_targets import confidence_target

        enc, delta, pts = (torch.from_numpy(np.asarray(self.arrays[n][index], dtype=np.float32)) for n in _ARRAYS)
        conf = confidence_target(delta[None], self.spec.grid_k, self.rule, self.sigma)[0]
        return {
            "encoding": enc,
            "grid_delta": delta,
            "grid_confidence": conf,
            "gt_points": pts,
            "category": torch.tensor(int(self.category[index])),
        }
