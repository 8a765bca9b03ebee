"""Networks from checkpoint files: build, read, check and load (no training code imported).

Inference (``inference.reconstructor``), evaluation and training all rebuild a network the same
way: read the file with ``torch.load(weights_only=True)`` (tensors and plain values, never code),
check its format keys, rebuild the network from the stored model config, load the weights
strictly. Writing checkpoints, resuming and component matching stay in ``training.checkpoint``,
which re-exports these names.

Every failure to use a file is a ``CheckpointError`` whose message is one line naming the file,
the reason and the fix.
"""

from __future__ import annotations

import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import torch
from torch import nn

from pc_from_image.config import ModelConfig
from pc_from_image.io.errors import InputFileError

FORMAT = "pcfi-checkpoint"
FORMAT_VERSION = 1
REQUIRED_KEYS = ("format_version", "model_kind", "stage", "config", "preprocessing", "model", "step")
_FIX_CORRUPT = "use another checkpoint, e.g. best.pt instead of last.pt, or retrain"


class CheckpointError(InputFileError):
    """A checkpoint that is missing, truncated, not ours, or made for another model config."""


@dataclass(frozen=True)
class ModelEntry:
    """One registered model kind: what a checkpoint's ``model_kind`` rebuilds."""

    name: str  # the checkpoint's model_kind
    build: Callable[[ModelConfig], nn.Module]  # fresh network from a model config
    # sub-network ("" = the whole network; nested ones dotted) -> the model-config sections that
    # decide its weights: a sub-network of a checkpoint can start another run when its sections are
    # equal (stages chain via init_from; training.checkpoint.matching_components). A weight belongs
    # to the longest component its name starts with.
    components: dict[str, tuple[str, ...]]
    # nested component -> the dotted config fields that shape only it: every other component still
    # fits when only these differ (a new centre head on a trained depth network)
    owned: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def owner(self, key: str) -> str | None:
        """The component a state-dict key belongs to (the longest matching prefix), or None."""
        hits = [c for c in self.components if c == "" or key.startswith(c + ".")]
        return max(hits, key=len) if hits else None

    def ignored_fields(self, component: str) -> tuple[str, ...]:
        """Fields whose differences do not stop ``component`` from fitting: those the other nested
        components own (they shape only those; a new offset head leaves the centre head's weights fitting)."""
        return tuple(f for nested, fields in self.owned.items() if nested != component for f in fields)


MODELS: dict[str, ModelEntry] = {}


def register_model(
    name: str, components: dict[str, tuple[str, ...]], owned: dict[str, tuple[str, ...]] | None = None
) -> Callable[[Callable[[ModelConfig], nn.Module]], Callable[[ModelConfig], nn.Module]]:
    """Decorator: register ``build(model_cfg) -> nn.Module`` as model kind ``name`` (as timm's
    ``@register_model``); ``components``, ``owned`` as ModelEntry's."""

    def add(build: Callable[[ModelConfig], nn.Module]) -> Callable[[ModelConfig], nn.Module]:
        if name in MODELS:
            raise ValueError(f"model kind {name!r} is already registered")
        MODELS[name] = ModelEntry(name, build, dict(components), dict(owned or {}))
        return build

    return add


# The builders import their network lazily: reading a checkpoint's header needs none of them.
@register_model(
    "pipeline",
    components={
        "depth_net": ("depth",),
        "depth_net.center_head": ("depth",),
        "depth_net.offset_head": ("depth",),
        "completion": ("completion_kind", "completion", "pcn"),
    },
    owned={
        "depth_net.center_head": ("depth.center_pool", "depth.center_hidden"),
        "depth_net.offset_head": ("depth.offset_head", "depth.offset_hidden"),
    },
)
def _pipeline(model_cfg: ModelConfig) -> nn.Module:
    from pc_from_image.models.pipeline import DepthIntermediationNet

    return DepthIntermediationNet(model_cfg)


@register_model("psgn", components={"": ("depth", "psgn")})
def _psgn(model_cfg: ModelConfig) -> nn.Module:
    from pc_from_image.models.baselines.psgn import PSGN

    return PSGN(model_cfg)


MODEL_KINDS = tuple(MODELS)  # the built-in kinds; MODELS is the live registry


