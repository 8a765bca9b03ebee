"""Dotted-key overrides of nested config dataclasses: the one implementation behind every ``--set``.

    parse_assignments(["depth.width=0.25"], "--set")      -> {"depth.width": 0.25}
    with_overrides(cfg, {"depth.width": 0.25}, "model")    -> a copy of cfg with cfg.depth.width = 0.25

`pcfi train` / `finetune` set model-config fields (training.config.apply_overrides, mutable
dataclasses checked by ModelConfig.validate); `pcfi synth` sets data-set fields
(data.config.with_overrides, frozen dataclasses checked by their __post_init__). Every override is
applied before the copy is built, so a frozen config checks the finished values once, not each
half-changed state (train=0.95 with the default val=0.1 before val=0.05 arrives).

This module imports no torch, so the CLI can build and check configs cheaply.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any, TypeVar

Config = TypeVar("Config")


def parse_assignments(items: list[str] | tuple[str, ...], what: str) -> dict[str, Any]:
    """["a.b=1", "c=x"] -> {"a.b": 1, "c": "x"}; values are JSON when they parse, else strings."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"{what}: expected KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw.strip()
    return out


def with_overrides(cfg: Config, overrides: dict[str, Any], root: str) -> Config:
    """A new config with dotted keys set ("depth.width" -> cfg.depth.width); cfg is not modified.

    Values are coerced to the kind of the field they replace (int -> float, list -> tuple). An
    unknown key, a key naming a whole section, or a value of the wrong kind raises ValueError
    naming the key; root names the top level in those messages ("model", "synth config"). The
    copy is built by each dataclass's own constructor, so frozen configs run their __post_init__.
    """
    if not dataclasses.is_dataclass(cfg) or isinstance(cfg, type):
        raise ValueError(f"with_overrides needs a config dataclass instance, got {type(cfg).__name__}")
    values = _field_values(cfg)
    for key, value in overrides.items():
        parts = key.split(".")
        node, branch = cfg, values
        for i, name in enumerate(parts):
            names = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
            if name not in names:
                where = ".".join(parts[:i]) or root
                raise ValueError(f"override {key!r}: {where} has no field {name!r}; choose from {sorted(names)}")
            if i < len(parts) - 1:
                node, branch = getattr(node, name), branch[name]
        current = getattr(node, parts[-1])
        branch[parts[-1]] = _coerce(current, value, key)
    return _rebuilt(cfg, values)


def json_like(value: Any) -> str:
    """How a current config value is written on the command line (tuples as JSON lists)."""
    return json.dumps(list(value) if isinstance(value, tuple) else value)


def _field_values(cfg: Any) -> dict[str, Any]:
    """{field: value}, nested dicts for nested dataclasses (the tree the overrides are written into)."""
    return {
        f.name: _field_values(getattr(cfg, f.name)) if dataclasses.is_dataclass(getattr(cfg, f.name)) else getattr(cfg, f.name)
        for f in dataclasses.fields(cfg)
        if f.init
    }


def _rebuilt(template: Any, values: dict[str, Any]) -> Any:
    """A new instance of template's class from the value tree, inner dataclasses first."""
    kwargs = {}
    for name, value in values.items():
        current = getattr(template, name)
        kwargs[name] = _rebuilt(current, value) if dataclasses.is_dataclass(current) else value
    return dataclasses.replace(template, **kwargs)


def _coerce(current: Any, value: Any, key: str) -> Any:
    """value as the kind of the field's current value; ValueError naming the key otherwise."""
    if dataclasses.is_dataclass(current):
        first = dataclasses.fields(current)[0].name
        raise ValueError(f"override {key!r} names a section; set one of its fields, e.g. {key}.{first}")
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ValueError(f"override {key!r} must be true or false, got {value!r}")
        return value
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(current, float) and is_number:
        return float(value)
    if isinstance(current, int) and isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(current, tuple) and isinstance(value, (list, tuple)):
        return tuple(value)
    if isinstance(current, str) and isinstance(value, str):
        return value
    if current is None or (isinstance(current, str) and value is None):
        return value  # an optional field: its own checks decide
    raise ValueError(f"override {key!r}: expected a value like {json_like(current)}, got {value!r}")
