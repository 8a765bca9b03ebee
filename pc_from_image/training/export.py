"""Release files: a trained checkpoint without its optimizer and RNG state, weights in fp16.

A release file is still a normal checkpoint (same format, config and preprocessing), so every
command that takes ``--weights`` reads it. Floating-point weights are stored in ``dtype`` and
cast back to the network's float32 on load (``load_state_dict`` copies into the float32
parameters), which halves the file with a relative rounding of at most 2^-11 per weight.

``settings`` change stored model-config fields that shape no weight (``depth.flip_test``,
``completion.keypoint_pool``): how the release runs, not what it learned. A setting that changes
the network's shape is refused, because the weights would no longer fit.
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
    out["model"] = {k: (v.to(target) if v.is_floating_point() else v) for k, v in ckpt["model"].items()}
    out["release"] = {"dtype": dtype, "source": source, "source_package_version": ckpt.get("package_version")}
    if settings:
        out["config"] = {**ckpt["config"], "model": _with_settings(ckpt, settings)}
        out["release"]["settings"] = dict(settings)
    return out


def _with_settings(ckpt: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """The stored model config with ``settings`` applied, checked against the stored weights."""
    from pc_from_image.config import ModelConfig
    from pc_from_image.models.build import build_model
    from pc_from_image.overrides import with_overrides

    cfg = with_overrides(ModelConfig.from_dict(ckpt["config"]["model"]), settings, "model").validate()
    expected = {k: tuple(v.shape) for k, v in build_model(ckpt["model_kind"], cfg).state_dict().items()}
    if expected != {k: tuple(v.shape) for k, v in ckpt["model"].items()}:
        raise ValueError(
            f"--set {', '.join(sorted(settings))}: changes the network's shape, so the trained weights would not fit; "
            "at export only settings that shape no weight can change (e.g. depth.flip_test, completion.keypoint_pool)"
        )
    return cfg.to_dict()


def export_checkpoint(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], dtype: str = "float16", settings: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write the release file of ``src`` to ``dst`` atomically; returns {path, bytes, sha256, dtype}."""
    ckpt = load_checkpoint(src, map_location="cpu")
    path = save_checkpoint(dst, release_payload(ckpt, dtype, source=Path(src).name, settings=settings))
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return {"path": str(path), "bytes": Path(path).stat().st_size, "sha256": digest, "dtype": dtype}
