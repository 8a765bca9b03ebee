"""Checkpoint files: written atomically, read with ``torch.load(weights_only=True)`` (data, never code).

A checkpoint is one dict of plain values and tensors (docs/training.md):

    format "pcfi-checkpoint", format_version, package_version,
    model_kind "pipeline" (DepthIntermediationNet) | "psgn" (PSGN baseline), stage,
    config {"model": ModelConfig.to_dict(), "train": TrainConfig.to_dict()},
    preprocessing {input_size, mean, std, mask_channel},
    model (state dict), optimizer (state dict), scaler (GradScaler state or None),
    step, rng {torch, numpy, python, cuda}, metrics {train, val, best_score, best_step}

Every failure to use a file is a ``CheckpointError`` whose message names the file. Reading and
rebuilding (``load_checkpoint``, ``build_model``, ``load_model``) live in ``models.build``.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from pc_from_image import __version__
from pc_from_image.config import ModelConfig
from pc_from_image.io.atomic import atomic_path
from pc_from_image.io.errors import OutputFileError

# Reading and rebuilding live in models.build (inference must not import training); these names
# stay importable from here for the training code and its callers.
from pc_from_image.models.build import (  # noqa: F401
    FORMAT,
    FORMAT_VERSION,
    MODEL_KINDS,
    MODELS,
    REQUIRED_KEYS,
    CheckpointError,
    build_model,
    load_checkpoint,
    load_model,
    load_state,
    model_config_of,
)

_REQUIRED = REQUIRED_KEYS


def to_cpu(obj: Any) -> Any:
    """A copy of nested dicts / lists / tuples with every tensor on the CPU (checkpoints load anywhere)."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return type(obj)((k, to_cpu(v)) for k, v in obj.items())
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_cpu(v) for v in obj)
    return obj


class CheckpointWriteError(OutputFileError):
    """A checkpoint that could not be written (full disk, no permission); the file before it is intact."""


def save_checkpoint(path: str | os.PathLike[str], payload: dict[str, Any]) -> Path:
    """Write ``payload`` (see the module docstring) to ``path`` atomically; returns the path.

    The format keys are filled in here. A reader never sees a half-written file: the bytes go to
    a temporary file in the same folder, which is renamed over ``path`` once complete. A failed
    write (a full disk) raises CheckpointWriteError naming ``path``; the temporary file is gone and
    the checkpoint that was at ``path`` is unchanged, so the run resumes from it.
    """
    path = Path(path)
    data = {"format": FORMAT, "format_version": FORMAT_VERSION, "package_version": __version__, **payload}
    try:
        with atomic_path(path) as tmp:
            torch.save(data, tmp)
    except OSError as exc:
        raise CheckpointWriteError(path, f"could not write the checkpoint ({_os_reason(exc)})", _write_fix(path, exc.errno)) from None
    except RuntimeError as exc:
        # torch's zip writer reports a failed write (ENOSPC included) as a RuntimeError without the errno.
        if "PytorchStreamWriter" not in str(exc) and "file write failed" not in str(exc):
            raise
        raise CheckpointWriteError(path, "could not write the checkpoint (file write failed: is the disk full?)", _write_fix(path, None)) from None
    return path


def _os_reason(exc: OSError) -> str:
    return exc.strerror or (os.strerror(exc.errno) if exc.errno else str(exc)) or type(exc).__name__


def _write_fix(path: Path, code: int | None) -> str:
    kept = f"{path.name} there before is unchanged" if path.exists() else f"no {path.name} was written"
    if code == errno.ENOENT and not path.parent.is_dir():
        return f"create the folder {path.parent} first (or write elsewhere); {kept}"
    if code in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"make {path.parent} writable or write elsewhere; {kept}"
    return f"free space on the disk of {path.parent} (or write elsewhere), then run again (a training run: with --resume); {kept}"


