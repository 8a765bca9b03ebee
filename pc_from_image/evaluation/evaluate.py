"""Evaluate checkpoints on a data set split: per-view metrics, per-category and overall means.

For every checkpoint (any kind `pcfi train` writes: the grid pipeline of any stage, PCN, PSGN) the
views of the split are run through the network in a fixed order under ``torch.inference_mode``,
the network inputs made exactly as in training (training.samples.TrainingSamples: the checkpoint's
input size and normalisation, K carried through the resize) and the forward taken from
training.stages.StageForward, the stage row's ``eval_forward`` (training/stage_table.py):

    kind / stage                    forward                            measured
    pipeline, completion/pcn/joint  image, mask, K -> everything       points + depth
    pipeline, depth                 depth net alone                    depth only
    psgn                            image, mask -> points              points only

A completion or pcn checkpoint thus runs from the image with its (frozen, init-from) depth
network: the paper's "w/o 3D-2D refinement" row. Per view: evaluation.per_view; means:
evaluation.aggregate; table layout and scaling: evaluation.tables (docs/evaluation.md).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Subset

from pc_from_image.data.sources import parse_data_spec
from pc_from_image.evaluation.aggregate import aggregate
from pc_from_image.evaluation.config import EvalConfig
from pc_from_image.evaluation.per_view import ALL_KEYS, DEPTH_KEYS, POINT_KEYS, depth_errors, point_metrics
from pc_from_image.evaluation.sources import ViewSource, eval_data_kinds, open_source
from pc_from_image.training.stage_table import STAGES

# What each eval forward (training.stages.FORWARDS) produces: the metric keys a checkpoint is scored on.
_MEASURED = {"points": POINT_KEYS, "depth": DEPTH_KEYS, "full": POINT_KEYS + DEPTH_KEYS}


def _eval_forward(ckpt: dict[str, Any]) -> str:
    """The forward `pcfi evaluate` runs for a checkpoint: its stage row's ``eval_forward``; a stage
    this version does not know runs the full image -> points forward."""
    row = STAGES.get(ckpt["stage"])
    return row.eval_forward if row is not None else "full"


@dataclass
class MethodResult:
    """One checkpoint's numbers (raw units): one table row."""

    name: str  # row label: "<stage> (<folder>/<file>)", made unique
    weights: str  # checkpoint path as given
    kind: str  # checkpoint model_kind: pipeline | psgn
    stage: str  # training stage that wrote it
    step: int  # optimizer steps it was trained for
    sha256: str  # of the checkpoint file
    completion_kind: str | None  # grid | pcn for pipeline checkpoints, None for psgn
    measured: tuple[str, ...]  # metric keys this model produces (others are None in every record)
    samples: list[dict[str, Any]]  # per view: index, name, category, and ALL_KEYS (None = not measured)
    summary: dict[str, Any]  # evaluation.aggregate.aggregate(samples)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "weights": self.weights,
            "kind": self.kind,
            "stage": self.stage,
            "step": self.step,
            "sha256": self.sha256,
            "completion_kind": self.completion_kind,
            "measured": list(self.measured),
            **self.summary,
            "samples": self.samples,
        }


@dataclass
class EvalResult:
    """Everything `pcfi evaluate` reports: header, category order, one MethodResult per checkpoint."""

    header: dict[str, Any]
    categories: list[str]
    methods: list[MethodResult] = field(default_factory=list)


def evaluate(
    weights: Sequence[str | os.PathLike[str]],
    data: str,
    split: str = "test",
    protocol: str = "object",
    limit: int | None = None,
    batch_size: int = 8,
    device: str = "auto",
    seed: int = 0,
    **options: Any,
) -> EvalResult:
    """Evaluate every checkpoint in ``weights`` on ``split`` of ``data`` ("DIR", "synth:DIR" or "pix3d:ROOT").

    limit: evaluate that many evenly spaced views (None / 0 = all). options: the other EvalConfig
    fields (gt_points, fscore_tau, emd_points, iou_resolution, workers, categories, pix3d_train_count) plus
    ``progress`` (bool, rich bar on stderr) and ``console`` (a rich Console for it).
    Raises CheckpointError / FileNotFoundError / ValueError naming the bad file or value.
    """
    progress = bool(options.pop("progress", False))
    console = options.pop("console", None)
    cfg = EvalConfig(
        weights=tuple(str(w) for w in weights),
        data=str(data),
        split=split,
        protocol=protocol,
        limit=int(limit or 0),
        batch_size=batch_size,
        device=device,
        seed=seed,
        **options,
    )
    return run_evaluation(cfg.validate(), progress=progress, console=console)


