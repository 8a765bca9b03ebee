"""`pcfi render --shapenet ROOT --out DIR`: render ShapeNetCore models into the `pcfi synth` format."""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def render(
    shapenet: Path = typer.Option(..., "--shapenet", help="ShapeNetCore v1 or v2 root (<synset>/<model_id>/...).", show_default=False),
    out: Path = typer.Option(..., "--out", help="Output folder (created; re-running resumes).", show_default=False),
    split: str = typer.Option("r2n2", "--split", help="Split rule: r2n2 (sorted ids per synset, first 80 % train)."),
    version: str = typer.Option("auto", "--version", help="ShapeNetCore layout: auto, v1 (model.obj) or v2 (models/model_normalized.obj)."),
    views: int = typer.Option(12, "--views", help="Views rendered per model."),
    size: int = typer.Option(128, "--size", help="Rendered image side S in pixels."),
    seed: int = typer.Option(0, "--seed", help="Master seed (cameras, materials, lights, GT samples)."),
    categories: list[str] = typer.Option(
        None, "--categories", help="Categories to render (repeat or comma-separate); default all 13 present."
    ),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes."),
    gt_points: int = typer.Option(16384, "--gt-points", help="GT surface samples per model (>= 16384)."),
    part_split: str = typer.Option("material", "--part-split", help="Part ids from OBJ material groups, object, group or none."),
) -> None:
    """Render RGB, depth, mask, cameras and GT samples of ShapeNet models (readable by SynthDataset)."""
    import dataclasses

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.table import Table

    from pc_from_image.data.adapters.shapenet import CATEGORY_NAMES
    from pc_from_image.data.adapters.shapenet_render import ShapeNetConfig, render_shapenet
    from pc_from_image.data.config import SynthConfig

    names = [c.strip() for item in (categories or []) for c in item.split(",") if c.strip()]
    unknown = [c for c in names if c not in CATEGORY_NAMES]
    if unknown:
        raise fail(f"--categories: unknown {', '.join(unknown)}; choose from {', '.join(CATEGORY_NAMES)}")
    if workers < 1:
        raise fail(f"--workers: must be >= 1, got {workers}")
    try:
        base = SynthConfig()
        cfg = SynthConfig(
            seed=seed,
            size=size,
            categories=tuple(names),
            gt_points=gt_points,
            camera=dataclasses.replace(base.camera, views=views),
        )
        sn = ShapeNetConfig(version=version, split=split, part_split=part_split)
    except ValueError as exc:
        raise fail(str(exc)) from None

    console = Console(stderr=True)
    columns = (TextColumn("[bold]render"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("models", total=None, last="")

        def _progress(done: int, total: int, oid: str) -> None:
            bar.update(task, completed=done, total=total, last=oid)

        try:
            summary = render_shapenet(shapenet, out, cfg, sn, workers=workers, progress=_progress)
        except (ValueError, OSError) as exc:
            raise fail(str(exc)) from None

    table = Table(title=f"pcfi render {summary.root} ({summary.version}) -> {out}", show_header=False)
    table.add_row("models with an OBJ", str(summary.planned))
    table.add_row("written / skipped (already done)", f"{summary.written} / {summary.skipped}")
    if summary.missing:
        table.add_row("model folders without the OBJ", f"{len(summary.missing)} (listed in manifest.json source.missing)")
    table.add_row("views written", str(summary.views_written))
    table.add_row("time", f"{summary.seconds:.1f} s ({summary.views_per_second:.1f} views/s, {workers} workers)")
    table.add_row("data set on disk", f"{summary.total_bytes / 1e6:.1f} MB")
    table.add_row("objects per split (R2N2)", ", ".join(f"{k} {v}" for k, v in summary.split_counts.items()))
    console.print(table)
    if summary.failed:
        for oid, err in summary.failed[:10]:
            console.print(f"[red]failed[/red] {oid}: {err}")
        raise fail(f"{len(summary.failed)} models failed (listed above); re-run the same command to retry them", exit_code=1)
