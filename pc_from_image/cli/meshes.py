"""`pcfi meshes import --out DIR`: artist-made models from Debian packages -> a mesh library (docs/data.md)."""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail

app = typer.Typer(help="Mesh library of artist-made models (Debian packages) and data sets mixed from renders.", no_args_is_help=True)


@app.command("import")
def import_(
    out: Path = typer.Option(..., "--out", help="Library folder (created; re-running resumes). Packages are cached in DIR/cache.", show_default=False),
    sources: str = typer.Option("sweethome3d,torcs,flightgear", "--sources", help="Comma-separated sources: sweethome3d, torcs, flightgear."),
    limit: int = typer.Option(None, "--limit", help="At most N models per source (default all).", show_default=False),
    from_: list[Path] = typer.Option(
        None, "--from", help="Downloaded .deb files or unpacked trees (dpkg -x) to use instead of apt-get (repeatable).", show_default=False
    ),
    max_texture: int = typer.Option(512, "--max-texture", help="Longer texture side kept in the library (pixels)."),
) -> None:
    """Fetch (or take --from), convert and normalise the models; write DIR/meshes/*.glb and DIR/manifest.json."""
    from rich.console import Console
    from rich.table import Table

    from pc_from_image.data.meshlib.library import ImportConfig, import_library
    from pc_from_image.data.meshlib.packages import PackageUnavailable

    names = tuple(s.strip() for s in sources.split(",") if s.strip())
    try:
        cfg = ImportConfig(sources=names, limit=limit, max_texture_size=max_texture)
    except ValueError as exc:
        raise fail(f"--sources/--limit: {exc}") from None
    for path in from_ or []:
        if not path.exists():
            raise fail(f"--from {path}: no such file or folder; give the .deb files or the folders dpkg -x made")
    console = Console(stderr=True)

    def _progress(done: int, total: int, model_id: str) -> None:
        if done % 50 == 0 or done == total:
            console.print(f"[dim]{done}/{total}[/dim] {model_id}")

    try:
        summary = import_library(out, cfg, list(from_) if from_ else None, _progress, log=lambda line: console.print(line, markup=False, highlight=False))
    except PackageUnavailable as exc:
        raise fail(str(exc)) from None
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    table = Table(title=f"pcfi meshes import -> {out}")
    categories = sorted({c for per in summary.counts.values() for c in per})
    table.add_column("source")
    for c in categories:
        table.add_column(c, justify="right")
    table.add_column("all", justify="right")
    for source, per in summary.counts.items():
        table.add_row(source, *[str(per.get(c, 0)) for c in categories], str(sum(per.values())))
    console.print(table)
    console.print(
        f"models converted {summary.converted}, resumed {summary.resumed}, duplicates {summary.duplicates}, "
        f"skipped {len(summary.skipped)} (listed in manifest.json), {summary.seconds:.1f} s"
    )


@app.command("mix")
def mix(
    synth: list[Path] = typer.Option(..., "--synth", help="Procedural set (pcfi synth output); repeat to pool several.", show_default=False),
    real: list[Path] = typer.Option(
        ..., "--real", help="Real set (pcfi render --meshes output); repeat to pool several (e.g. renders with other --seed and the same --split-seed).",
        show_default=False,
    ),
    out: Path = typer.Option(..., "--out", help="Folder for the mixed manifest (objects are referenced, not copied).", show_default=False),
    real_share: float = typer.Option(0.5, "--real-share", help="Fraction of each category's objects (per split) taken from the real set."),
    seed: int = typer.Option(0, "--seed", help="Seed of the hash that orders the objects picked."),
) -> None:
    """Mix a procedural and a real rendered set per category into one data set that train / evaluate read like a synth folder."""
    from rich.console import Console
    from rich.table import Table

    from pc_from_image.data.meshlib.mix import MixConfig, mix_datasets

    try:
        manifest = mix_datasets(synth, real, out, MixConfig(real_share=real_share, seed=seed))
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    table = Table(title=f"pcfi meshes mix -> {out} (real share {real_share})")
    for col in ("category", "synth", "real", "train", "val", "test"):
        table.add_column(col, justify="left" if col == "category" else "right")
    for c in manifest["categories"]:
        src, spl = manifest["mix"]["per_category_source"][c], manifest["counts"]["per_category"][c]
        table.add_row(c, str(src["synth"]), str(src["real"]), str(spl["train"]), str(spl["val"]), str(spl["test"]))
    Console(stderr=True).print(table)


@app.command("sheet")
def sheet(
    data: Path = typer.Option(..., "--data", help="Rendered data set (pcfi render --meshes / synth / mix output).", show_default=False),
    out: Path = typer.Option(..., "--out", help="PNG to write.", show_default=False),
    columns: int = typer.Option(8, "--columns", help="Tiles per row."),
    rows: int = typer.Option(4, "--rows", help="Rows of tiles."),
    tile: int = typer.Option(128, "--tile", help="Tile side in pixels."),
    split: str = typer.Option("", "--split", help="Only objects of this split (default all)."),
    palette: bool = typer.Option(False, "--palette", help="256-colour PNG (about a third of the size; for docs)."),
) -> None:
    """Contact sheet: one view of columns x rows objects, round-robin over the categories."""
    from pc_from_image.data.preview import gallery, write_png

    try:
        image = gallery(data, columns=columns, rows=rows, tile=tile, view=-1, split=split or None)
        write_png(image, out, palette=palette)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    typer.echo(f"wrote {out} ({image.shape[1]}x{image.shape[0]})")
