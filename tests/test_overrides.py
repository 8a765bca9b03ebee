"""pc_from_image.overrides: the one dotted-override helper behind `--set` (model and synth configs)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from pc_from_image.overrides import parse_assignments, with_overrides


@dataclass(frozen=True)
class _Split:
    """A frozen section whose check spans two fields (as data.config.SplitConfig)."""

    train: float = 0.8  # fraction of the first part
    val: float = 0.1  # fraction of the second part

    def __post_init__(self) -> None:
        if self.train + self.val > 1.0:
            raise ValueError(f"train + val must be <= 1, got {self.train + self.val}")


@dataclass(frozen=True)
class _Frozen:
    """A frozen config with a nested section."""

    size: int = 128  # an integer field
    ranges: tuple[float, float] = (1.0, 2.0)  # a tuple field
    flag: bool = True  # a boolean field
    name: str = "hash"  # a string field
    split: _Split = field(default_factory=_Split)  # a nested frozen section


@dataclass
class _Mutable:
    """A mutable config (as ModelConfig) with a nested section."""

    width: float = 0.5  # a float field
    inner: _Split = field(default_factory=_Split)  # a nested section


def test_frozen_and_mutable_configs_get_coerced_copies():
    frozen = with_overrides(_Frozen(), {"size": 64, "ranges": [3, 4], "flag": False, "split.val": 0.2}, "cfg")
    assert frozen == _Frozen(size=64, ranges=(3, 4), flag=False, split=_Split(val=0.2))
    base = _Mutable()
    copied = with_overrides(base, {"width": 1}, "cfg")
    assert copied.width == 1.0 and isinstance(copied.width, float)
    assert base.width == 0.5 and copied.inner is not base.inner  # the input is untouched and not shared


def test_checks_run_once_on_the_finished_values():
    # train=0.95 alone breaks train + val <= 1; with val=0.05 set in the same call it is fine.
    assert with_overrides(_Frozen(), {"split.train": 0.95, "split.val": 0.05}, "cfg").split == _Split(0.95, 0.05)
    with pytest.raises(ValueError, match="train \\+ val must be <= 1"):
        with_overrides(_Frozen(), {"split.train": 0.95}, "cfg")


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"sizes": 1}, "override 'sizes': cfg has no field 'sizes'; choose from \\['flag', 'name', 'ranges', 'size', 'split'\\]"),
        ({"split.tain": 1}, "override 'split.tain': split has no field 'tain'"),
        ({"size.x": 1}, "override 'size.x': size has no field 'x'; choose from \\[\\]"),
        ({"split": 1}, "override 'split' names a section; set one of its fields, e.g. split.train"),
        ({"flag": 1}, "override 'flag' must be true or false, got 1"),
        ({"size": 1.5}, "override 'size': expected a value like 128, got 1.5"),
        ({"ranges": 3}, "override 'ranges': expected a value like \\[1.0, 2.0\\], got 3"),
        ({"name": 5}, 'override \'name\': expected a value like "hash", got 5'),
    ],
)
def test_bad_overrides_name_the_key(overrides, message):
    with pytest.raises(ValueError, match=message):
        with_overrides(_Frozen(), overrides, "cfg")


def test_parse_assignments_reads_json_values_else_strings():
    assert parse_assignments(["a.b=1", "c=x", "d=[1, 2]", "e=true"], "--set") == {"a.b": 1, "c": "x", "d": [1, 2], "e": True}
    with pytest.raises(ValueError, match="--set: expected KEY=VALUE, got 'a'"):
        parse_assignments(["a"], "--set")
