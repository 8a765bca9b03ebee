"""`pcfi compare PRED GT`: metrics between two point-cloud files, as a table or JSON."""

from __future__ import annotations

import enum
from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


class Protocol(str, enum.Enum):
    """Normalisation applied to both clouds before measuring (see docs/metrics.md)."""

    object = "object"
    pix3d = "pix3d"
    none = "none"


def compare(
    pred: Path = typer.Argument(..., help="Predicted cloud (.ply, .obj, .npz).", show_default=False),
    gt: Path = typer.Argument(..., help="Ground-truth cloud (.ply, .obj, .npz).", show_default=False),
    protocol: Protocol = typer.Option(
        Protocol.object,
        "--protocol",
        help="Normalisation: 'object' (GT bounding sphere -> unit sphere), 'pix3d' (each cloud bbox-centred, "
        "longest side 1) or 'none' (clouds as given).",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON instead of a table."),
    tau: float = typer.Option(0.01, "--tau", help="F-score distance threshold, in normalised units."),
) -> None:
    """Metrics between two point-cloud files (Chamfer, F-score, EMD, IoU)."""
    import math

    from pc_from_image.io.clouds import load_cloud
    from pc_from_image.io.errors import InputFileError

    if not (math.isfinite(tau) and tau > 0):
        raise fail(f"--tau: must be a positive distance, got {tau}; pass e.g. --tau 0.01")
    try:
        pred_points = load_cloud(pred)
        gt_points = load_cloud(gt)
    except InputFileError as exc:
        raise fail(str(exc)) from None

    from pc_from_image.metrics.report import compare_clouds

    try:
        result = compare_clouds(pred_points, gt_points, protocol=protocol.value, fscore_tau=tau)
    except ValueError as exc:
        # Clouds that load fine but cannot be measured together (e.g. a degenerate cloud).
        message = " ".join(str(exc).split())
        raise fail(f"{pred} vs {gt}: {message}; check that both files hold the intended clouds") from None

    if as_json:
        typer.echo(_to_json(result))
    else:
        _print_table(result, title=f"{pred.name} vs {gt.name} (protocol {protocol.value}, tau {tau:g})")


def _plain(value):
    """numpy scalars / arrays -> Python numbers / lists, recursively, for json.dumps."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def _to_json(result: dict) -> str:
    import json

    return json.dumps(_plain(result), indent=2, allow_nan=True)


def _rows(result: dict, prefix: str = ""):
    """(name, value) pairs of a nested metrics dict, nested keys joined by '.'."""
    for key, value in result.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _rows(value, prefix=f"{name}.")
        else:
            yield name, _plain(value)


def _print_table(result: dict, title: str) -> None:
    """Numbers as rows (metric, value, convention); text entries such as the unit go in the caption."""
    from rich.console import Console
    from rich.table import Table

    conventions = result.get("conventions") if isinstance(result.get("conventions"), dict) else {}
    rows = list(_rows({k: v for k, v in result.items() if k != "conventions"}))
    notes = [f"{name}: {value}" for name, value in rows if isinstance(value, str)]
    table = Table(title=title, caption="; ".join(notes) or None)
    table.add_column("metric", no_wrap=True)
    table.add_column("value", justify="right", no_wrap=True)
    table.add_column("convention")
    for name, value in rows:
        if isinstance(value, str):
            continue
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        table.add_row(name, shown, str(conventions.get(name, conventions.get(name.split(".")[-1], ""))))
    Console().print(table)