def build_model(kind: str, model_cfg: ModelConfig) -> nn.Module:
    """The network a checkpoint of ``kind`` holds, freshly initialised from ``model_cfg``."""
    if kind not in MODELS:
        raise ValueError(f"model kind must be one of {tuple(MODELS)}, got {kind!r}")
    return MODELS[kind].build(model_cfg)


def _unreadable(path: Path, exc: Exception) -> CheckpointError:
    """One line for a file torch.load refuses (torch's weights_only message is a whole paragraph)."""
    if isinstance(exc, pickle.UnpicklingError) and "weights only" in str(exc).lower():
        return CheckpointError(
            path,
            "not a readable checkpoint (it holds pickled Python objects, which weights_only loading refuses)",
            "give a checkpoint written by `pcfi train`, `pcfi finetune` or `pcfi export`",
        )
    lines = str(exc).strip().splitlines()
    detail = type(exc).__name__ + (f": {lines[0][:120]}" if lines else "")
    return CheckpointError(path, f"not a readable checkpoint (truncated or corrupt: {detail})", _FIX_CORRUPT)


def load_checkpoint(path: str | os.PathLike[str], map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read and check a checkpoint; tensors go to ``map_location``. Raises CheckpointError."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(path, "no such checkpoint file", "check the path (a run folder holds last.pt and best.pt)")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types for a bad zip / pickle
        raise _unreadable(path, exc) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(path, f"not a {FORMAT} file", "give a checkpoint written by `pcfi train`")
    missing = [k for k in REQUIRED_KEYS if k not in ckpt]
    if missing:
        raise CheckpointError(path, f"checkpoint lacks {missing}", "the file is damaged or from another tool; retrain")
    if ckpt["format_version"] != FORMAT_VERSION:
        raise CheckpointError(
            path,
            f"checkpoint format v{ckpt['format_version']} is not v{FORMAT_VERSION}",
            f"use pcfi {ckpt.get('package_version', '?')} or retrain with this version",
        )
    if ckpt["model_kind"] not in MODELS:
        raise CheckpointError(path, f"unknown model kind {ckpt['model_kind']!r}", f"expected one of {tuple(MODELS)}")
    cfg = ckpt["config"]
    if not isinstance(cfg, dict) or not isinstance(cfg.get("model"), dict):
        raise CheckpointError(path, "checkpoint has no model config", "the file is damaged; retrain")
    return ckpt


def model_config_of(ckpt: dict[str, Any], path: str | os.PathLike[str]) -> ModelConfig:
    """The ModelConfig stored in a loaded checkpoint (CheckpointError if this version cannot read it)."""
    try:
        return ModelConfig.from_dict(ckpt["config"]["model"])
    except ValueError as exc:
        raise CheckpointError(path, f"stored model config is not readable by this version ({exc})", "retrain with this version") from None


def load_state(model: nn.Module, state: dict[str, torch.Tensor], path: str | os.PathLike[str]) -> None:
    """model.load_state_dict(state, strict=True), with a CheckpointError naming the file on mismatch."""
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()
        detail = " ".join(line.strip() for line in first[:3])
        raise CheckpointError(path, f"weights do not fit the network ({detail})", "the checkpoint is from another model version; retrain") from None


def load_model(path: str | os.PathLike[str], device: str | torch.device = "cpu") -> tuple[nn.Module, dict[str, Any]]:
    """(network in eval mode on ``device``, the checkpoint dict) rebuilt from the stored config."""
    ckpt = load_checkpoint(path, map_location="cpu")
    model_cfg = model_config_of(ckpt, path)
    model = build_model(ckpt["model_kind"], model_cfg)
    load_state(model, ckpt["model"], path)
    return model.to(device).eval(), ckpt


def preset_of(ckpt: dict[str, Any]) -> str | None:
    """The preset a checkpoint's network was built from: the one its training run names, else the
    preset whose model config equals the stored one (fine-tuning and export keep the network but
    not the preset's name), else None (a custom config)."""
    train = ckpt.get("config", {}).get("train")
    named = train.get("preset") if isinstance(train, dict) else None
    if named:
        return str(named)
    from pc_from_image.config import PRESETS, get_preset

    try:
        stored = ModelConfig.from_dict(ckpt["config"]["model"]).to_dict()
    except (KeyError, TypeError, ValueError):
        return None
    for name in PRESETS:
        if get_preset(name).to_dict() == stored:
            return name
    return None
