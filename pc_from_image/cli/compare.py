"""`pcfi compare PRED GT`: placeholder until the io/metrics modules land (filled by issue 2)."""

from __future__ import annotations

from pathlib import Path

import typer


def compare(
    pred: Path = typer.Argument(..., help="Predicted cloud (.ply, .obj, .npz)."),
    gt: Path = typer.Argument(..., help="Ground-truth cloud (.ply, .obj, .npz)."),
) -> None:
    """Metrics between two point-cloud files (Chamfer, F-score, EMD, IoU)."""
    raise NotImplementedError
