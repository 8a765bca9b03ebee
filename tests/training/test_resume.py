"""--resume continues exactly: 2 + 2 resumed steps equal 4 steps in one run, bit for bit (random
photometric augmentation on, so its draws resume too)."""

from __future__ import annotations

import json

import pytest
import torch

from pc_from_image.training.checkpoint import CheckpointError, load_checkpoint
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.loop import train


def _assert_same_tree(a, b, where=""):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _assert_same_tree(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same_tree(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b), where
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def runs(tiny_data, tiny_overrides, tmp_path_factory):
    """Joint stage: one run of 4 steps, and a run of 2 steps resumed to 4 (3 batches per epoch:
    the resume lands mid-epoch and the run crosses an epoch boundary)."""
    root = tmp_path_factory.mktemp("resume")
    common = dict(stage="joint", data=str(tiny_data), overrides=tiny_overrides, batch_size=2, seed=7, lr=1e-3, eval_every=0, progress=False,
                  color_jitter=1.0)
    full = train(TrainConfig(out=str(root / "full"), steps=4, **common))
    first = train(TrainConfig(out=str(root / "split"), steps=2, **common))
    after_first = load_checkpoint(root / "split" / "last.pt")
    resumed = train(TrainConfig(out=str(root / "split"), steps=4, resume=True, **common))
    return root, full, first, after_first, resumed


def test_two_plus_two_steps_equal_four(runs):
    root, full, _, _, resumed = runs
    a = load_checkpoint(root / "full" / "last.pt")
    b = load_checkpoint(root / "split" / "last.pt")
    assert a["step"] == b["step"] == 4
    _assert_same_tree(a["model"], b["model"], "model")
    _assert_same_tree(a["optimizer"], b["optimizer"], "optimizer")
    _assert_same_tree(a["rng"], b["rng"], "rng")
    assert a["metrics"]["val"] == b["metrics"]["val"]
    # The parameters really moved (a run that did nothing would also be "equal").
    assert any(not torch.equal(p, q) for p, q in zip(full.model.state_dict().values(), runs[2].model.state_dict().values()))


def test_resume_starts_at_the_saved_step_with_the_saved_optimizer(runs, tiny_data, tiny_overrides):
    from pc_from_image.training.distributed import DistContext
    from pc_from_image.training.loop import Trainer

    root, _, first, after_first, _ = runs
    assert after_first["step"] == first.step == 2
    assert after_first["optimizer"]["state"][0]["step"] == 2
    # What a resumed run builds before its first step: the saved step, model and Adam state, exactly.
    cfg = TrainConfig(stage="joint", data=str(tiny_data), out=str(root / "full"), overrides=tiny_overrides,
                      batch_size=2, seed=7, lr=1e-3, steps=9, resume=True, progress=False)
    run = Trainer(cfg, DistContext(1, 0, 0, torch.device("cpu"), owns_group=False))
    run.build()
    saved = load_checkpoint(root / "full" / "last.pt")
    assert run.step == saved["step"] == 4
    _assert_same_tree(run.optimizer.state_dict(), saved["optimizer"], "optimizer")
    _assert_same_tree(run.model.state_dict(), saved["model"], "model")
    log = [json.loads(line) for line in (root / "split" / "log.jsonl").read_text().splitlines()]
    assert [(r["event"], r["step"]) for r in log if r["event"] in ("start", "resume", "end")] == [
        ("start", 0), ("end", 2), ("resume", 2), ("end", 4)
    ]
    assert [r["step"] for r in log if r["event"] == "train"] == [2, 4]  # log_every 20: the last step of each call


def test_resume_refusals(runs, tiny_data, tiny_overrides, tmp_path):
    root = runs[0]
    base = dict(data=str(tiny_data), overrides=tiny_overrides, batch_size=2, steps=5, progress=False)
    with pytest.raises(ValueError, match="already holds a run"):
        train(TrainConfig(stage="joint", out=str(root / "full"), **base))
    with pytest.raises(CheckpointError, match=r"last\.pt: --resume was given but the run folder has no last\.pt"):
        train(TrainConfig(stage="joint", out=str(tmp_path / "empty"), resume=True, **base))
    with pytest.raises(CheckpointError, match=r"last\.pt: the run in this folder is stage 'joint', not 'depth'"):
        train(TrainConfig(stage="depth", out=str(root / "full"), resume=True, **base))
    with pytest.raises(CheckpointError, match=r"depth\.width \(0\.0625 vs 0\.125\)"):
        train(TrainConfig(stage="joint", out=str(root / "full"), resume=True, **{**base, "overrides": {**tiny_overrides, "depth.width": 0.125}}))


def test_max_minutes_stops_on_a_whole_step_and_resume_keeps_the_spent_budget(tiny_data, tiny_overrides, tmp_path, monkeypatch):
    from pc_from_image.training.loop import Trainer

    # An injected clock that advances one minute per optimizer step and not otherwise, so the
    # test does not depend on how fast this machine runs a step.
    now = [0.0]
    step = Trainer.train_step

    def one_minute_step(self, batch):
        out = step(self, batch)
        now[0] += 60.0
        return out

    monkeypatch.setattr(Trainer, "train_step", one_minute_step)
    clock = lambda: now[0]  # noqa: E731
    common = dict(stage="joint", data=str(tiny_data), overrides=tiny_overrides, batch_size=2, seed=7, lr=1e-3, eval_every=0, progress=False)
    budget = 0.5  # minutes: spent by the first step
    result = train(TrainConfig(out=str(tmp_path / "run"), steps=50, max_minutes=budget, **common), clock=clock)
    assert result.step == 1
    ckpt = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ckpt["step"] == 1 and ckpt["train_seconds"] == 60.0
    end = [json.loads(line) for line in (tmp_path / "run" / "log.jsonl").read_text().splitlines()][-1]
    assert end["event"] == "end" and "max_minutes" in end["stopped"]
    # The budget is summed over resumes: a resumed run that has already spent it trains no further.
    again = train(TrainConfig(out=str(tmp_path / "run"), steps=50, max_minutes=budget, resume=True, **common), clock=clock)
    assert again.step == 1
    # Without a limit the same run goes on to its step count.
    free = train(TrainConfig(out=str(tmp_path / "run"), steps=3, resume=True, **common), clock=clock)
    assert free.step == 3


def test_max_minutes_must_not_be_negative():
    with pytest.raises(ValueError, match="max_minutes must be >= 0"):
        TrainConfig(stage="joint", data="d", out="o", max_minutes=-1).validate()
