"""The one ``--data`` grammar of `pcfi train`, `pcfi evaluate` and `pcfi finetune`.

| ``--data`` | kind | names |
|---|---|---|
| ``DIR`` | synth | a rendered data set (manifest.json), as `pcfi synth` and `pcfi render` write |
| ``synth:DIR`` | synth | the same, with its kind said |
| ``pix3d:ROOT`` | pix3d | a Pix3D tree (the folder holding pix3d.json) |
| ``folder:DIR`` | folder | a folder of photos + masks, without 3D ground truth |

A prefix is the text before the first ':' when it holds no '/', so ``./run:2`` and
``/data/run:2`` are bare folders whatever their colons, and ``run:2`` is an unknown prefix (the
message says to write ``./run:2``). Each command passes the kinds it takes (train: synth;
evaluate: synth, pix3d; finetune: all three). Parsing reads no file: opening the data set does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DATA_KINDS = ("synth", "pix3d", "folder")
# How each kind is written and what its folder is, for messages and help texts.
_PLACEHOLDER = {"synth": "DIR", "pix3d": "ROOT", "folder": "DIR"}
_FOLDER = {
    "synth": "a data set folder of `pcfi synth` / `pcfi render`",
    "pix3d": "the Pix3D folder holding pix3d.json",
    "folder": "a folder of photos + masks",
}


@dataclass(frozen=True)
class DataSpec:
    """A parsed ``--data`` value."""

    kind: str  # one of DATA_KINDS
    root: Path  # the folder it names (the text after the prefix, if any)

    def __str__(self) -> str:
        return f"{self.kind}:{self.root}"


def _check_allowed(allowed: tuple[str, ...]) -> tuple[str, ...]:
    allowed = tuple(allowed)
    unknown = [k for k in allowed if k not in DATA_KINDS]
    if not allowed or unknown:
        raise ValueError(f"allowed must be a non-empty subset of {DATA_KINDS}, got {allowed!r}")
    return allowed


def data_forms(allowed: tuple[str, ...] = DATA_KINDS, described: bool = True) -> str:
    """The accepted forms in words, e.g. "DIR or synth:DIR (a data set of ...) or pix3d:ROOT (...)";
    described=False gives the bare metavar "DIR|synth:DIR|pix3d:ROOT"."""
    allowed = _check_allowed(allowed)
    if not described:
        return "|".join(("DIR|synth:DIR" if k == "synth" else f"{k}:{_PLACEHOLDER[k]}") for k in allowed)
    parts = [("DIR or synth:DIR" if k == "synth" else f"{k}:{_PLACEHOLDER[k]}") + f" ({_FOLDER[k]})" for k in allowed]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]


def parse_data_spec(text: str, allowed: tuple[str, ...] = DATA_KINDS, option: str = "--data") -> DataSpec:
    """``text`` by the module docstring's grammar -> DataSpec, for a command that takes ``allowed``.

    option: how the caller's users name the value (messages start with it). ValueError, naming the
    forms the command takes, for an empty value, an unknown prefix, a prefix without a folder, or
    a kind the command does not take.
    """
    allowed = _check_allowed(allowed)
    text = str(text)
    forms = data_forms(allowed)
    if not text.strip():
        raise ValueError(f"{option} is empty; give {forms}")
    word, sep, rest = text.partition(":")
    if sep and "/" not in word:
        if word not in DATA_KINDS:
            raise ValueError(f"{option} {text}: unknown prefix '{word}:' (a folder whose name has a colon is written ./{text}); give {forms}")
        kind, root = word, rest
    else:
        kind, root = "synth", text
    if kind not in allowed:
        written = "DIR (or synth:DIR)" if kind == "synth" else f"{kind}:{_PLACEHOLDER[kind]}"
        raise ValueError(f"{option} {text}: this command takes {forms}, not {written} ({_FOLDER[kind]})")
    if not root:
        raise ValueError(f"{option} {kind}:{_PLACEHOLDER[kind]} needs {_FOLDER[kind]} after '{kind}:'")
    return DataSpec(kind, Path(root))
