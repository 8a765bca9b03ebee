"""Which checkpoint to use when none is named: $PCFI_WEIGHTS, else the shipped file.

The environment variable comes first so that it can point at newer weights than the shipped
ones. The shipped file is looked up beside the package's repository root (an editable install
or a checkout), then under the current folder.
"""

from __future__ import annotations

import os
from pathlib import Path

SHIPPED_WEIGHTS = Path("weights") / "pcfi-cpu-surface-mix50.pt"
WEIGHTS_ENV = "PCFI_WEIGHTS"


class NoWeightsError(ValueError):
    """Neither $PCFI_WEIGHTS nor the shipped checkpoint is there."""


def default_weights() -> Path | None:
    """$PCFI_WEIGHTS if set, else the shipped checkpoint beside the package's repo root or under the cwd."""
    env = os.environ.get(WEIGHTS_ENV)
    if env:
        return Path(env)
    repo_root = Path(__file__).resolve().parents[2]
    for candidate in (repo_root / SHIPPED_WEIGHTS, Path.cwd() / SHIPPED_WEIGHTS):
        if candidate.is_file():
            return candidate
    return None


def require_default_weights(option: str = "weights=") -> Path:
    """default_weights(), or NoWeightsError saying how to get weights (option: how the caller names them)."""
    found = default_weights()
    if found is None:
        raise NoWeightsError(
            f"no weights: {SHIPPED_WEIGHTS} is not here and ${WEIGHTS_ENV} is not set; pass {option}FILE "
            f"(a checkpoint of `pcfi train`, e.g. runs/joint/best.pt) or set {WEIGHTS_ENV}"
        )
    return found
