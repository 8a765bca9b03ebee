"""The knobs every training-like run shares: ``RunConfig`` (`pcfi train`, `pcfi finetune`).

A run of the training loop (training/loop.py ``Trainer``) reads its data, run folder, step budget,
optimizer, schedule, validation and logging cadence, checkpoint timer, device and progress bar from
these fields. Each is declared here once, with its one-line doc, and checked once by
``validate_run``. ``TrainConfig`` (training/config.py) and ``FinetuneConfig``
(training/finetune.py) are RunConfig plus their own fields; a command whose default differs
re-states only the default (fine-tuning: steps 200, batch_size 4, lr 1e-5, eval_every 50,
log_every 10), and which ``--data`` kinds it takes is its own ``data_spec()``.

``to_dict`` / ``from_dict`` give the plain dict stored in checkpoints (``config.train``) and in a
run folder's config.json: the field names are the keys, as they always were.

This module imports no torch, so the CLI can build and validate a config cheaply.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pc_from_image.devices import DEVICES

LR_SCHEDULES = ("constant", "cosine")


@dataclass
class RunConfig:
    """The fields of one run of the training loop that every command shares (module docstring)."""

    data: str = ""  # --data: the data set in the data.sources grammar; the kinds a command takes are its data_spec()'s
    out: str = ""  # run folder: last.pt, best.pt, log.jsonl, config.json
    steps: int = 1000  # optimizer steps to reach (a resumed run continues up to this step); 0 = validate and save the starting network (train only)
    batch_size: int = 8  # samples per step per process (global batch = batch_size x world size)
    lr: float = 1e-4  # Adam learning rate (peak, after warm-up)
    lr_schedule: str = "constant"  # constant | cosine (decays to 0 at `steps`)
    warmup_steps: int = 0  # linear learning-rate warm-up from 0 over this many steps
    grad_clip: float = 0.0  # clip the global gradient norm to this value; 0 = off
    seed: int = 0  # seeds torch, numpy, python and the data order
    eval_every: int = 500  # validate every this many steps (and at the end; fine-tuning also scores its start); 0 = only those
    log_every: int = 20  # write a training record to log.jsonl every this many steps
    checkpoint_every_s: float = 300.0  # wall-clock seconds between periodic last.pt writes
    max_minutes: float = 0.0  # stop early once this many minutes of training wall clock are spent (summed over resumes); 0 = off
    loss_weights: dict[str, float] = field(default_factory=dict)  # overrides of the stage's default loss weights (the names each command knows)
    num_workers: int = 0  # DataLoader worker processes (0 = load in the training process)
    device: str = "auto"  # auto (cuda when present) | cpu | cuda
    amp: bool = False  # mixed precision: fp16 + GradScaler on cuda, bf16 autocast on cpu
    resume: bool = False  # continue OUT/last.pt at its step with its optimizer and RNG state
    progress: bool = True  # show the rich progress bar (rank 0 only)

    # The fewest steps a run may ask for (0: `pcfi train --steps 0` validates and saves its start).
    MIN_STEPS: ClassVar[int] = 0
    # loss_weights entries that are settings, not weights (a rule name, an optional number): the
    # subclass checks their values; every other entry must be a number >= 0.
    LOSS_SETTINGS: ClassVar[tuple[str, ...]] = ()
    # How from_dict's message names the config ("unknown train config keys ...").
    CONFIG_NAME: ClassVar[str] = "run"

    def check_loss_weight_names(self) -> None:
        """Hook: ValueError naming the loss_weights keys the command does not know (default: any name)."""

    def validate_run(self) -> None:
        """Check the shared fields; ValueError with the offending field and value."""
        if not self.out:
            raise ValueError("out: a run folder is required")
        if int(self.steps) < self.MIN_STEPS:
            note = " (0 = save the starting network)" if self.MIN_STEPS == 0 else ""
            raise ValueError(f"steps must be >= {self.MIN_STEPS}{note}, got {self.steps}")
        for name in ("batch_size", "log_every"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("eval_every", "num_workers", "warmup_steps"):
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
        self.check_loss_weight_names()
        for name, value in self.loss_weights.items():
            if name in self.LOSS_SETTINGS:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"loss_weights.{name} must be a number >= 0, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists, numbers, strings, None): safe for JSON and weights_only checkpoints."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]):
        """Inverse of to_dict (a list comes back as a tuple where the field's default is one); unknown keys are an error."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(fields))
        if unknown:
            raise ValueError(f"unknown {cls.CONFIG_NAME} config keys {unknown}; known: {sorted(fields)}")
        d = dict(d)
        for name, value in d.items():
            if isinstance(fields[name].default, tuple) and isinstance(value, list):
                d[name] = tuple(value)
        return cls(**d)
