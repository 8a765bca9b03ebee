"""`pcfi synth --out DIR`: render the procedural training set (resumable, parallel)."""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def synth(
    out: Path = typer.Option(..., "--out", help="Output folder (created; re-running resumes).", show_default=False),
    objects_per_category: int = typer.Option(100, "--objects-per-category", "-n", help="Objects per category."),
    views: int = typer.Option(12, "--views", help="Views rendered per object."),
    size: int = typer.Option(128, "--size", help="Rendered image side S in pixels."),
    seed: int = typer.Option(0, "--seed", help="Master seed (shapes, cameras, materials, GT samples)."),
    categories: list[str] = typer.Option(
        None, "--categories", help="Categories to render (repeat or comma-separate); default all 13."
    ),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes."),
    gt_points: int = typer.Option(16384, "--gt-points", help="GT surface samples per object (>= 16384)."),
    preview: bool = typer.Option(False, "--preview", help="Also write DIR/preview.png (RGB + depth per category)."),
    overrides: list[str] = typer.Option(
        None, "--set", help="Config field KEY=VALUE, e.g. camera.fov_range_deg=[30,40] or render.texture_probability=1 (repeatable; docs/data.md)."
    ),
) -> None:
    """Render RGB, depth, mask, cameras and GT surface samples for procedural shapes."""
    import dataclasses

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.table import Table

    from pc_from_image.data.config import SynthConfig, with_overrides
    from pc_from_image.data.synth import default_categories, synthesize
    from pc_from_image.overrides import parse_assignments

    names = [c.strip() for item in (categories or []) for c in item.split(",") if c.strip()]
    try:
        base = SynthConfig()
        cfg = SynthConfig(
            seed=seed,
            size=size,
            objects_per_category=objects_per_category,
            categories=tuple(names),
            gt_points=gt_points,
            camera=dataclasses.replace(base.camera, views=views),
        )
        if overrides:
            cfg = with_overrides(cfg, parse_assignments(overrides, "--set"))
        known = default_categories()
    except ValueError as exc:
        raise fail(str(exc)) from None
    unknown = [c for c in names if c not in known]
    if unknown:
        raise fail(f"--categories: unknown {', '.join(unknown)}; choose from {', '.join(known)}")
    if workers < 1:
        raise fail(f"--workers: must be >= 1, got {workers}")

    console = Console(stderr=True)
    columns = (TextColumn("[bold]synth"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("objects", total=None, last="")

        def _progress(done: int, total: int, oid: str) -> None:
            bar.update(task, completed=done, total=total, last=oid)

        try:
            summary = synthesize(out, cfg, workers=workers, progress=_progress)
        except (ValueError, OSError) as exc:
            raise fail(str(exc)) from None

    table = Table(title=f"pcfi synth -> {out}", show_header=False)
    table.add_row("objects planned", str(summary.planned))
    table.add_row("written / skipped (already done)", f"{summary.written} / {summary.skipped}")
    table.add_row("views written", str(summary.views_written))
    table.add_row("time", f"{summary.seconds:.1f} s ({summary.views_per_second:.1f} views/s, {workers} workers)")
    if summary.views_written:
        table.add_row("size of new files", f"{summary.bytes_written / 1e6:.1f} MB ({summary.mb_per_1000_views:.1f} MB / 1000 views)")
    table.add_row("data set on disk", f"{summary.total_bytes / 1e6:.1f} MB")
    table.add_row("objects per split", ", ".join(f"{k} {v}" for k, v in summary.split_counts.items()))
    console.print(table)
    if preview:
        from pc_from_image.data.preview import write_preview

        try:
            console.print(f"preview: {write_preview(out)}")
        except ValueError as exc:
            raise fail(str(exc)) from None
    if summary.failed:
        for oid, err in summary.failed[:10]:
            console.print(f"[red]failed[/red] {oid}: {err}")
        raise fail(f"{len(summary.failed)} objects failed (listed above); re-run the same command to retry them", exit_code=1)
