"""The one --data grammar (data.sources): each form, the errors, and each command's kinds."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from pc_from_image.cli.app import app
from pc_from_image.data.sources import DataSpec, data_forms, data_kinds, parse_data_spec
from pc_from_image.evaluation.config import EvalConfig
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.finetune import FinetuneConfig


@pytest.mark.parametrize("text, kind, root", [
    ("data_out/synth13", "synth", "data_out/synth13"),
    ("synth:data_out/synth13", "synth", "data_out/synth13"),
    ("pix3d:/data/pix3d", "pix3d", "/data/pix3d"),
    ("folder:photos/", "folder", "photos"),
    ("./run:2", "synth", "run:2"),  # a colon after a '/' is part of a folder name
    ("/data/run:2", "synth", "/data/run:2"),
    ("folder:a:b", "folder", "a:b"),  # only the first colon ends a prefix
])
def test_each_form(text, kind, root):
    assert parse_data_spec(text) == DataSpec(kind, Path(root))


def test_empty_unknown_prefix_and_missing_folder_name_the_forms():
    every = data_forms(data_kinds())
    assert every == ("DIR or synth:DIR (a data set folder of `pcfi synth` / `pcfi render`), "
                     "pix3d:ROOT (the Pix3D folder holding pix3d.json) or folder:DIR (a folder of photos + masks)")
    for empty in ("", "  "):
        with pytest.raises(ValueError) as err:
            parse_data_spec(empty)
        assert str(err.value) == f"--data is empty; give {every}"
    with pytest.raises(ValueError) as err:
        parse_data_spec("images:x")
    assert str(err.value) == f"--data images:x: unknown prefix 'images:' (a folder whose name has a colon is written ./images:x); give {every}"
    with pytest.raises(ValueError, match=r"^--data pix3d:ROOT needs the Pix3D folder holding pix3d.json after 'pix3d:'$"):
        parse_data_spec("pix3d:")
    with pytest.raises(ValueError, match=r"^--source synth:DIR needs a data set folder"):
        parse_data_spec("synth:", option="--source")
    with pytest.raises(ValueError, match="allowed must be a non-empty subset"):
        parse_data_spec("d", allowed=("shapenet",))


def test_a_kind_the_command_does_not_take_names_what_it_takes():
    with pytest.raises(ValueError) as err:
        parse_data_spec("folder:photos", allowed=("synth", "pix3d"))
    assert str(err.value) == (
        "--data folder:photos: this command takes DIR or synth:DIR (a data set folder of `pcfi synth` / `pcfi render`) "
        "or pix3d:ROOT (the Pix3D folder holding pix3d.json), not folder:DIR (a folder of photos + masks)"
    )
    with pytest.raises(ValueError, match=r"takes folder:DIR \(a folder of photos \+ masks\), not DIR \(or synth:DIR\)"):
        parse_data_spec("renders", allowed=("folder",))
    # a prefix-only value of a kind not taken is refused for its kind, not for the missing folder
    with pytest.raises(ValueError, match="not pix3d:ROOT"):
        parse_data_spec("pix3d:", allowed=("synth",))
    assert data_forms(("synth", "pix3d"), described=False) == "DIR|synth:DIR|pix3d:ROOT"


def test_each_command_takes_its_kinds():
    """train: rendered sets; evaluate: rendered sets and Pix3D; finetune: all three."""
    takes = {
        "train": lambda d: TrainConfig(data=d, out="o").validate(),
        "evaluate": lambda d: EvalConfig(weights=("w.pt",), data=d).validate(),
        "finetune": lambda d: FinetuneConfig(data=d, weights="w.pt", out="o").validate(),
    }
    accepted = {"train": ("synth",), "evaluate": ("synth", "pix3d"), "finetune": ("synth", "pix3d", "folder")}
    for command, check in takes.items():
        for text, kind in (("d", "synth"), ("synth:d", "synth"), ("pix3d:r", "pix3d"), ("folder:p", "folder")):
            if kind in accepted[command]:
                check(text)
            else:
                with pytest.raises(ValueError, match=f"^--data {text}: this command takes DIR or synth:DIR"):
                    check(text)
    assert TrainConfig(data="synth:data_out/x", out="o").data_root() == Path("data_out/x")


@pytest.mark.parametrize("argv, message", [
    (["train", "--data", "pix3d:somewhere", "--out", "o"], "--data pix3d:somewhere: this command takes DIR or synth:DIR"),
    (["train", "--data", "", "--out", "o"], "--data is empty"),
    (["evaluate", "--weights", "w.pt", "--data", "folder:photos"], "--data folder:photos: this command takes DIR or synth:DIR"),
    (["evaluate", "--weights", "w.pt", "--data", "pix3d:"], "--data pix3d:ROOT needs the Pix3D folder"),
    (["finetune", "--data", "shapenet:x", "--weights", "w.pt", "--out", "o"], "unknown prefix 'shapenet:'"),
])
def test_cli_errors_are_one_line(argv, message):
    res = CliRunner().invoke(app, argv)
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], res.output
