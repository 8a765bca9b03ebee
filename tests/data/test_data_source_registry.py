"""A --data kind is one data.sources registry entry: a toy kind registered here is taken by the commands
that read what it provides and refused, with the usual message, by the others (issue 14)."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.sources import (
    GROUND_TRUTH,
    PHOTOS,
    PROVIDES,
    RENDERED,
    SOURCES,
    DataSource,
    ViewSource,
    data_forms,
    data_kinds,
    kinds_providing,
    parse_data_spec,
    register_source,
    unregister_source,
)
from pc_from_image.evaluation.config import EvalConfig
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.finetune import FinetuneConfig

SYNTH_FORMS = "DIR or synth:DIR (a data set folder of `pcfi synth` / `pcfi render`)"
TOY = "toy:DIR (a toy set of this test)"
opened: list[tuple] = []  # (what, root, args) of every toy opener call


def _toy_photos(root, pre, options):
    opened.append((PHOTOS, root, options.pix3d_category))
    mask = torch.zeros(1, 8, 8, dtype=torch.bool)
    mask[:, 2:6, 2:6] = True
    return [{"image": torch.zeros(3, 8, 8), "mask": mask, "K": torch.tensor([8.0, 8.0, 4.0, 4.0])} for _ in range(3)]


def _toy_ground_truth(root, split, input_size, options):
    opened.append((GROUND_TRUTH, root, (split, input_size, options.gt_points)))
    return ViewSource([], [], [], [], {"kind": "toy", "root": str(root), "split": split})


@pytest.fixture
def toy():
    """The kind toy:DIR with photos and ground truth (no rendered views: nothing to train on), removed after the test."""
    opened.clear()
    source = register_source(DataSource("toy", "DIR", "a toy set of this test", ground_truth=_toy_ground_truth, photos=_toy_photos))
    try:
        yield source
    finally:
        unregister_source("toy")


def test_the_entry_is_all_the_commands_need(toy):
    assert data_kinds() == ("synth", "pix3d", "folder", "toy") and toy.provides == (GROUND_TRUTH, PHOTOS)
    assert "toy" not in kinds_providing(RENDERED)
    assert kinds_providing(GROUND_TRUTH) == ("synth", "pix3d", "toy") and kinds_providing(PHOTOS) == ("synth", "pix3d", "folder", "toy")
    # accepted by the commands that read what it provides
    assert EvalConfig(weights=("w.pt",), data="toy:set").validate().data == "toy:set"
    assert FinetuneConfig(data="toy:set", weights="w.pt", out="o").validate().data_spec().kind == "toy"
    # refused, with the message every refused kind gets, by the others
    with pytest.raises(ValueError) as err:
        TrainConfig(data="toy:set", out="o").validate()
    assert str(err.value) == f"--data toy:set: this command takes {SYNTH_FORMS}, not {TOY}"
    with pytest.raises(ValueError) as err:
        FinetuneConfig(data="folder:p", weights="w.pt", out="o", source="toy:set").validate()
    assert str(err.value) == f"--source toy:set: this command takes {SYNTH_FORMS}, not {TOY}"
    # and named in the forms of the commands that take it
    with pytest.raises(ValueError) as err:
        EvalConfig(weights=("w.pt",), data="").validate()
    assert str(err.value) == f"--data is empty; give {SYNTH_FORMS}, pix3d:ROOT (the Pix3D folder holding pix3d.json) or {TOY}"
    with pytest.raises(ValueError, match=r"^--data toy:DIR needs a toy set of this test after 'toy:'$"):
        parse_data_spec("toy:", kinds_providing(PHOTOS))


def test_the_commands_open_it_through_its_openers(toy, tmp_path):
    from pc_from_image.evaluation.sources import open_source
    from pc_from_image.inference.prepare import Preprocessing
    from pc_from_image.training.finetune import ITEM_KEYS, UnlabeledViews

    cfg = EvalConfig(weights=("w.pt",), data="toy:set", gt_points=7).validate()
    src = open_source(parse_data_spec(cfg.data, kinds_providing(GROUND_TRUTH)), "test", 32, cfg)
    assert src.info == {"kind": "toy", "root": "set", "split": "test"} and opened[-1] == (GROUND_TRUTH, Path("set"), ("test", 32, 7))
    views = UnlabeledViews("toy", tmp_path, Preprocessing(8, (0.5, 0.5, 0.5), (0.25, 0.25, 0.25)), FinetuneConfig(pix3d_category="sofa"))
    assert opened[-1] == (PHOTOS, tmp_path, "sofa") and len(views) == 3
    item = views[1]
    assert set(item) == set(ITEM_KEYS) and int(item["index"]) == 1 and item["silhouette_dt"].shape == (8, 8)
    with pytest.raises(ValueError, match=r"kind must be one of \('synth', 'pix3d', 'folder', 'toy'\), got 'nope'"):
        UnlabeledViews("nope", tmp_path, Preprocessing(8, (0.5,) * 3, (0.25,) * 3), FinetuneConfig())


@pytest.mark.parametrize("argv, message", [
    (["train", "--data", "toy:set", "--out", "o"], f"error: --data toy:set: this command takes {SYNTH_FORMS}, not {TOY}"),
    (["finetune", "--data", "folder:p", "--source", "toy:set", "--weights", "w.pt", "--out", "o"],
     f"error: --source toy:set: this command takes {SYNTH_FORMS}, not {TOY}"),
])
def test_the_cli_refuses_it_in_one_line(toy, argv, message):
    res = CliRunner().invoke(app, argv)
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2 and lines == [message], res.output


def test_gone_when_unregistered(toy):
    unregister_source("toy")
    try:
        with pytest.raises(ValueError, match="unknown prefix 'toy:'"):
            FinetuneConfig(data="toy:set", weights="w.pt", out="o").validate()
        assert data_forms(kinds_providing(PHOTOS), described=False) == "DIR|synth:DIR|pix3d:ROOT|folder:DIR"
    finally:
        register_source(toy)  # the fixture removes it again


def test_registration_refuses_what_the_grammar_cannot_read():
    for source, message in [
        (DataSource("synth", "DIR", "again", photos=_toy_photos), "'synth' is already registered"),
        (DataSource("toy", "DIR", "nothing"), "'toy' provides nothing"),
        (DataSource("a/b", "DIR", "slash", photos=_toy_photos), "without ':' or '/'"),
        (DataSource("toy", "DIR", "second bare", photos=_toy_photos, bare=True), "a bare DIR is already 'synth'"),
    ]:
        with pytest.raises(ValueError, match=message):
            register_source(source)
    assert "toy" not in SOURCES
    with pytest.raises(ValueError, match="folder data provides photos, not ground_truth"):
        SOURCES["folder"].opener(GROUND_TRUTH)


def test_built_in_openers_are_data_functions():
    """The built-in entries name their openers as strings (imported on first use, so parsing --data loads no
    reader); tests/test_layering.py cannot see such an import, so this checks each stays inside data."""
    for source in SOURCES.values():
        for what in source.provides:
            target = getattr(source, what)
            assert isinstance(target, str) and target.startswith("pc_from_image.data."), (source.kind, what, target)
            module, _, name = target.partition(":")
            assert callable(getattr(importlib.import_module(module), name)), target
            assert source.opener(what) is getattr(importlib.import_module(module), name)
    assert set(PROVIDES) == {RENDERED, GROUND_TRUTH, PHOTOS}


def test_what_each_command_reads_is_named_once():
    from pc_from_image.cli import finetune as finetune_cli
    from pc_from_image.evaluation.sources import EVAL_DATA
    from pc_from_image.training.config import TRAIN_DATA
    from pc_from_image.training.finetune import FINETUNE_DATA, SOURCE_DATA

    assert (TRAIN_DATA, EVAL_DATA, FINETUNE_DATA, SOURCE_DATA) == (RENDERED, GROUND_TRUTH, PHOTOS, RENDERED)
    # the CLI's help forms, which cannot import training.finetune (torch), name the same
    assert finetune_cli._DATA_FORMS == data_forms(kinds_providing(FINETUNE_DATA), described=False)
    assert finetune_cli._SOURCE_FORMS == data_forms(kinds_providing(SOURCE_DATA), described=False)