def config_differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Dotted keys where two plain config dicts differ, as "key (a vs b)" strings, sorted."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b)):
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in a or key not in b:
                out.append(f"{name} ({a.get(key, '<missing>')!r} vs {b.get(key, '<missing>')!r})")
            else:
                out.extend(config_differences(a[key], b[key], name))
        return out
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        a, b = list(a), list(b)
    return [] if a == b else [f"{prefix} ({a!r} vs {b!r})"]


def stored_model_dict(ckpt: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint's model config as this version writes it: fields added since the checkpoint
    was written take their defaults (so an older run still resumes), unreadable ones stay raw."""
    stored = ckpt["config"]["model"]
    try:
        return ModelConfig.from_dict(stored).to_dict()
    except ValueError:
        return stored


def check_model_config(ckpt: dict[str, Any], model_cfg: ModelConfig, path: str | os.PathLike[str], what: str) -> None:
    """CheckpointError naming the differing keys unless the stored model config equals ``model_cfg``."""
    stored = stored_model_dict(ckpt)
    wanted = model_cfg.to_dict()
    diff = config_differences(stored, wanted)
    if diff:
        shown = ", ".join(diff[:6]) + (f", ... ({len(diff)} in all)" if len(diff) > 6 else "")
        preset = ckpt["config"].get("train", {}).get("preset", "?")
        raise CheckpointError(
            path,
            f"checkpoint (preset {preset!r}) was made for another model config than {what}: "
            f"differs in {shown} (checkpoint vs wanted)",
            "use the same --preset/--set options as the run that wrote it, or another checkpoint",
        )


# Config fields that shape no weight (how key points are picked, test-time flip averaging, the
# centre depth's calibration): a sub-network trained with one value starts a run with another.
WEIGHTLESS = ("completion.keypoint_pool", "depth.flip_test", "depth.center_depth_fit")


def matching_components(ckpt: dict[str, Any], kind: str, model_cfg: ModelConfig) -> tuple[list[str], dict[str, list[str]]]:
    """Which sub-networks of a checkpoint fit a network of ``kind`` built from ``model_cfg``.

    Returns (names of matching components, {other component: its differing config keys}). A
    component matches when the checkpoint is of the same kind and every config section that
    decides its weights is equal.
    """
    if ckpt["model_kind"] != kind:
        return [], {name: [f"model kind ({ckpt['model_kind']!r} vs {kind!r})"] for name in MODELS[kind].components}
    stored, wanted = stored_model_dict(ckpt), model_cfg.to_dict()
    ok: list[str] = []
    bad: dict[str, list[str]] = {}
    entry = MODELS[kind]
    for name, sections in entry.components.items():
        diff = [d for s in sections for d in config_differences(stored.get(s), wanted.get(s), s)]
        ignored = WEIGHTLESS + entry.ignored_fields(name)
        diff = [d for d in diff if not d.startswith(tuple(f"{w} (" for w in ignored))]
        if diff:
            bad[name] = diff
        else:
            ok.append(name)
    return ok, bad


def load_components(model: nn.Module, ckpt: dict[str, Any], components: list[str], path: str | os.PathLike[str]) -> None:
    """Copy the weights of the named top-level sub-networks ("" = all) from a checkpoint into model."""
    own = model.state_dict()
    owner = MODELS[ckpt["model_kind"]].owner  # load_checkpoint refuses an unregistered kind
    state = {key: value for key, value in ckpt["model"].items() if owner(key) in components}
    expected = [k for k in own if owner(k) in components]
    missing = sorted(set(expected) - set(state))
    extra = sorted(set(state) - set(own))
    shape = sorted(k for k in state if k in own and own[k].shape != state[k].shape)
    if missing or extra or shape:
        detail = f"missing {missing[:3]}, unexpected {extra[:3]}, wrong shape {shape[:3]}"
        raise CheckpointError(path, f"weights of {components} do not fit the network ({detail})", "retrain the earlier stage with this version")
    model.load_state_dict(state, strict=False)
