"""``--init-from``: which sub-networks of earlier stages' checkpoints start a run.

Stages chain through checkpoints (docs/training.md): a depth run and a completion run start the
joint one. A sub-network of a checkpoint fits when the model-config sections that decide its
weights (models.build MODELS[kind].components) equal the run's (training.checkpoint.matching_components).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pc_from_image.config import ModelConfig
from pc_from_image.training.checkpoint import CheckpointError, load_checkpoint, matching_components
from pc_from_image.training.stages import trained_components


@dataclass(frozen=True)
class InitSource:
    """One ``--init-from`` checkpoint, read and matched against the run's network."""

    path: Path  # the checkpoint file
    ckpt: dict[str, Any]  # its contents (training.checkpoint.load_checkpoint)
    fits: list[str]  # its sub-networks whose config sections equal the run's ("" = the whole network)
    misfits: dict[str, list[str]]  # the other sub-networks -> their differing config keys


def check_init_from(path: Path, kind: str, model_cfg: ModelConfig) -> InitSource:
    """Read ``path`` and match it against a network of ``kind`` built from ``model_cfg``.
    CheckpointError (one line, the differences) when no sub-network fits."""
    ckpt = load_checkpoint(path, map_location="cpu")
    ok, bad = matching_components(ckpt, kind, model_cfg)
    if not ok:
        shown = "; ".join(f"{name or 'network'}: {', '.join(d[:3])}" for name, d in bad.items())
        raise CheckpointError(
            path,
            f"no sub-network of this checkpoint (preset {ckpt['config'].get('train', {}).get('preset', '?')!r}) fits "
            f"this run (checkpoint vs wanted: {shown})",
            "use the same --preset/--set options as the earlier stage",
        )
    return InitSource(path, ckpt, ok, bad)


def choose_init_sources(inits: list[InitSource]) -> list[list[str]]:
    """Which fitting sub-networks to load from each of several --init-from checkpoints, in order.

    A later checkpoint replaces a sub-network only if its own stage trained it (a completion-stage
    file also carries the depth network it was started from, untouched, or a random one), so
    ``--init-from depth/best.pt --init-from completion/best.pt`` takes each network from the run
    that trained it. A sub-network that no listed stage trained comes from the first file that fits.
    """
    chosen: dict[str, int] = {}
    for i, source in enumerate(inits):
        trained = trained_components(source.ckpt["stage"])
        for comp in source.fits:
            # a stage that trained a network trained its nested parts too (depth_net -> depth_net.center_head)
            if comp not in chosen or any(t == "" or comp == t or comp.startswith(t + ".") for t in trained):
                chosen[comp] = i
    return [[c for c in inits[i].fits if chosen.get(c) == i] for i in range(len(inits))]
