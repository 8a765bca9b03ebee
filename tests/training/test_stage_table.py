"""The stage table (training/stage_table.py): its rows agree with the code that reads them, and a new
row is all a new stage needs."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from pc_from_image.losses.joint import LossWeights
from pc_from_image.models.build import MODELS, build_model
from pc_from_image.training import stage_table
from pc_from_image.training.config import STAGES as CLI_STAGES
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.stage_table import STAGES, TRAIN_STAGES, Stage, get_stage
from pc_from_image.training.stages import (
    FINETUNE_WEIGHTS,
    FORWARDS,
    StageForward,
    default_weights,
    model_config_for,
    model_kind,
    score_name,
    stage_weights,
    trained_components,
)


def test_the_train_stages_are_the_table_rows_pcfi_train_runs():
    assert TRAIN_STAGES == CLI_STAGES == ("depth", "completion", "joint", "psgn", "pcn", "center")
    assert set(STAGES) == {*TRAIN_STAGES, "finetune"}
    with pytest.raises(ValueError, match=r"unknown stage 'gan'; known: \('depth', 'completion'"):
        get_stage("gan")
    with pytest.raises(ValueError, match=r"stage must be one of \('depth', 'completion', 'joint', 'psgn', 'pcn', 'center'\), got 'finetune'"):
        TrainConfig(stage="finetune", data="d", out="o").validate()


def test_default_weights_are_the_paper_schedule():
    assert default_weights("depth") == LossWeights.depth_stage()
    assert default_weights("completion") == default_weights("pcn") == LossWeights.completion_stage()
    assert default_weights("joint") == LossWeights.joint()
    assert default_weights("psgn").active_terms() == ["chamfer"]
    assert {n: getattr(default_weights("finetune"), n) for n in FINETUNE_WEIGHTS} == dict(FINETUNE_WEIGHTS)
    assert default_weights("finetune").active_terms() == ["projection", "coverage"]


@pytest.mark.parametrize("name", list(STAGES))
def test_every_row_is_consistent(name):
    row = STAGES[name]
    assert row.model_kind in MODELS and model_kind(name) == row.model_kind
    assert row.forward in FORWARDS and row.eval_forward in FORWARDS
    components = MODELS[row.model_kind].components
    assert all(c == "" or c in components for c in row.trains) and trained_components(name) == row.trains
    assert set(row.loss_weights) <= set(LossWeights.term_names())
    assert not {n for n, v in row.loss_weights.items() if v} & set(row.unsupported), "a default term the row forbids"
    assert bool(row.unsupported) == bool(row.unsupported_reason)
    assert score_name(name) == row.score and (row.score == "total" or row.loss_weights.get(row.score))
    with pytest.raises(TypeError):
        row.loss_weights["chamfer"] = 2.0  # rows are shared: read-only


def test_unsupported_terms_raise_the_rows_message(tiny_overrides):
    for name, row in STAGES.items():
        if not row.unsupported or not row.cli:
            continue
        model_cfg = model_config_for(TrainConfig(stage=name, data="d", out="o", overrides=tiny_overrides))
        with pytest.raises(ValueError, match="^" + row.unsupported_reason.replace("(", r"\(").replace(")", r"\)") + "$"):
            stage_weights(name, model_cfg, {row.unsupported[0]: 1.0})


def test_an_unknown_checkpoint_stage_counts_as_having_trained_everything():
    assert trained_components("from-a-later-version") == ("",)


def test_a_new_stage_is_one_row(monkeypatch, tiny_overrides):
    """A depth stage on the L1 depth term: the row alone gives its weights, parts, forward and score."""
    row = Stage(
        name="depth-l1", model_kind="pipeline", trains=("depth_net",), loss_weights=stage_table._weights(depth_l1=1.0, center=1.0),
        forward="depth", eval_forward="depth", score="total", unsupported=("chamfer",), unsupported_reason="stage depth-l1: no chamfer",
    )
    monkeypatch.setitem(STAGES, row.name, row)
    model_cfg = model_config_for(dataclasses.replace(TrainConfig(data="d", out="o", overrides=tiny_overrides), stage="depth-l1"))
    w = stage_weights("depth-l1", model_cfg, {})
    assert w.active_terms() == ["depth_l1", "center"] and trained_components("depth-l1") == ("depth_net",)
    with pytest.raises(ValueError, match="stage depth-l1: no chamfer"):
        stage_weights("depth-l1", model_cfg, {"chamfer": 1.0})
    model = build_model(model_kind("depth-l1"), model_cfg)
    s = model_cfg.depth.input_size
    batch = {"image": torch.randn(2, 3, s, s), "mask": torch.ones(2, 1, s, s, dtype=torch.bool), "K": torch.tensor([[s, s, s / 2, s / 2]] * 2, dtype=torch.float32)}
    out = StageForward(model, "depth-l1")(batch)
    assert out["depth_rel"].shape == (2, 1, s, s) and out["center"].shape == (2, 3)


def test_stage_forward_names_the_forwards():
    with pytest.raises(ValueError, match=r"forward must be one of \('points', 'depth', 'center', 'gt_partial', 'full'\), got 'x'"):
        StageForward(torch.nn.Identity(), "joint", "x")
