"""The ``--data`` sources: one registry entry per kind, and the one grammar of `pcfi train`, `pcfi evaluate`, `pcfi finetune`.

| ``--data`` | kind | names | provides |
|---|---|---|---|
| ``DIR`` | synth | a rendered data set (manifest.json), as `pcfi synth` and `pcfi render` write | rendered, ground_truth, photos |
| ``synth:DIR`` | synth | the same, with its kind said | |
| ``pix3d:ROOT`` | pix3d | a Pix3D tree (the folder holding pix3d.json) | ground_truth, photos |
| ``folder:DIR`` | folder | a folder of photos + masks, without 3D ground truth | photos |

A kind is one ``DataSource`` entry in ``SOURCES`` (the ``_BUILT_IN`` table below, or
``register_source``): its name, how its path is written in help texts and messages, what the path
is, and one opener per thing it provides (PROVIDES):

    rendered      (root, split, categories=None, preload=False, n_points=...) -> a view Dataset with
                  SynthDataset's items: rendered image, mask, depth, K, centre and GT surface points,
                  train / val splits. `pcfi train --data` and `pcfi finetune --source` read it.
    ground_truth  (root, split, input_size, options) -> ViewSource: one split of views with 3D ground
                  truth to score against. `pcfi evaluate` reads it (options: its EvalConfig).
    photos        (root, pre, options) -> a Dataset whose items hold "image" (3, S, S) normalised by
                  ``pre`` (preprocess.prepare.Preprocessing), "mask" (1, S, S) bool and "K" (4,) of
                  the S x S input, no label read. `pcfi finetune --data` reads it (options: its FinetuneConfig).

Each command takes the kinds whose entry provides what it reads (``kinds_providing``): nothing lists
kinds per command. An opener is a callable or ``"module:function"``, imported on its first call, so
parsing ``--data`` imports no reader (and no torch); the built-in ones are in data/openers.py.

A prefix is the text before the first ':' when it holds no '/', so ``./run:2`` and
``/data/run:2`` are bare folders whatever their colons, and ``run:2`` is an unknown prefix (the
message says to write ``./run:2``). A bare folder is the kind whose entry says ``bare`` (synth).
Parsing reads no file: opening the data set does.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Union

RENDERED = "rendered"  # labelled rendered views (depth, GT points): pcfi train --data, pcfi finetune --source
GROUND_TRUTH = "ground_truth"  # views with 3D ground truth to score against: pcfi evaluate --data
PHOTOS = "photos"  # photo, mask and K as the network input, nothing else read: pcfi finetune --data
PROVIDES = (RENDERED, GROUND_TRUTH, PHOTOS)

Opener = Union[Callable[..., Any], str]  # a function, or "module:function" imported on first use


@dataclass(frozen=True)
class DataSource:
    """One ``--data`` kind (module docstring): how it is written, what it is and what it provides."""

    kind: str  # the prefix, e.g. "pix3d" in pix3d:ROOT
    placeholder: str  # how its path is written in help texts and messages: DIR, ROOT
    description: str  # what the path is, for messages: "the Pix3D folder holding pix3d.json"
    rendered: Opener | None = None  # -> labelled rendered views (SynthDataset's items); None = it has none
    ground_truth: Opener | None = None  # -> ViewSource of views with 3D ground truth; None = it has none
    photos: Opener | None = None  # -> Dataset of normalised image, mask, K; None = it has none
    bare: bool = False  # a value without a prefix is this kind (one kind only)

    @property
    def provides(self) -> tuple[str, ...]:
        """The PROVIDES names this kind has an opener for."""
        return tuple(name for name in PROVIDES if getattr(self, name) is not None)

    def forms(self) -> tuple[str, ...]:
        """How a value of this kind is written: ("pix3d:ROOT",); the bare kind ("DIR", "synth:DIR")."""
        prefixed = f"{self.kind}:{self.placeholder}"
        return (self.placeholder, prefixed) if self.bare else (prefixed,)

    def opener(self, what: str) -> Callable[..., Any]:
        """The function that opens ``what`` (one of self.provides), imported now if named by a string."""
        if what not in PROVIDES:
            raise ValueError(f"what must be one of {PROVIDES}, got {what!r}")
        target = getattr(self, what)
        if target is None:
            raise ValueError(f"{self.kind} data provides {', '.join(self.provides)}, not {what}")
        if isinstance(target, str):
            module, _, name = target.partition(":")
            target = getattr(importlib.import_module(module), name)
        return target


@dataclass
class ViewSource:
    """An opened split with 3D ground truth (a ``ground_truth`` opener's result): the views, their names and
    categories, and a header description. Items as data.dataset.SynthDataset documents them (image, mask,
    depth, K, center_uvz, points in the view object frame, category, object)."""

    views: Any  # torch Dataset of raw items (SynthDataset or Pix3DDataset)
    names: list[str]  # one name per item, e.g. "chair-00007/view03" or Pix3D's img path
    categories: list[str]  # one category name per item
    category_order: list[str]  # the data set's category order (table columns follow it)
    info: dict[str, Any]  # what the report header says about the data set
    input_size: int | None = None  # the crop side its views were cut at (Pix3D); None = any (TrainingSamples resizes them)


SOURCES: dict[str, DataSource] = {}  # kind -> entry, in registration order

_BUILT_IN = (
    DataSource(
        kind="synth",
        placeholder="DIR",
        description="a data set folder of `pcfi synth` / `pcfi render`",
        rendered="pc_from_image.data.dataset:SynthDataset",
        ground_truth="pc_from_image.data.openers:synth_ground_truth",
        photos="pc_from_image.data.openers:synth_photos",
        bare=True,
    ),
    DataSource(
        kind="pix3d",
        placeholder="ROOT",
        description="the Pix3D folder holding pix3d.json",
        ground_truth="pc_from_image.data.openers:pix3d_ground_truth",
        photos="pc_from_image.data.openers:pix3d_photos",
    ),
    DataSource(
        kind="folder",
        placeholder="DIR",
        description="a folder of photos + masks",
        photos="pc_from_image.data.openers:folder_photos",
    ),
)


def register_source(source: DataSource) -> DataSource:
    """Add a ``--data`` kind; returns it. ValueError for a kind already registered, a prefix that the
    grammar cannot read, an entry without an opener, or a second bare kind."""
    if source.kind in SOURCES:
        raise ValueError(f"data source {source.kind!r} is already registered")
    if not source.kind or ":" in source.kind or "/" in source.kind:
        raise ValueError(f"data source kind must be a non-empty prefix without ':' or '/', got {source.kind!r}")
    if not source.provides:
        raise ValueError(f"data source {source.kind!r} provides nothing: give one of the openers {PROVIDES}")
    if source.bare and any(s.bare for s in SOURCES.values()):
        raise ValueError(f"data source {source.kind!r}: a bare DIR is already {bare_kind()!r}")
    SOURCES[source.kind] = source
    return source


def unregister_source(kind: str) -> DataSource:
    """Remove a kind registered with register_source (tests); returns its entry."""
    return SOURCES.pop(kind)


for _source in _BUILT_IN:
    register_source(_source)


def data_kinds() -> tuple[str, ...]:
    """Every registered kind, in registration order."""
    return tuple(SOURCES)


def kinds_providing(what: str) -> tuple[str, ...]:
    """The kinds whose entry provides ``what`` (one of PROVIDES): the kinds a command that reads it takes."""
    if what not in PROVIDES:
        raise ValueError(f"what must be one of {PROVIDES}, got {what!r}")
    return tuple(kind for kind, source in SOURCES.items() if what in source.provides)


def bare_kind() -> str | None:
    """The kind a value without a prefix is (synth)."""
    return next((kind for kind, source in SOURCES.items() if source.bare), None)


@dataclass(frozen=True)
class DataSpec:
    """A parsed ``--data`` value."""

    kind: str  # a registered kind (SOURCES)
    root: Path  # the folder it names (the text after the prefix, if any)

    def __str__(self) -> str:
        return f"{self.kind}:{self.root}"

    @property
    def source(self) -> DataSource:
        """The registry entry of ``kind``."""
        return SOURCES[self.kind]

    def open(self, what: str, *args: Any, **kwargs: Any) -> Any:
        """Open ``what`` (one of PROVIDES) of this data set: its kind's opener called with (root, *args, **kwargs)."""
        return self.source.opener(what)(self.root, *args, **kwargs)


def _check_allowed(allowed: tuple[str, ...] | None) -> tuple[str, ...]:
    allowed = data_kinds() if allowed is None else tuple(allowed)
    unknown = [k for k in allowed if k not in SOURCES]
    if not allowed or unknown:
        raise ValueError(f"allowed must be a non-empty subset of {data_kinds()}, got {allowed!r}")
    return allowed


def data_forms(allowed: tuple[str, ...] | None = None, described: bool = True) -> str:
    """The accepted forms in words, e.g. "DIR or synth:DIR (a data set of ...) or pix3d:ROOT (...)";
    described=False gives the bare metavar "DIR|synth:DIR|pix3d:ROOT". allowed: kinds (default all)."""
    allowed = _check_allowed(allowed)
    if not described:
        return "|".join(form for k in allowed for form in SOURCES[k].forms())
    parts = [f"{' or '.join(SOURCES[k].forms())} ({SOURCES[k].description})" for k in allowed]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]


def parse_data_spec(text: str, allowed: tuple[str, ...] | None = None, option: str = "--data") -> DataSpec:
    """``text`` by the module docstring's grammar -> DataSpec, for a command that takes ``allowed``
    (kinds; default every registered one: a command passes ``kinds_providing(what it reads)``).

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
        if word not in SOURCES:
            raise ValueError(f"{option} {text}: unknown prefix '{word}:' (a folder whose name has a colon is written ./{text}); give {forms}")
        kind, root = word, rest
    else:
        kind, root = bare_kind(), text
        if kind is None:
            raise ValueError(f"{option} {text}: give {forms} (with its prefix)")
    source = SOURCES[kind]
    if kind not in allowed:
        written = f"{source.placeholder} (or {kind}:{source.placeholder})" if source.bare else source.forms()[0]
        raise ValueError(f"{option} {text}: this command takes {forms}, not {written} ({source.description})")
    if not root:
        raise ValueError(f"{option} {kind}:{source.placeholder} needs {source.description} after '{kind}:'")
    return DataSpec(kind, Path(root))

