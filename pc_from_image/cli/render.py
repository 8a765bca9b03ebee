"""`pcfi render --shapenet ROOT | --meshes LIBRARY --out DIR`: render ShapeNetCore or mesh-library models into the `pcfi synth` format."""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def render(
    shapenet: Path = typer.Option(None, "--shapenet", help="ShapeNetCore v1 or v2 root (<synset>/<model_id>/...).", show_default=False),
    meshes: Path = typer.Option(
        None, "--meshes", help="Mesh library made by `pcfi meshes import` (rendered with its own textures; split by model-id hash).",
        show_default=False,
    ),
    out: Path = typer.Option(..., "--out", help="Output folder (created; re-running resumes).", show_default=False),
    split: str = typer.Option("r2n2", "--split", help="Split rule: r2n2 (sorted ids per synset, first 80 % train)."),
    version: str = typer.Option("auto", "--version", help="ShapeNetCore layout: auto, v1 (model.obj) or v2 (models/model_normalized.obj)."),
    views: int = typer.Option(12, "--views", help="Views rendered per model."),
    size: int = typer.Option(128, "--size", help="Rendered image side S in pixels."),
    seed: int = typer.Option(0, "--seed", help="Master seed (cameras, materials, lights, GT samples)."),
    split_seed: int = typer.Option(
        None, "--split-seed", help="Seed of the model-id split hash (default: --seed); give the first render's seed to re-render "
        "the same models with new views and keep each model in its split.", show_default=False,
    ),
    categories: list[str] = typer.Option(
        None, "--categories", help="Categories to render (repeat or comma-separate); default all 13 present."
    ),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes."),
    gt_points: int = typer.Option(16384, "--gt-points", help="GT surface samples per model (>= 16384)."),
    part_split: str = typer.Option("material", "--part-split", help="Part ids from OBJ material groups, object, group or none."),
) -> None:
    """Render RGB, depth, mask, cameras and GT samples of ShapeNet or mesh-library models (readable by SynthDataset)."""
    import dataclasses

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.table import Table

    from pc_from_image.data.adapters.shapenet import CATEGORY_NAMES
    from pc_from_image.data.adapters.shapenet_render import ShapeNetConfig, render_shapenet
    from pc_from_image.data.config import SynthConfig

    if (shapenet is None) == (meshes is None):
        raise fail("give exactly one of --shapenet ROOT and --meshes LIBRARY")
    if meshes is not None:
        from pc_from_image.data.meshlib.render_library import RENDER_CATEGORIES

        allowed = RENDER_CATEGORIES
        if not (meshes / "manifest.json").is_file():
            raise fail(f"--meshes {meshes}: no manifest.json; make the library with `pcfi meshes import --out {meshes}`")
    else:
        allowed = CATEGORY_NAMES
    names = [c.strip() for item in (categories or []) for c in item.split(",") if c.strip()]
    unknown = [c for c in names if c not in allowed]
    if unknown:
        raise fail(f"--categories: unknown {', '.join(unknown)}; choose from {', '.join(allowed)}")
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
            split=dataclasses.replace(base.split, seed=split_seed),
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
            if meshes is not None:
                summary = _render_meshes(meshes, out, cfg, workers, _progress)
            else:
                summary = render_shapenet(shapenet, out, cfg, sn, workers=workers, progress=_progress)
        except (ValueError, OSError) as exc:
            raise fail(str(exc)) from None

    if meshes is not None:
        title = f"pcfi render --meshes {meshes} -> {out}"
    else:
        title = f"pcfi render {summary.root} ({summary.version}) -> {out}"
    table = Table(title=title, show_header=False)
    table.add_row("models" if meshes is not None else "models with an OBJ", str(summary.planned))
    table.add_row("written / skipped (already done)", f"{summary.written} / {summary.skipped}")
    if getattr(summary, "missing", None):
        table.add_row("model folders without the OBJ", f"{len(summary.missing)} (listed in manifest.json source.missing)")
    table.add_row("views written", str(summary.views_written))
    table.add_row("time", f"{summary.seconds:.1f} s ({summary.views_per_second:.1f} views/s, {workers} workers)")
    table.add_row("data set on disk", f"{summary.total_bytes / 1e6:.1f} MB")
    rule = "model-id hash" if meshes is not None else "R2N2"
    table.add_row(f"objects per split ({rule})", ", ".join(f"{k} {v}" for k, v in summary.split_counts.items()))
    if meshes is not None:
        table.add_row("objects per category", ", ".join(f"{k} {v}" for k, v in summary.category_counts.items()))
    console.print(table)
    if summary.failed:
        for oid, err in summary.failed[:10]:
            console.print(f"[red]failed[/red] {oid}: {err}")
        raise fail(f"{len(summary.failed)} models failed (listed above); re-run the same command to retry them", exit_code=1)


def _render_meshes(library: Path, out: Path, cfg, workers: int, progress):
    from pc_from_image.data.meshlib.render_library import render_library

    return render_library(library, out, cfg, workers=workers, progress=progress)
