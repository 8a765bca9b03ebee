"""`pcfi view CLOUD --out view.png`: a PNG of a point cloud from three viewpoints, or a turntable.

Points are drawn in the file's own colours when it has them (PLY / OBJ / GLB vertex colours, NPZ
`colors`), else coloured by depth (io.preview)."""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def view(
    cloud: Path = typer.Argument(..., metavar="CLOUD", help="Point cloud (.ply, .obj, .npz, .glb).", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="PNG to write.", show_default=False),
    turntable: int = typer.Option(0, "--turntable", help="N > 0: N views orbiting the vertical axis instead of front/side/top."),
    size: int = typer.Option(256, "--size", help="Side of each panel in pixels."),
) -> None:
    """Render a point cloud to a PNG (the preview `pcfi reconstruct` writes)."""
    from pc_from_image.io.clouds import load_colored_cloud
    from pc_from_image.io.errors import InputFileError
    from pc_from_image.io.preview import save_preview

    if out.suffix.lower() != ".png":
        raise fail(f"{out}: --out must end in .png")
    if turntable < 0 or turntable > 72:
        raise fail(f"--turntable: must be 0 (three views) to 72, got {turntable}")
    if size < 32 or size > 2048:
        raise fail(f"--size: must be 32 to 2048 pixels, got {size}")
    try:
        points, colors = load_colored_cloud(cloud)
    except InputFileError as exc:
        raise fail(str(exc)) from None
    if not out.parent.is_dir():
        raise fail(f"{out.parent}: no such folder; create it or choose another --out")
    try:
        save_preview(out, points, colors, turntable=turntable, size=size)
    except OSError as exc:
        raise fail(f"{out}: cannot write ({exc.strerror or exc}); choose another --out") from None
    views = "three views" if turntable == 0 else f"{turntable} turntable views"
    typer.echo(f"wrote {out} ({len(points)} points, {views}, {'own colours' if colors is not None else 'coloured by depth'})")
