"""`pcfi finetune`: self-supervised adaptation of a trained model to unlabeled photos (docs/finetune.md).

The paper (§4, "Training Details", last paragraph) fine-tunes on real data without 3D ground
truth with the 3D-2D refinement terms alone: L_d (eq. 2, every predicted partial point to its
nearest predicted full point) and L_p (eq. 3, full-cloud points projected outside the
silhouette). Both need only the photo, its mask and its camera, so an item here has exactly
those, plus the silhouette's distance transform that L_p samples: no depth, no points.

A fine-tuning run is the training loop (training/loop.py ``Trainer``, subclassed here as
``FinetuneTrainer``) with stage ``finetune``: the network and its preprocessing come from the
starting checkpoint (``weights``). What adapts is ``train``
(TRAIN_CHOICES), and with which terms is ``loss_weights`` over stages.FINETUNE_WEIGHTS. The
default adapts the completion network alone, with L_p and its reverse, silhouette coverage
(losses/refinement.py); the depth network, and with it the centre estimate, stays as trained.
Why, and what the other recipes measured: docs/finetune.md ("Trained.") and docs/results.md
section 6.
``decoder`` adapts the depth decoder and head only (the encoder, and so the centre, stay),
``depth`` the whole depth network, ``all`` everything. The losses reach the adapting part end
to end (through the completion, the BPS gather and the back-projection); BatchNorm layers keep
the checkpoint's running statistics by default (``freeze_bn``), and
``best.pt`` is the step with the lowest self-supervised loss on a held-out slice of the
unlabeled images (the starting weights are scored too, at step 0). last.pt, log.jsonl,
config.json and ``resume`` are the loop's own; the checkpoints are ordinary "pipeline"
checkpoints of stage "finetune" that `pcfi reconstruct` and `pcfi evaluate` load.

Rehearsal (``source`` = DIR or synth:DIR, the labelled set the model was trained on): every step adds the
supervised joint loss of one source batch, with the loss weights the start was trained with, to
``target_weight`` x the self-supervised loss. It stops the forgetting of the source domain; with
target_weight 0 it is the control (rehearsal alone). docs/results.md section 6c measures both.

Data sources (``FinetuneConfig.data``, the --data grammar of data.sources): every kind whose registry
entry provides ``photos``; its opener makes the items (data/openers.py for the built-in ones):
    folder:DIR   photos + masks, paired as data.adapters.folder documents, each one made into the
                 network input by preprocess.prepare, i.e. exactly what `pcfi reconstruct` feeds
                 the network (EXIF orientation, io.images mask rules, focal length from the
                 options / EXIF / default, crop margin, resize, normalisation); ``mask`` "auto"
                 gives a photo without a mask file or alpha channel the GrabCut mask of
                 `pcfi reconstruct --mask auto` (preprocess.prepare.auto_mask)
    pix3d:ROOT   the train split (first ``pix3d_train_count`` records of ``pix3d_category``) of a
                 Pix3D tree: photo, mask and K (focal_length, 32 mm sensor) only, cropped as
                 Pix3DDataset crops (the framing `pcfi evaluate` scores on); the models are not read
    synth:DIR    (or a bare DIR) the train split of a rendered data set: its rendered images,
                 masks and exact cameras (the depth and GT samples are decoded with the object file
                 by the reader and dropped before an item is built) — for the domain-shift experiment
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import torch
from torch import nn
from torch.utils.data import Dataset, DistributedSampler, Subset, default_collate

from pc_from_image.config import ModelConfig
from pc_from_image.data.sources import PHOTOS, RENDERED, DataSpec, kinds_providing, parse_data_spec
from pc_from_image.inference.prepare import FocalOptions, Preprocessing
from pc_from_image.losses.joint import LossWeights
from pc_from_image.training.batches import epoch_batches, evenly_spaced, to_device
from pc_from_image.training.checkpoint import MODELS, CheckpointError, load_checkpoint, model_config_of
from pc_from_image.training.distributed import DistContext, barrier, setup_distributed, teardown
from pc_from_image.training.init_from import InitSource
from pc_from_image.training.loop import Trainer, TrainResult
from pc_from_image.training.run_config import RunConfig
from pc_from_image.training.run_folder import LAST
from pc_from_image.training.samples import labelled_samples
from pc_from_image.training.stage_table import STAGES
from pc_from_image.training.stages import FINETUNE_WEIGHTS, set_mode, stage_weights

STAGE = "finetune"
FINETUNE_DATA = PHOTOS  # what fine-tuning reads from --data: photo, mask and K only (the data.sources kinds that provide it)
SOURCE_DATA = RENDERED  # what --source is read as: labelled rendered views, as `pcfi train --data`
MASK_MODES = ("file", "auto")  # FinetuneConfig.mask: a folder photo's mask file / alpha only, or GrabCut where it has neither
SOURCE_STAGES = ("joint", "finetune")  # checkpoints a fine-tuning run may start from
WEIGHT_NAMES = tuple(FINETUNE_WEIGHTS)  # L_d, L_p (the paper's eqs. 2, 3) and silhouette coverage (ours)
# FinetuneConfig.train -> the sub-networks that adapt (parameter-name prefixes; "" = all): what the
# depth, completion and joint stages train (training/stage_table.py), or the depth decoder + head.
TRAIN_CHOICES = {
    "decoder": ("depth_net.decoder", "depth_net.head"),
    "depth": STAGES["depth"].trains,
    "completion": STAGES["completion"].trains,
    "all": STAGES["joint"].trains,
}
ITEM_KEYS = ("image", "mask", "K", "silhouette_dt", "index")


def held_out_indices(n_items: int, fraction: float) -> list[int]:
    """The evenly spaced held-out slice: round(fraction * n) items, at least 1 when fraction > 0,
    never all of them. ValueError when that leaves nothing to train on."""
    if fraction <= 0:
        return []
    count = max(1, round(fraction * n_items))
    if count >= n_items:
        raise ValueError(f"val_fraction {fraction} holds out {count} of {n_items} images, leaving none to train on; lower it or add images")
    return evenly_spaced(n_items, count)


@dataclass
class FinetuneConfig(RunConfig):
    """One fine-tuning run (`pcfi finetune`): RunConfig (the loop's shared fields; ``data`` as data_spec()
    reads it, ``loss_weights`` over FINETUNE_WEIGHTS: partial_to_full 0, projection 1, coverage 1) plus the fields below."""

    steps: int = 200  # RunConfig.steps with fine-tuning's default (at least 1)
    batch_size: int = 4  # RunConfig.batch_size with fine-tuning's default (images per step per process)
    lr: float = 1e-5  # RunConfig.lr with fine-tuning's default: a tenth of training's, small steps away from the trained model
    eval_every: int = 50  # RunConfig.eval_every with fine-tuning's default (the held-out slice, also scored at step 0)
    log_every: int = 10  # RunConfig.log_every with fine-tuning's default
    weights: str | None = None  # checkpoint to start from: a joint- (or finetune-) stage grid model; optional with resume
    freeze_bn: bool = True  # BatchNorm keeps the checkpoint's running statistics (eval mode); its scale / shift still train
    train: str = "completion"  # what adapts: completion (default) | decoder (depth decoder + head; the encoder and so the centre stay) | depth | all
    val_fraction: float = 0.1  # evenly spaced held-out slice of the images that picks best.pt; 0 = no best.pt
    focal_px: float | None = None  # folder: focal length in pixels of every upright photo (as `pcfi reconstruct --focal-px`)
    focal_mm: float | None = None  # folder: focal length in mm, with sensor_mm
    sensor_mm: float | None = None  # folder: sensor extent along the upright photo's width, mm
    fov_deg: float | None = None  # folder: horizontal field of view when EXIF gives no focal length
    mask: str = "file"  # folder: "file" (a photo needs a mask file or alpha channel) | "auto" (else GrabCut, as `pcfi reconstruct --mask auto`)
    pix3d_category: str = "chair"  # pix3d: the category whose train records are used
    pix3d_train_count: int = 3000  # pix3d: the first this many records of the category (JSON order) are train (paper: 3000)
    source: str = ""  # DIR / synth:DIR: labelled source-domain data (the set the model was trained on) whose supervised loss is added every step; "" = off
    source_weight: float = 1.0  # multiplier of the source batch's supervised loss (the joint stage's terms, as the start was trained)
    source_batch_size: int = 0  # source views per step; 0 = batch_size
    # multiplier of the self-supervised loss; 0 with a source = rehearsal alone (the control). 100 because the
    # terms are ~200x smaller than the joint loss (docs/finetune.md); without a source Adam makes the scale moot.
    target_weight: float = 100.0

    MIN_STEPS: ClassVar[int] = 1
    CONFIG_NAME: ClassVar[str] = "finetune"

    def focal(self) -> FocalOptions:
        return FocalOptions(self.focal_px, self.focal_mm, self.sensor_mm, self.fov_deg)

    def data_spec(self) -> DataSpec:
        """``data`` parsed (data.sources); ValueError naming the forms fine-tuning takes."""
        return parse_data_spec(self.data, kinds_providing(FINETUNE_DATA))

    def source_spec(self) -> DataSpec:
        """``source`` parsed (data.sources): a kind that provides rendered views, as `pcfi train --data` takes."""
        return parse_data_spec(self.source, kinds_providing(SOURCE_DATA), option="--source")

    def check_loss_weight_names(self) -> None:
        unknown = sorted(set(self.loss_weights) - set(WEIGHT_NAMES))
        if unknown:
            raise ValueError(f"loss_weights: {unknown} need ground truth; fine-tuning has {', '.join(WEIGHT_NAMES)} only")

    def validate(self) -> "FinetuneConfig":
        """Check every field; returns self. Raises ValueError with the offending field and value."""
        spec = self.data_spec()
        if self.mask not in MASK_MODES:
            raise ValueError(f"mask must be one of {MASK_MODES}, got {self.mask!r}")
        if self.mask == "auto" and spec.kind != "folder":
            raise ValueError(f"mask 'auto' is for folder:DIR photos; {spec.kind} data carries its own masks (drop --mask auto)")
        self.validate_run()
        if not self.weights and not self.resume:
            raise ValueError("weights: a checkpoint to start from is required (a joint-stage model of `pcfi train`)")
        if int(self.pix3d_train_count) < 1:
            raise ValueError(f"pix3d_train_count must be >= 1, got {self.pix3d_train_count}")
        if not (math.isfinite(self.val_fraction) and 0 <= self.val_fraction < 1):
            raise ValueError(f"val_fraction must be in [0, 1), got {self.val_fraction}")
        if self.train not in TRAIN_CHOICES:
            raise ValueError(f"train must be one of {tuple(TRAIN_CHOICES)}, got {self.train!r}")
        if not any(self.loss_weights.get(n, d) for n, d in FINETUNE_WEIGHTS.items()):
            raise ValueError(f"loss_weights: {', '.join(WEIGHT_NAMES)} are all 0; nothing to minimise")
        for name in ("source_weight", "target_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {value}")
        if self.source_batch_size < 0:
            raise ValueError(f"source_batch_size must be >= 0 (0 = batch_size), got {self.source_batch_size}")
        if self.source:
            self.source_spec()
        if not (self.target_weight or (self.source and self.source_weight)):
            raise ValueError("target_weight is 0 and there is no source loss; nothing to minimise")
        self.focal().validate()
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (with "stage": "finetune", as checkpoints have always stored it) for JSON and weights_only checkpoints."""
        return {"stage": STAGE, **super().to_dict()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "FinetuneConfig":
        """Inverse of to_dict ("stage" is dropped); unknown keys are an error."""
        return super().from_dict({k: v for k, v in d.items() if k != "stage"})


def check_source(ckpt: dict[str, Any], path: Path) -> None:
    """CheckpointError (one line) unless ckpt is a grid depth-intermediation model of stage joint / finetune."""
    kind = ckpt["model_kind"]
    if kind != "pipeline":
        raise CheckpointError(
            path,
            f"is a {kind!r} checkpoint (the PSGN baseline), not the depth-intermediation network: it has no depth map for L_d",
            "fine-tune a checkpoint of `pcfi train --stage joint`",
        )
    if ckpt["config"]["model"].get("completion_kind") != "grid":
        raise CheckpointError(
            path,
            f"has the {ckpt['config']['model'].get('completion_kind')!r} completion (the PCN baseline, no grid), not the paper's grid model",
            "fine-tune a checkpoint of `pcfi train --stage joint` with the default completion",
        )
    if ckpt["stage"] not in SOURCE_STAGES:
        raise CheckpointError(
            path,
            f"is a {ckpt['stage']!r}-stage checkpoint; fine-tuning starts from the end-to-end model",
            "give the best.pt of `pcfi train --stage joint` (or of an earlier `pcfi finetune`)",
        )


class UnlabeledViews(Dataset):
    """The unlabeled images of a data source as network inputs, for the refinement losses.

    kind, path: FinetuneConfig.data_spec()'s, a kind whose data.sources entry provides photos (its
    opener makes the items); pre: the checkpoint's preprocessing (S, mean / std, margin); cfg: the
    options the opener reads (the folder focal options and mask rule, the Pix3D split). Item: image
    (3, S, S) float32 normalised, mask (1, S, S) bool, K (4,) float32 [fx, fy, cx, cy] of the S x S
    crop, silhouette_dt (S, S) float32 (losses.refinement.silhouette_distance of the mask), index
    (int64). Nothing else: no depth, no points (ITEM_KEYS).
    """

    def __init__(self, kind: str, path: Path, pre: Preprocessing, cfg: FinetuneConfig) -> None:
        kinds = kinds_providing(FINETUNE_DATA)
        if kind not in kinds:
            raise ValueError(f"kind must be one of {kinds}, got {kind!r}")
        self.kind = kind
        self.pre = pre
        self.source: Dataset = DataSpec(kind, Path(path)).open(FINETUNE_DATA, pre, cfg)
        if len(self.source) == 0:
            raise ValueError(f"{kind}:{path} holds no training images")

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        from pc_from_image.losses.refinement import silhouette_distance

        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        i = int(index) % len(self)
        item = self.source[i]
        image, mask, K = item["image"], item["mask"], item["K"]
        return {
            "image": image.contiguous(),
            "mask": mask,
            "K": K,
            "silhouette_dt": silhouette_distance(mask)[0],
            "index": torch.tensor(i, dtype=torch.int64),
        }


def set_finetune_mode(model: nn.Module, training: bool, freeze_bn: bool, components: tuple[str, ...] = ("",)) -> None:
    """stages.set_mode for the adapting sub-networks (``components``, "" = all), and BatchNorm
    layers back in eval mode when freeze_bn (they keep their statistics)."""
    set_mode(model, STAGE, training, components)
    if training and freeze_bn:
        for m in model.modules():
            if isinstance(m, nn.modules.batchnorm._BatchNorm):
                m.eval()


class FinetuneTrainer(Trainer):
    """training.loop.Trainer with the network from ``weights`` and the unlabeled data (module docstring)."""

    cfg: FinetuneConfig
    STAGE = STAGE

    def model_config(self) -> ModelConfig:
        if self.resumed is not None:
            path = self.out / LAST
            self.origin = dict(self.resumed["config"].get("source") or {})
            if self.cfg.weights and self.origin.get("weights") and Path(self.cfg.weights).resolve() != Path(self.origin["weights"]):
                raise ValueError(
                    f"{path}: this run was started from {self.origin['weights']}, not {self.cfg.weights}; "
                    "drop --weights to resume it or choose another --out"
                )
            return model_config_of(self.resumed, path)
        path = Path(self.cfg.weights)
        ckpt = load_checkpoint(path, map_location="cpu")
        check_source(ckpt, path)
        train = ckpt["config"].get("train") if isinstance(ckpt["config"].get("train"), dict) else {}
        self._start = (path, ckpt)
        self.origin = {"weights": str(path.resolve()), "stage": ckpt["stage"], "step": int(ckpt["step"]), "preset": train.get("preset")}
        model_cfg = model_config_of(ckpt, path)
        if self.cfg.source:
            self.origin.update(source_supervision(ckpt, model_cfg))
        return model_cfg

    def init_sources(self) -> list[InitSource]:
        # ``weights``, read by model_config(): the network was built from its config, so every sub-network fits.
        start_path, ckpt = self._start
        return [InitSource(start_path, ckpt, list(MODELS["pipeline"].components), {})]

    def loss_weights(self) -> LossWeights:
        # FINETUNE_WEIGHTS with cfg.loss_weights over them (no preset settings: the network is the checkpoint's).
        return stage_weights(STAGE, self.model_cfg, self.cfg.loss_weights)

    def trained_components(self) -> tuple[str, ...]:
        return TRAIN_CHOICES[self.cfg.train]

    def set_train_mode(self, training: bool) -> None:
        set_finetune_mode(self.model, training, self.cfg.freeze_bn, TRAIN_CHOICES[self.cfg.train])

    def validate_at_start(self) -> bool:
        # The starting weights' held-out loss is the "before" number, and best.pt is never worse than it.
        return True

    def load_data(self) -> None:
        cfg = self.cfg
        self._source_data()
        spec = cfg.data_spec()
        pre = Preprocessing.from_checkpoint(self.model_cfg.preprocessing())
        views = UnlabeledViews(spec.kind, spec.root, pre, cfg)
        held = held_out_indices(len(views), cfg.val_fraction)
        rest = sorted(set(range(len(views))) - set(held))
        self.train_set = Subset(views, rest)
        self.val_count = len(held)
        self.val_set = Subset(views, held[self.ctx.rank :: self.ctx.world_size])
        self.sampler = DistributedSampler(
            self.train_set, num_replicas=self.ctx.world_size, rank=self.ctx.rank, shuffle=True, seed=cfg.seed, drop_last=True
        )
        self.batches_per_epoch = len(self.sampler) // cfg.batch_size
        if self.batches_per_epoch == 0:
            raise ValueError(
                f"{cfg.data} has {len(rest)} training images ({len(self.sampler)} per process) after holding out {len(held)}, "
                f"fewer than --batch-size {cfg.batch_size}; lower the batch size or --val-fraction"
            )

    def _source_data(self) -> None:
        cfg = self.cfg
        self.source_set = None
        if not cfg.source:
            return
        if self.ctx.distributed:
            # Two forward passes before one backward is not something DDP supports.
            raise ValueError("source: rehearsal with a labelled source set runs in one process; launch without torchrun")
        if "source_loss_weights" not in self.origin:
            raise ValueError(f"source: the run in {self.out} was started without a source set; resume it without --source")
        self.source_weights = LossWeights.from_dict(self.origin["source_loss_weights"])
        self.source_set = labelled_samples(cfg.source_spec(), "train", self.model_cfg, self.source_weights, None, True, int(self.origin["source_gt_points"]))
        self.source_sampler = DistributedSampler(self.source_set, num_replicas=1, rank=0, shuffle=True, seed=cfg.seed + 1, drop_last=True)
        self.source_batch = cfg.source_batch_size or cfg.batch_size
        self.source_batches_per_epoch = len(self.source_sampler) // self.source_batch
        if self.source_batches_per_epoch == 0:
            raise ValueError(f"source {cfg.source} has {len(self.source_set)} training views, fewer than the source batch of {self.source_batch}")

    def _source_indices(self, step: int) -> list[int]:
        """The source views of ``step``: a function of the step alone, so a resumed run sees the same ones;
        an epoch of steps visits every view (but the remainder of a batch) once."""
        epoch, k = divmod(step, self.source_batches_per_epoch)
        return epoch_batches(self.source_sampler, epoch, self.source_batch, k)[0]

    def _source_items(self, step: int) -> dict[str, Any]:
        return default_collate([self.source_set[i] for i in self._source_indices(step)])

    def training_loss(self, batch: dict[str, Any]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        total, parts = super().training_loss(batch)
        total = self.cfg.target_weight * total
        if self.source_set is not None:
            supervised, source_parts = self.loss_of(to_device(self._source_items(self.step), self.device), self.source_weights)
            total = total + self.cfg.source_weight * supervised
            parts["source"] = supervised.detach()
            if "chamfer" in source_parts:
                parts["source_chamfer"] = source_parts["chamfer"]
        return total, parts

    def payload(self, metrics: dict[str, Any]) -> dict[str, Any]:
        payload = super().payload(metrics)
        payload["config"]["source"] = dict(self.origin)
        return payload


def source_supervision(ckpt: dict[str, Any], model_cfg: ModelConfig) -> dict[str, Any]:
    """What the source batches are scored with: the joint stage's loss weights with the overrides the
    starting checkpoint was trained with (a finetune checkpoint passes on its own), and its GT points
    per view. -> {"source_loss_weights": LossWeights dict, "source_gt_points": int}"""
    origin = ckpt["config"].get("source") or {}
    if "source_loss_weights" in origin:
        return {"source_loss_weights": dict(origin["source_loss_weights"]), "source_gt_points": int(origin["source_gt_points"])}
    train = ckpt["config"].get("train") if isinstance(ckpt["config"].get("train"), dict) else {}
    overrides = dict(train.get("loss_weights") or {}) if ckpt["stage"] == "joint" else {}
    weights = stage_weights("joint", model_cfg, overrides, train.get("preset"))
    return {"source_loss_weights": weights.to_dict(), "source_gt_points": int(train.get("gt_points") or 2048)}


def finetune(cfg: FinetuneConfig, console=None) -> TrainResult:
    """Run one fine-tuning as ``cfg`` says (module docstring), alone or under torchrun."""
    cfg.validate()
    ctx: DistContext = setup_distributed(cfg.device)
    try:
        result = FinetuneTrainer(cfg, ctx, console).run()
        barrier(ctx)
        return result
    finally:
        teardown(ctx)