def run_evaluation(cfg: EvalConfig, progress: bool = False, console: Any = None) -> EvalResult:
    """evaluate() on a validated EvalConfig (module docstring)."""
    from pc_from_image import __version__
    from pc_from_image.devices import resolve_device
    from pc_from_image.evaluation.provenance import git_commit
    from pc_from_image.metrics.normalize import get_protocol
    from pc_from_image.training.batches import evenly_spaced
    from pc_from_image.training.checkpoint import load_model

    dev = resolve_device(cfg.device)
    spec = parse_data_spec(cfg.data, eval_data_kinds())
    proto = get_protocol(cfg.protocol)
    # Every checkpoint is opened before any work, so a bad file fails in a second, not an hour in.
    models = [load_model(w, dev) for w in cfg.weights]
    if cfg.perturbed() or cfg.depth_source != "predicted":
        for (_, ckpt), path in zip(models, cfg.weights):
            if ckpt["model_kind"] != "pipeline" or _eval_forward(ckpt) != "full":
                raise ValueError(
                    f"{path}: depth noise, focal errors and GT depth need a depth-intermediation checkpoint that completes clouds, "
                    f"not a {ckpt['stage']} one; evaluate it without --depth-noise-psnr / --focal-scale / --depth-source"
                )
    sources: list[ViewSource] = []

    def source_for(input_size: int) -> ViewSource:
        # One opened source serves every model it fits: any size (synth), or the size its photos were cropped at (Pix3D).
        for src in sources:
            if src.input_size in (None, input_size):
                return src
        sources.append(open_source(spec, cfg.split, input_size, cfg))
        return sources[-1]

    first = source_for(models[0][0].config.depth.input_size)
    indices = evenly_spaced(len(first.views), cfg.limit)
    chosen_cats = [first.categories[i] for i in indices]
    categories = [c for c in first.category_order if c in set(chosen_cats)]
    header = {
        "tool": "pcfi evaluate",
        "package_version": __version__,
        "commit": git_commit(),
        "torch_version": torch.__version__,
        "device": str(dev),
        "protocol": proto.name,
        "unit": proto.unit,
        "split": cfg.split,
        "data": first.info,
        "samples": len(indices),
        "samples_per_category": {c: chosen_cats.count(c) for c in categories},
        "selection": "all views of the split" if len(indices) == len(first.views) else f"{len(indices)} evenly spaced views (--limit {cfg.limit})",
        "config": cfg.to_dict(),
        "depth_source": cfg.depth_source,
        "perturbation": {"depth_noise_psnr": cfg.depth_noise_psnr, "focal_scale": cfg.focal_scale} if cfg.perturbed() else None,
    }
    result = EvalResult(header, categories)
    workers = cfg.workers or os.cpu_count() or 1
    bar = _Bar(progress, console)
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            names: list[str] = []
            for (model, ckpt), path in zip(models, cfg.weights):
                src = source_for(model.config.depth.input_size)
                name = _unique(_method_name(ckpt, path), names)
                names.append(name)
                task = bar.add(name, len(indices))
                records = _run_model(model, ckpt, src, indices, cfg, dev, pool, lambda n, t=task: bar.advance(t, n))
                measured = POINT_KEYS if cfg.depth_source == "gt" else _measured(ckpt)
                result.methods.append(
                    MethodResult(
                        name=name,
                        weights=str(path),
                        kind=ckpt["model_kind"],
                        stage=ckpt["stage"],
                        step=int(ckpt["step"]),
                        sha256=_sha256(path),
                        completion_kind=model.config.completion_kind if ckpt["model_kind"] == "pipeline" else None,
                        measured=measured,
                        samples=records,
                        summary=aggregate(records, ALL_KEYS, first.category_order),
                    )
                )
    finally:
        bar.stop()
    return result


def _measured(ckpt: dict[str, Any]) -> tuple[str, ...]:
    return _MEASURED[_eval_forward(ckpt)]


