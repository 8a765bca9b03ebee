"""Release files: a trained checkpoint without its optimizer and RNG state, weights in fp16.

A release file is still a normal checkpoint (same format, config and preprocessing), so every
command that takes ``--weights`` reads it. Floating-point weights are stored in ``dtype`` and
cast back to the network's float32 on load (``load_state_dict`` copies into the float32
parameters), which halves the file with a relative rounding of at most 2^-11 per weight.

``settings`` change stored model-config fields that shape no weight (``depth.flip_test``,
``completion.keypoint_pool``): how the release runs, not what it learned. A setting that changes
the network's shape is refused, because the weights would no longer fit, unless it is in
``RESHAPERS``: a larger ``depth.width`` widens the trained depth network so that it computes
(almost) the same function (models.widen, Net2WiderNet), a start for a wider run.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import torch

from pc_from_image.training.checkpoint import load_checkpoint, save_checkpoint

# Training-only state that inference never reads.
_DROPPED = ("optimizer", "scaler", "rng")
_DTYPES = {"float16": torch.float16, "bfloat16": torch.bfloat16, "float32": torch.float32}


def release_payload(
    ckpt: dict[str, Any], dtype: str = "float16", source: str | None = None, settings: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The checkpoint dict minus training state, floating tensors cast to ``dtype``, ``settings``
    ({"depth.flip_test": True}) applied to the stored model config."""
    if dtype not in _DTYPES:
        raise ValueError(f"dtype must be one of {sorted(_DTYPES)}, got {dtype!r}")
    target = _DTYPES[dtype]
    out = {k: v for k, v in ckpt.items() if k not in _DROPPED and k not in ("format", "format_version", "package_version")}
    state = ckpt["model"]
    out["release"] = {"dtype": dtype, "source": source, "source_package_version": ckpt.get("package_version")}
    if settings:
        model_cfg, state = _with_settings(ckpt, settings)
        out["config"] = {**ckpt["config"], "model": model_cfg}
        out["release"]["settings"] = dict(settings)
    out["model"] = {k: (v.to(target) if v.is_floating_point() else v) for k, v in state.items()}
    return out


def _widen_depth(ckpt: dict[str, Any], cfg: Any) -> dict[str, torch.Tensor]:
    """The stored weights with the depth network widened to cfg.depth.width (models.widen)."""
    from pc_from_image.config import ModelConfig
    from pc_from_image.models.build import build_model, load_state
    from pc_from_image.models.widen import widen_depth_net

    if ckpt["model_kind"] != "pipeline":
        raise ValueError(f"--set depth.width: only a pipeline checkpoint has a depth network to widen (this is {ckpt['model_kind']!r})")
    narrow = build_model("pipeline", ModelConfig.from_dict(ckpt["config"]["model"]))
    load_state(narrow, ckpt["model"], "checkpoint")
    wide = build_model("pipeline", cfg)
    state = {k: v for k, v in narrow.state_dict().items() if not k.startswith("depth_net.")}
    state.update({f"depth_net.{k}": v for k, v in widen_depth_net(narrow.depth_net, cfg.depth.width).state_dict().items()})
    wide.load_state_dict(state)  # strict: every key of the wide network is there, with its shape
    return wide.state_dict()


# Settings that shape weights, with the rule that maps the trained weights to the new shape.
RESHAPERS = {"depth.width": _widen_depth}


def _with_settings(ckpt: dict[str, Any], settings: dict[str, Any]) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """(the stored model config with ``settings`` applied, the weights for it), checked against the network's shapes."""
    from pc_from_image.config import ModelConfig
    from pc_from_image.models.build import build_model
    from pc_from_image.overrides import with_overrides

    cfg = with_overrides(ModelConfig.from_dict(ckpt["config"]["model"]), settings, "model").validate()
    state = ckpt["model"]
    for key in sorted(set(settings) & set(RESHAPERS)):
        state = RESHAPERS[key]({**ckpt, "model": state}, cfg)
    expected = {k: tuple(v.shape) for k, v in build_model(ckpt["model_kind"], cfg).state_dict().items()}
    if expected != {k: tuple(v.shape) for k, v in state.items()}:
        raise ValueError(
            f"--set {', '.join(sorted(settings))}: changes the network's shape, so the trained weights would not fit; "
            "at export only settings that shape no weight can change (e.g. depth.flip_test, completion.keypoint_pool), "
            f"and {', '.join(sorted(RESHAPERS))} (widened)"
        )
    return cfg.to_dict(), state


def export_checkpoint(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], dtype: str = "float16", settings: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write the release file of ``src`` to ``dst`` atomically; returns {path, bytes, sha256, dtype}."""
    ckpt = load_checkpoint(src, map_location="cpu")
    path = save_checkpoint(dst, release_payload(ckpt, dtype, source=Path(src).name, settings=settings))
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return {"path": str(path), "bytes": Path(path).stat().st_size, "sha256": digest, "dtype": dtype}
