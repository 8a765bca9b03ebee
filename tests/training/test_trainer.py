"""training.loop.Trainer: the public class `pcfi train` runs and `pcfi finetune` subclasses; its hooks."""

from __future__ import annotations

import json

import torch

from pc_from_image.training.checkpoint import load_checkpoint
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.distributed import DistContext
from pc_from_image.training.loop import Trainer

HOOKS = ("model_config", "init_sources", "loss_weights", "trained_components", "set_train_mode", "validate_at_start", "load_data", "training_loss", "payload")


def test_every_hook_is_a_documented_public_method():
    for name in HOOKS:
        assert callable(getattr(Trainer, name)) and getattr(Trainer, name).__doc__, name
        assert name in Trainer.__doc__, f"the class docstring lists the hook {name}"


def test_a_subclass_changes_the_run_through_its_hooks(tiny_data, tiny_overrides, tmp_path):
    """A subclass that trains the depth network alone inside a joint run, scores its start, halves
    the loss and stamps its checkpoints: each hook takes effect, nothing else is overridden."""
    calls: list[str] = []

    class Custom(Trainer):
        def trained_components(self):
            calls.append("trained_components")
            return ("depth_net",)

        def validate_at_start(self):
            return True

        def training_loss(self, batch):
            total, parts = super().training_loss(batch)
            calls.append("training_loss")
            return 0.5 * total, parts

        def payload(self, metrics):
            payload = super().payload(metrics)
            payload["config"]["custom"] = True
            return payload

    cfg = TrainConfig(stage="joint", data=str(tiny_data), out=str(tmp_path / "run"), overrides=tiny_overrides, steps=2, batch_size=2,
                      eval_every=0, progress=False)
    start = None

    class Recording(Custom):
        def build(self):
            nonlocal start
            super().build()
            start = {k: v.clone() for k, v in self.model.state_dict().items()}

    result = Recording(cfg.validate(), DistContext(1, 0, 0, torch.device("cpu"), owns_group=False)).run()
    assert result.step == 2 and calls.count("training_loss") == 2 and "trained_components" in calls
    end = result.model.state_dict()
    moved = {k.split(".")[0] for k in end if end[k].is_floating_point() and not torch.equal(end[k], start[k])}
    assert moved == {"depth_net"}  # the completion stayed frozen (BatchNorm statistics included)
    ckpt = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ckpt["config"]["custom"] is True and ckpt["step"] == 2
    log = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if r["event"] == "val"] == [0, 2]  # the starting weights were scored (validate_at_start)
