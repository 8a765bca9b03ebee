"""RunConfig (training/run_config.py): the knobs `pcfi train` and `pcfi finetune` share, declared and
checked in one place; the config dicts stored in checkpoints and run folders still read back (issue 14)."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest

from pc_from_image.training import run_config
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.finetune import FinetuneConfig
from pc_from_image.training.run_config import RunConfig

WEIGHTS = Path(__file__).resolve().parents[2] / "weights"

# What fine-tuning re-states: the default alone (the field and its doc are RunConfig's).
FINETUNE_DEFAULTS = {"steps": 200, "batch_size": 4, "lr": 1e-5, "eval_every": 50, "log_every": 10}

# FinetuneConfig(data="folder:photos", weights="w.pt", out="runs/ft", loss_weights={"projection": 0.5},
# source="synth:d").to_dict() as the code before RunConfig wrote it into checkpoints and config.json.
STORED_FINETUNE = {
    "stage": "finetune", "data": "folder:photos", "weights": "w.pt", "out": "runs/ft", "steps": 200, "batch_size": 4, "lr": 1e-05,
    "lr_schedule": "constant", "warmup_steps": 0, "grad_clip": 0.0, "seed": 0, "loss_weights": {"projection": 0.5}, "freeze_bn": True,
    "train": "completion", "val_fraction": 0.1, "eval_every": 50, "log_every": 10, "checkpoint_every_s": 300.0, "max_minutes": 0.0,
    "num_workers": 0, "device": "auto", "amp": False, "resume": False, "progress": True, "focal_px": None, "focal_mm": None,
    "sensor_mm": None, "fov_deg": None, "mask": "file", "pix3d_category": "chair", "pix3d_train_count": 3000, "source": "synth:d",
    "source_weight": 1.0, "source_batch_size": 0, "target_weight": 100.0,
}


def _own_fields(cls) -> set[str]:
    """Fields whose annotation is written in cls's own body."""
    return set(cls.__dict__.get("__annotations__", {})) - {name for name in cls.__dict__ if name.isupper()}


def test_the_shared_fields_are_declared_once():
    shared = {f.name: f for f in dataclasses.fields(RunConfig)}
    assert {"out", "steps", "batch_size", "lr", "lr_schedule", "warmup_steps", "grad_clip", "seed", "eval_every", "log_every",
            "checkpoint_every_s", "max_minutes", "num_workers", "device", "amp", "resume", "progress", "loss_weights", "data"} <= set(shared)
    source = inspect.getsource(run_config.RunConfig)
    for name in shared:  # each with its one-line doc
        line = next(row for row in source.splitlines() if row.strip().startswith(f"{name}:"))
        assert "  # " in line, f"{name} has no field doc"
    assert not _own_fields(TrainConfig) & set(shared), "TrainConfig re-declares a RunConfig field"
    assert _own_fields(FinetuneConfig) & set(shared) == set(FINETUNE_DEFAULTS), "FinetuneConfig re-states only its defaults"
    for config in (TrainConfig, FinetuneConfig):
        fields = {f.name: f for f in dataclasses.fields(config)}
        for name, f in shared.items():
            assert fields[name].type == f.type, (config.__name__, name)
    defaults = {f.name: f.default for f in dataclasses.fields(FinetuneConfig) if f.name in FINETUNE_DEFAULTS}
    assert defaults == FINETUNE_DEFAULTS
    assert {name: getattr(TrainConfig(), name) for name in FINETUNE_DEFAULTS} == {"steps": 1000, "batch_size": 8, "lr": 1e-4, "eval_every": 500, "log_every": 20}


