"""Typed configuration of one training run (`pcfi train`); every CLI option is one field.

A run is one stage of the schedule (docs/training.md): ``depth`` and ``completion`` pretrain the
two networks separately, ``joint`` trains the pipeline end to end, ``psgn`` and ``pcn`` train the
baselines. The network itself is a named preset (``pc_from_image.config.PRESETS``) plus dotted
overrides such as ``{"depth.width": 0.25}``. The fields every run of the training loop shares
(data, out, steps, the optimizer, the cadence, the device, ...) are training.run_config.RunConfig's;
this module adds the stage, the network and the labelled data's knobs.

This module imports no torch, so the CLI can build and validate a config cheaply.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from pc_from_image.data.sources import RENDERED, DataSpec, kinds_providing, parse_data_spec
from pc_from_image.overrides import parse_assignments, with_overrides  # noqa: F401  (parse_assignments: the CLI imports it from here)
from pc_from_image.training.run_config import LR_SCHEDULES, RunConfig  # noqa: F401  (LR_SCHEDULES: importable from here as before)
from pc_from_image.training.stage_table import STAGES as STAGE_TABLE
from pc_from_image.training.stage_table import TRAIN_STAGES

STAGES = TRAIN_STAGES  # the --stage choices: the rows of training/stage_table.py that `pcfi train` runs
PRELOADS = ("memory", "memmap", "lazy")
TRAIN_DATA = RENDERED  # what training reads from --data: rendered views with depth and GT points (data.sources)


@dataclass
class TrainConfig(RunConfig):
    """One training run: what to train, on which data, for how long, where to write it (RunConfig + the fields below)."""

    stage: str = "joint"  # depth | completion | joint | psgn | pcn: a row of training/stage_table.py (docs/training.md)
    preset: str = "cpu"  # model preset name (pc_from_image.config.PRESETS)
    overrides: dict[str, Any] = field(default_factory=dict)  # dotted model-config keys -> value, e.g. depth.width
    categories: tuple[str, ...] = ()  # categories to train on; empty = all in the data set
    gt_points: int = 2048  # ground-truth surface points per sample for the Chamfer / grid targets
    val_items: int = 0  # validate on the first this many val items; 0 = the whole val split
    preload: str = "memory"  # memory (decode all now) | memmap (decode once to DATA/cache) | lazy
    mirror: bool = False  # train on every view and on its left-right mirror image (an epoch is twice as long; training.samples.mirror_sample)
    color_jitter: float = 0.0  # strength of the random photometric change of every train image (training.augment; 0 = off, 1 = the listed ranges, at most 2)
    completion_cache: str = ""  # stage completion: folder of cached GT-partial encodings and grid targets (built on first use); "" = compute per step
    cache_views: int = 0  # views per train object the completion cache holds, evenly spaced (0 = all)
    cache_depth_from: str = ""  # checkpoint whose frozen depth network makes the cached partial clouds; "" = ground-truth depth
    init_from: str | list[str] | None = None  # checkpoint(s) of earlier stages whose matching networks start this one (see init_from.choose_init_sources)

    LOSS_SETTINGS: ClassVar[tuple[str, ...]] = ("confidence_target", "confidence_sigma")  # checked in validate()
    CONFIG_NAME: ClassVar[str] = "train"

    def data_spec(self) -> DataSpec:
        """``data`` parsed (data.sources): a kind whose entry provides rendered views; ValueError naming the accepted forms."""
        return parse_data_spec(self.data, kinds_providing(TRAIN_DATA))

    def data_root(self) -> Path:
        """The data set folder ``data`` names; ValueError naming the accepted forms (data.sources)."""
        return self.data_spec().root

    def check_loss_weight_names(self) -> None:
        known = _loss_weight_names()
        unknown = sorted(set(self.loss_weights) - set(known))
        if unknown:
            raise ValueError(f"loss_weights: unknown terms {unknown}; known: {sorted(known)}")

    def validate(self) -> "TrainConfig":
        """Check every field; returns self. Raises ValueError with the offending field and value."""
        if self.stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {self.stage!r}")
        self.data_spec()
        self.validate_run()
        if int(self.gt_points) < 1:
            raise ValueError(f"gt_points must be >= 1, got {self.gt_points}")
        if int(self.val_items) < 0:
            raise ValueError(f"val_items must be >= 0, got {self.val_items}")
        if self.preload not in PRELOADS:
            raise ValueError(f"preload must be one of {PRELOADS}, got {self.preload!r}")
        if self.completion_cache and not STAGE_TABLE[self.stage].cached_encodings:
            cached = " / ".join(name for name in STAGES if STAGE_TABLE[name].cached_encodings)
            raise ValueError(f"completion_cache is for stage {cached} (cached GT partial clouds), not {self.stage!r}")
        if self.mirror and self.completion_cache:
            raise ValueError("mirror works on rendered views; a completion_cache holds encoded partial clouds, so give one or the other")
        if not 0.0 <= float(self.color_jitter) <= 2.0:
            raise ValueError(f"color_jitter must be in [0, 2] (0 = off), got {self.color_jitter}")
        if self.color_jitter and self.completion_cache:
            raise ValueError("color_jitter changes rendered images; a completion_cache holds encoded partial clouds, so give one or the other")
        if self.cache_depth_from and not self.completion_cache:
            raise ValueError("cache_depth_from names the depth network of a completion cache; give completion_cache too")
        if self.cache_views < 0:
            raise ValueError(f"cache_views must be >= 0 (0 = all views), got {self.cache_views}")
        if "confidence_target" in self.loss_weights:
            from pc_from_image.losses.grid_targets import CONFIDENCE_TARGETS

            value = self.loss_weights["confidence_target"]
            if value not in CONFIDENCE_TARGETS:
                raise ValueError(f"loss_weights.confidence_target must be one of {CONFIDENCE_TARGETS}, got {value!r}")
        if not isinstance(self.overrides, dict) or not all(isinstance(k, str) for k in self.overrides):
            raise ValueError(f"overrides must map dotted keys to values, got {self.overrides!r}")
        return self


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