def _run_model(
    model: torch.nn.Module,
    ckpt: dict[str, Any],
    src: ViewSource,
    indices: list[int],
    cfg: EvalConfig,
    dev: torch.device,
    pool: ThreadPoolExecutor,
    advance: Callable[[int], None],
) -> list[dict[str, Any]]:
    """Per-view records of one model, in the order of ``indices``."""
    from pc_from_image.training.batches import to_device
    from pc_from_image.training.samples import TrainingSamples
    from pc_from_image.training.stages import StageForward

    if cfg.perturbed():
        from pc_from_image.evaluation.perturb import PerturbedForward

        forward = PerturbedForward(model, cfg.depth_noise_psnr, cfg.focal_scale, seed=cfg.seed).eval()
    elif cfg.depth_source == "gt":
        forward = StageForward(model, "completion").eval()  # GT partial cloud and GT centre, as in the completion stage
    elif cfg.depth_source in ("gt-center", "gt-depth"):
        from pc_from_image.evaluation.perturb import SwappedDepthForward

        forward = SwappedDepthForward(model, "shape" if cfg.depth_source == "gt-center" else "center").eval()
    else:
        forward = StageForward(model, ckpt["stage"], _eval_forward(ckpt)).eval()
    samples = TrainingSamples(Subset(src.views, indices), model.config)
    loader = DataLoader(samples, batch_size=cfg.batch_size, shuffle=False, num_workers=0)
    records: list[dict[str, Any]] = []
    pending: list[tuple[list[dict[str, Any]], list[Future | None]]] = []
    torch.manual_seed(cfg.seed)
    pos = 0
    with torch.inference_mode():
        for batch in loader:
            b = batch["image"].shape[0]
            batch = to_device(batch, dev)
            out = forward(batch)
            base = []
            for j in range(b):
                i = indices[pos + j]
                base.append({"index": i, "name": src.names[i], "category": src.categories[i], **dict.fromkeys(ALL_KEYS)})
            if "depth_rel" in out:
                mae, rel = depth_errors(
                    out["depth_rel"].float(), out["center"][:, 2].float(), batch["gt_depth_rel"], batch["gt_center"][:, 2], batch["mask"]
                )
                for rec, a, r in zip(base, mae.cpu().tolist(), rel.cpu().tolist()):
                    rec["depth_mae"] = None if math.isnan(a) else a
                    rec["depth_rel_mae"] = None if math.isnan(r) else r
            futures: list[Future | None] = [None] * b
            if "points" in out:
                pred = out["points"].float().cpu().numpy().astype(np.float64)
                gt = batch["gt_points"].cpu().numpy().astype(np.float64)
                futures = [
                    pool.submit(point_metrics, pred[j], gt[j], cfg.protocol, cfg.fscore_tau, cfg.emd_points, cfg.seed, cfg.iou_resolution)
                    for j in range(b)
                ]
            pending.append((base, futures))
            pos += b
            # One batch in flight: its metrics run in the pool while the next batch goes forward.
            while len(pending) > 1:
                records.extend(_collect(*pending.pop(0), advance))
    for item in pending:
        records.extend(_collect(*item, advance))
    return records


def _collect(base: list[dict[str, Any]], futures: list[Future | None], advance: Callable[[int], None]) -> list[dict[str, Any]]:
    for rec, fut in zip(base, futures):
        if fut is not None:
            try:
                rec.update(fut.result())
            except ValueError as exc:  # e.g. a diverged network's NaN points
                raise ValueError(f"view {rec['name']}: cannot measure the prediction ({exc})") from None
    advance(len(base))
    return base


def _method_name(ckpt: dict[str, Any], path: str) -> str:
    p = Path(path)
    where = f"{p.parent.name}/{p.name}" if p.parent.name else p.name
    return f"{ckpt['stage']} ({where})"


def _unique(name: str, taken: list[str]) -> str:
    if name not in taken:
        return name
    k = 2
    while f"{name} #{k}" in taken:
        k += 1
    return f"{name} #{k}"


def _sha256(path: str) -> str:
    from pc_from_image.inference.reconstructor import file_sha256

    return file_sha256(path)


class _Bar:
    """A rich progress bar on stderr, one task per checkpoint; a no-op when disabled."""

    def __init__(self, enabled: bool, console: Any = None) -> None:
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(bar_width=24),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console or Console(stderr=True),
        )
        self.bar.start()

    def add(self, name: str, total: int) -> Any:
        return self.bar.add_task(name, total=total) if self.bar else None

    def advance(self, task: Any, n: int) -> None:
        if self.bar is not None:
            self.bar.advance(task, n)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