@pytest.mark.parametrize("field, value, message", [
    ("out", "", "out: a run folder is required"),
    ("batch_size", 0, "batch_size must be >= 1, got 0"),
    ("log_every", 0, "log_every must be >= 1, got 0"),
    ("eval_every", -1, "eval_every must be >= 0, got -1"),
    ("num_workers", -1, "num_workers must be >= 0, got -1"),
    ("warmup_steps", -2, "warmup_steps must be >= 0, got -2"),
    ("lr", 0.0, "lr must be > 0, got 0.0"),
    ("grad_clip", -1.0, "grad_clip must be >= 0, got -1.0"),
    ("max_minutes", -1.0, "max_minutes must be >= 0 (0 = no time limit), got -1.0"),
    ("checkpoint_every_s", 0.0, "checkpoint_every_s must be > 0, got 0.0"),
    ("lr_schedule", "step", "lr_schedule must be one of ('constant', 'cosine'), got 'step'"),
    ("device", "tpu", "device must be one of ('auto', 'cpu', 'cuda'), got 'tpu'"),
    ("loss_weights", {"projection": -1.0}, "loss_weights.projection must be a number >= 0, got -1.0"),
    ("loss_weights", {"projection": True}, "loss_weights.projection must be a number >= 0, got True"),
])
def test_both_commands_check_a_shared_field_with_one_message(field, value, message):
    configs = (
        TrainConfig(**{"data": "d", "out": "o", field: value}),
        FinetuneConfig(**{"data": "folder:p", "weights": "w.pt", "out": "o", field: value}),
    )
    for cfg in configs:
        with pytest.raises(ValueError) as err:
            cfg.validate()
        assert str(err.value) == message, type(cfg).__name__


def test_steps_zero_is_trainings_alone_and_the_names_are_each_commands():
    assert TrainConfig(data="d", out="o", steps=0).validate().steps == 0
    with pytest.raises(ValueError, match=r"^steps must be >= 1, got 0$"):
        FinetuneConfig(data="folder:p", weights="w.pt", out="o", steps=0).validate()
    with pytest.raises(ValueError, match=r"^steps must be >= 0 \(0 = save the starting network\), got -1$"):
        TrainConfig(data="d", out="o", steps=-1).validate()
    # a loss-weight name the command does not know is named before its value is looked at
    with pytest.raises(ValueError, match="need ground truth"):
        FinetuneConfig(data="folder:p", weights="w.pt", out="o", loss_weights={"confidence_target": "surface"}).validate()
    TrainConfig(stage="completion", data="d", out="o", loss_weights={"confidence_target": "surface", "confidence_sigma": None}).validate()


def test_the_trainer_reads_the_stage_through_its_own_attribute():
    from pc_from_image.training.finetune import STAGE, FinetuneTrainer
    from pc_from_image.training.loop import Trainer

    assert Trainer.STAGE is None and FinetuneTrainer.STAGE == STAGE == "finetune"
    cfg = FinetuneConfig(data="folder:p", weights="w.pt", out="o")
    assert not hasattr(cfg, "stage") and not hasattr(cfg, "init_from")  # no config field is faked for the loop


def test_stored_finetune_config_reads_back():
    cfg = FinetuneConfig.from_dict(STORED_FINETUNE)
    assert cfg == FinetuneConfig(data="folder:photos", weights="w.pt", out="runs/ft", loss_weights={"projection": 0.5}, source="synth:d")
    assert cfg.to_dict() == STORED_FINETUNE
    with pytest.raises(ValueError, match=r"unknown finetune config keys \['bogus'\]"):
        FinetuneConfig.from_dict({**STORED_FINETUNE, "bogus": 1})
    older = {k: v for k, v in STORED_FINETUNE.items() if k not in ("mask", "source", "source_weight", "source_batch_size", "target_weight")}
    assert FinetuneConfig.from_dict(older).mask == "file"  # a run written before a field existed reads with its default


@pytest.mark.parametrize("name", sorted(p.name for p in WEIGHTS.glob("*.pt")))
def test_shipped_checkpoints_train_configs_read_back(name):
    from pc_from_image.training.checkpoint import load_checkpoint

    stored = load_checkpoint(WEIGHTS / name, map_location="cpu")["config"]["train"]
    cfg = TrainConfig.from_dict(stored)
    back = cfg.to_dict()
    assert {k: back[k] for k in stored} == stored
    assert isinstance(cfg.categories, tuple)
