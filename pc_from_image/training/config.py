"""Typed configuration of one training run (`pcfi train`); every CLI option is one field.

A run is one stage of the schedule (docs/training.md): ``depth`` and ``completion`` pretrain the
two networks separately, ``joint`` trains the pipeline end to end, ``psgn`` and ``pcn`` train the
baselines. The network itself is a named preset (``pc_from_image.config.PRESETS``) plus dotted
overrides such as ``{"depth.width": 0.25}``.

This module imports no torch, so the CLI can build and validate a config cheaply.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pc_from_image.data.sources import parse_data_spec
from pc_from_image.devices import DEVICES
from pc_from_image.overrides import parse_assignments, with_overrides  # noqa: F401  (parse_assignments: the CLI imports it from here)
from pc_from_image.training.stage_table import STAGES as STAGE_TABLE
from pc_from_image.training.stage_table import TRAIN_STAGES

STAGES = TRAIN_STAGES  # the --stage choices: the rows of training/stage_table.py that `pcfi train` runs
PRELOADS = ("memory", "memmap", "lazy")
LR_SCHEDULES = ("constant", "cosine")
TRAIN_DATA_KINDS = ("synth",)  # training needs the rendered sets' depth and GT points


@dataclass
class TrainConfig:
    """One training run: what to train, on which data, for how long, where to write it."""

    stage: str = "joint"  # depth | completion | joint | psgn | pcn: a row of training/stage_table.py (docs/training.md)
    data: str = ""  # --data: a rendered data set, DIR or synth:DIR (manifest.json, as `pcfi synth` / `pcfi render` write; data.sources grammar)
    out: str = ""  # run folder: last.pt, best.pt, log.jsonl, config.json
    preset: str = "cpu"  # model preset name (pc_from_image.config.PRESETS)
    overrides: dict[str, Any] = field(default_factory=dict)  # dotted model-config keys -> value, e.g. depth.width
    categories: tuple[str, ...] = ()  # categories to train on; empty = all in the data set
    steps: int = 1000  # optimizer steps to reach (a resumed run continues up to this step); 0 = validate and save the starting network (e.g. --init-from checkpoints combined)
    batch_size: int = 8  # samples per step per process (global batch = batch_size x world size)
    lr: float = 1e-4  # Adam learning rate (peak, after warm-up)
    lr_schedule: str = "constant"  # constant | cosine (decays to 0 at `steps`)
    warmup_steps: int = 0  # linear learning-rate warm-up from 0 over this many steps
    grad_clip: float = 0.0  # clip the global gradient norm to this value; 0 = off
    seed: int = 0  # seeds torch, numpy, python and the data order
    gt_points: int = 2048  # ground-truth surface points per sample for the Chamfer / grid targets
    eval_every: int = 500  # validate on the val split every this many steps (and at the end); 0 = end only
    val_items: int = 0  # validate on the first this many val items; 0 = the whole val split
    log_every: int = 20  # write a training record to log.jsonl every this many steps
    checkpoint_every_s: float = 300.0  # wall-clock seconds between periodic last.pt writes
    max_minutes: float = 0.0  # stop early once this many minutes of training wall clock are spent (summed over resumes); 0 = off
    loss_weights: dict[str, float] = field(default_factory=dict)  # overrides of the stage's LossWeights fields
    num_workers: int = 0  # DataLoader worker processes (0 = load in the training process)
    preload: str = "memory"  # memory (decode all now) | memmap (decode once to DATA/cache) | lazy
    completion_cache: str = ""  # stage completion: folder of cached GT-partial encodings and grid targets (built on first use); "" = compute per step
    cache_views: int = 0  # views per train object the completion cache holds, evenly spaced (0 = all)
    cache_depth_from: str = ""  # checkpoint whose frozen depth network makes the cached partial clouds; "" = ground-truth depth
    device: str = "auto"  # auto (cuda when present) | cpu | cuda
    amp: bool = False  # mixed precision: fp16 + GradScaler on cuda, bf16 autocast on cpu
    init_from: str | list[str] | None = None  # checkpoint(s) of earlier stages whose matching networks start this one (see init_from.choose_init_sources)
    resume: bool = False  # continue OUT/last.pt at its step with its optimizer and RNG state
    progress: bool = True  # show the rich progress bar (rank 0 only)

    def data_root(self) -> Path:
        """The data set folder ``data`` names; ValueError naming the accepted forms (data.sources)."""
        return parse_data_spec(self.data, TRAIN_DATA_KINDS).root

    def validate(self) -> "TrainConfig":
        """Check every field; returns self. Raises ValueError with the offending field and value."""
        if self.stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {self.stage!r}")
        self.data_root()
        if not self.out:
            raise ValueError("out: a run folder is required")
        if int(self.steps) < 0:
            raise ValueError(f"steps must be >= 0 (0 = save the starting network), got {self.steps}")
        for name in ("batch_size", "gt_points", "log_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("eval_every", "val_items", "num_workers", "warmup_steps"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr}")
        if self.grad_clip < 0:
            raise ValueError(f"grad_clip must be >= 0, got {self.grad_clip}")
        if self.max_minutes < 0:
            raise ValueError(f"max_minutes must be >= 0 (0 = no time limit), got {self.max_minutes}")
        if not self.checkpoint_every_s > 0:
            raise ValueError(f"checkpoint_every_s must be > 0, got {self.checkpoint_every_s}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}, got {self.lr_schedule!r}")
        if self.device not in DEVICES:
            raise ValueError(f"device must be one of {DEVICES}, got {self.device!r}")
        if self.preload not in PRELOADS:
            raise ValueError(f"preload must be one of {PRELOADS}, got {self.preload!r}")
        if self.completion_cache and not STAGE_TABLE[self.stage].cached_encodings:
            cached = " / ".join(name for name in STAGES if STAGE_TABLE[name].cached_encodings)
            raise ValueError(f"completion_cache is for stage {cached} (cached GT partial clouds), not {self.stage!r}")
        if self.cache_depth_from and not self.completion_cache:
            raise ValueError("cache_depth_from names the depth network of a completion cache; give completion_cache too")
        if self.cache_views < 0:
            raise ValueError(f"cache_views must be >= 0 (0 = all views), got {self.cache_views}")
        known = _loss_weight_names()
        unknown = sorted(set(self.loss_weights) - set(known))
        if unknown:
            raise ValueError(f"loss_weights: unknown terms {unknown}; known: {sorted(known)}")
        for name, value in self.loss_weights.items():
            if name == "confidence_target":
                from pc_from_image.losses.grid_targets import CONFIDENCE_TARGETS

                if value not in CONFIDENCE_TARGETS:
                    raise ValueError(f"loss_weights.confidence_target must be one of {CONFIDENCE_TARGETS}, got {value!r}")
            elif name != "confidence_sigma" and (not isinstance(value, (int, float)) or isinstance(value, bool) or value < 0):
                raise ValueError(f"loss_weights.{name} must be a number >= 0, got {value!r}")
        if not isinstance(self.overrides, dict) or not all(isinstance(k, str) for k in self.overrides):
            raise ValueError(f"overrides must map dotted keys to values, got {self.overrides!r}")
        return self

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists, numbers, strings, None): safe for JSON and weights_only checkpoints."""
        d = dataclasses.asdict(self)
        d["categories"] = list(self.categories)
        return json.loads(json.dumps(d))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TrainConfig":
        """Inverse of to_dict; unknown keys are an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown train config keys {unknown}; known: {sorted(names)}")
        d = dict(d)
        if "categories" in d:
            d["categories"] = tuple(d["categories"])
        return cls(**d)


def _loss_weight_names() -> list[str]:
    from pc_from_image.losses.joint import LossWeights

    return [f.name for f in dataclasses.fields(LossWeights)]


def apply_overrides(model_cfg: Any, overrides: dict[str, Any]) -> Any:
    """A copy of a ModelConfig with dotted keys set ("depth.width" -> cfg.depth.width), validated.

    The rules and messages are every ``--set``'s (pc_from_image.overrides.with_overrides): values
    are coerced to the type of the field they replace (int -> float, list -> tuple); an unknown
    key or a value of the wrong kind raises ValueError naming the key.
    """
    return with_overrides(model_cfg, overrides, "model").validate()
