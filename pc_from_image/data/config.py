"""Typed configuration of the synthetic data set (`pcfi synth`), stored whole in manifest.json.

`SynthConfig` gathers everything that decides the bytes of an object file; two runs with equal
`SynthConfig.content_dict()` write identical files. `objects_per_category` and `categories` only
decide *which* objects exist, so a finished data set can be extended by re-running with more.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field

from pc_from_image import overrides as dotted_overrides
from pc_from_image.data.cameras import CameraConfig
from pc_from_image.data.render import RenderConfig
from pc_from_image.geometry.crop import DEFAULT_CROP_MARGIN

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class SplitConfig:
    """How objects (never views) are assigned to train / val / test."""

    train: float = 0.8  # fraction of objects in the training split
    val: float = 0.1  # fraction in the validation split; the rest is test
    rule: str = "hash"  # "hash": seeded hash of the object id (stable when N grows); "sorted": per category by index
    seed: int | None = None  # seed of the "hash" rule; None = the data set's seed (a re-render of the same models with another seed passes the first one's to keep every model's split)

    def __post_init__(self) -> None:
        if not (0.0 <= self.train <= 1.0 and 0.0 <= self.val <= 1.0 and self.train + self.val <= 1.0 + 1e-12):
            raise ValueError(f"split fractions must be in [0, 1] with train + val <= 1, got train={self.train}, val={self.val}")
        if self.rule not in ("hash", "sorted"):
            raise ValueError(f"split rule must be 'hash' or 'sorted', got {self.rule!r}")

    @property
    def test(self) -> float:
        return max(0.0, 1.0 - self.train - self.val)


@dataclass(frozen=True)
class SynthConfig:
    """One synthetic data set: which objects, how they are rendered, sampled and split."""

    seed: int = 0  # master seed; shapes, cameras, appearance and GT samples all derive from it
    size: int = 128  # rendered image side S in pixels (square images)
    objects_per_category: int = 100  # objects generated per category (indices 0 .. N-1)
    categories: tuple[str, ...] = ()  # categories to generate; empty = every category of the shape set
    gt_points: int = 16384  # area-weighted surface samples per object (canonical frame)
    camera: CameraConfig = field(default_factory=CameraConfig)  # view sampling
    render: RenderConfig = field(default_factory=RenderConfig)  # shading and backgrounds
    split: SplitConfig = field(default_factory=SplitConfig)  # object-level split rule
    crop_margin: float | None = DEFAULT_CROP_MARGIN  # render each view as the square crop around the silhouette with this margin (as preprocessing crops photos); None = the full frame
    compress_level: int = 1  # zlib level of the object files (1 = fast; 6 saves ~5 % more)

    def __post_init__(self) -> None:
        if self.size < 8:
            raise ValueError(f"size must be >= 8 pixels, got {self.size}")
        if self.objects_per_category < 0:
            raise ValueError(f"objects_per_category must be >= 0, got {self.objects_per_category}")
        if self.gt_points < 16384:
            raise ValueError(f"gt_points must be >= 16384 (the GT resolution the metrics assume), got {self.gt_points}")
        if self.crop_margin is not None and not self.crop_margin >= 0:
            raise ValueError(f"crop_margin must be >= 0 or None, got {self.crop_margin}")
        if not 0 <= self.compress_level <= 9:
            raise ValueError(f"compress_level must be in 0..9, got {self.compress_level}")
        if len(set(self.categories)) != len(self.categories):
            raise ValueError(f"categories contain duplicates: {list(self.categories)}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def content_dict(self) -> dict:
        """The fields that decide an object file's bytes (everything but which objects exist)."""
        d = self.to_dict()
        d.pop("objects_per_category")
        d.pop("categories")
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "SynthConfig":
        if isinstance(data, dict) and isinstance(data.get("camera"), dict) and "min_mask_pixels" not in data["camera"]:
            # A manifest from before camera redraws: its views were kept as drawn.
            data = {**data, "camera": {**data["camera"], "min_mask_pixels": 0}}
        return _from_dict(cls, data)


def _from_dict(cls, data: dict):
    """Rebuild a (nested) config dataclass from its `asdict` form (JSON lists become tuples)."""
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - names
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown fields {sorted(unknown)}")
    kwargs = {}
    for name, value in data.items():
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            kwargs[name] = _from_dict(hint, value)
        elif isinstance(value, list):
            kwargs[name] = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


def with_overrides(cfg: SynthConfig, overrides: dict) -> SynthConfig:
    """A new SynthConfig with dotted fields replaced, e.g. {"camera.fov_range_deg": [30, 40]}.

    Used to build shifted data sets (other lighting, textures, backgrounds, FOV) from the CLI.
    The rules and messages are every ``--set``'s (pc_from_image.overrides.with_overrides):
    ValueError naming the key for an unknown field or a value of the wrong kind; the config's
    own checks (ranges, probabilities) then run on the result.
    """
    return dotted_overrides.with_overrides(cfg, overrides, "synth config")
