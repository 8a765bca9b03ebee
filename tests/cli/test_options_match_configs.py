"""`pcfi train`, `pcfi evaluate` and `pcfi finetune`: every config field is one option and every option
one field, with the same default, so the help and the config cannot drift apart (issue 14).

The exceptions are listed below with their reason; a new field or option that is neither mapped
nor listed fails the test.
"""

from __future__ import annotations

import dataclasses
import enum

import pytest
import typer.main

from pc_from_image.cli.app import app
from pc_from_image.evaluation.config import EvalConfig
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.finetune import FinetuneConfig

# field -> option, where the option is not --field-name
TRAIN_RENAMED = {
    "overrides": "--set",  # one KEY=VALUE per occurrence, as `pcfi synth --set`
    "loss_weights": "--weight",  # one NAME=VALUE per occurrence
}
TRAIN_FIELDS_WITHOUT_OPTION: dict[str, str] = {}
TRAIN_OPTIONS_WITHOUT_FIELD: dict[str, str] = {}

FINETUNE_RENAMED = {
    "loss_weights": "--weight",  # one NAME=VALUE per occurrence (or comma-separated), as pcfi train --weight
    "fov_deg": "--fov",  # as `pcfi reconstruct --fov`
}
FINETUNE_FIELDS_WITHOUT_OPTION: dict[str, str] = {}
FINETUNE_OPTIONS_WITHOUT_FIELD: dict[str, str] = {}

EVAL_RENAMED = {
    "fscore_tau": "--tau",  # the paper's symbol for the F-score threshold
}
EVAL_FIELDS_WITHOUT_OPTION = {
    "iou_resolution": "GAL's 32^3 IoU grid, kept fixed so the tables compare with the paper; Python API only",
    "pix3d_train_count": "the paper's Pix3D split (the first 3000 chair records are train); Python API only",
    "categories": "no --categories option on pcfi evaluate yet; Python API only",
}
EVAL_OPTIONS_WITHOUT_FIELD = {
    "--out": "where the report files go, not what is measured",
    "--json": "how the report is printed",
    "--progress": "the progress bar, an argument of evaluation.evaluate.evaluate beside the config",
}


def _command(name: str):
    return typer.main.get_command(app).commands[name]


def _field_default(f: dataclasses.Field):
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def _mapping(config, command: str, renamed: dict[str, str], no_option: dict[str, str], no_field: dict[str, str]):
    """(field, click option) pairs; asserts that everything else is a listed exception."""
    options = {p.opts[0]: p for p in _command(command).params}
    fields = {f.name: f for f in dataclasses.fields(config)}
    wanted = {name: renamed.get(name, "--" + name.replace("_", "-")) for name in fields if name not in no_option}
    missing = sorted(f"{name} (as {opt})" for name, opt in wanted.items() if opt not in options)
    assert missing == [], f"{config.__name__} fields without a `pcfi {command}` option: {missing}"
    extra = sorted(set(options) - set(wanted.values()) - set(no_field))
    assert extra == [], f"`pcfi {command}` options without a {config.__name__} field: {extra}"
    stale = sorted((set(no_option) - set(fields)) | (set(no_field) - set(options)))
    assert stale == [], f"exceptions listed for names that no longer exist: {stale}"
    return [(fields[name], options[opt]) for name, opt in wanted.items()]


def _assert_same_defaults(pairs) -> None:
    for f, option in pairs:
        default = _field_default(f)
        if option.required or option.multiple:
            # required options and repeatable ones (None = not given) stand for the field's empty default
            assert default in ("", (), None) or default == {}, f"{f.name}: {option.opts[0]} has no default but the field has {default!r}"
            continue
        shown = option.default.value if isinstance(option.default, enum.Enum) else option.default
        assert shown == default, f"{f.name} defaults to {default!r} but {option.opts[0]} to {shown!r}"


@pytest.mark.parametrize(
    "config, command, renamed, no_option, no_field",
    [
        (TrainConfig, "train", TRAIN_RENAMED, TRAIN_FIELDS_WITHOUT_OPTION, TRAIN_OPTIONS_WITHOUT_FIELD),
        (EvalConfig, "evaluate", EVAL_RENAMED, EVAL_FIELDS_WITHOUT_OPTION, EVAL_OPTIONS_WITHOUT_FIELD),
        (FinetuneConfig, "finetune", FINETUNE_RENAMED, FINETUNE_FIELDS_WITHOUT_OPTION, FINETUNE_OPTIONS_WITHOUT_FIELD),
    ],
    ids=["train", "evaluate", "finetune"],
)
def test_every_field_is_one_option_with_its_default(config, command, renamed, no_option, no_field):
    _assert_same_defaults(_mapping(config, command, renamed, no_option, no_field))


def test_the_check_sees_a_missing_option_and_a_changed_default():
    @dataclasses.dataclass
    class Drifted:
        """TrainConfig's first fields, one renamed and one with another default."""

        stage: str = "depth"  # not the --stage default
        steps_total: int = 1000  # no --steps-total option

    with pytest.raises(AssertionError, match=r"fields without a `pcfi train` option: \['steps_total \(as --steps-total\)'\]"):
        _mapping(Drifted, "train", {}, {}, {})
    options = {p.opts[0]: p for p in _command("train").params}
    with pytest.raises(AssertionError, match="stage defaults to 'depth' but --stage to 'joint'"):
        _assert_same_defaults([(dataclasses.fields(Drifted)[0], options["--stage"])])
