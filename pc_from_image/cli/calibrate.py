"""`pcfi calibrate WEIGHTS --data DIR --out DST`: fit the centre depth's calibration on held-out views.

Exit code 2 with one line naming the file and the reason for a bad checkpoint, a data folder that
is not a rendered set, a fit that cannot be made, or a DST that cannot be written (nothing is left
half-written).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def calibrate(
    weights: Path = typer.Argument(..., help="Depth-intermediation checkpoint or release file."),
    data: Path = typer.Option(..., "--data", help="Rendered data folder (pcfi synth / pcfi render) to fit on."),
    out: Path = typer.Option(..., "--out", help="Release file to write, the fit stored in its config."),
    split: str = typer.Option("val", "--split", help="Views to fit on; not the train split, whose objects the network has memorised."),
    items: int = typer.Option(520, "--items", help="Evenly spaced views of the split (0 = all)."),
    dtype: str = typer.Option("float16", "--dtype", help="float16 | bfloat16 | float32 storage of the weights."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    """Blend the centre head's depth with the training cameras' distance prior (depth.center_depth_fit)."""
    from pc_from_image.io.errors import InputFileError, OutputFileError
    from pc_from_image.training.calibration import calibrate as run

    if split not in ("train", "val", "test"):
        raise fail(f"--split: must be train, val or test, got {split!r}; pass --split val (views the network was not trained on)")
    if items != 0 and items < 3:
        raise fail(f"--items: the fit has 3 unknowns and needs at least 3 views, got {items}; pass e.g. --items 520")
    try:
        result = run(weights, data, out, split=split, items=items, dtype=dtype)
    except (InputFileError, OutputFileError, ValueError) as exc:
        raise fail(" ".join(str(exc).split())) from None
    except OSError as exc:
        raise fail(f"{exc.filename or data}: {exc.strerror or exc}") from None
    if as_json:
        typer.echo(json.dumps(result, indent=1))
        return
    a, b, c = result["fit"]
    typer.echo(f"fit on {result['views']} {split} views: log z_c = {a:.4f} log z_head + {b:.4f} log(2 fx / S) + {c:.4f}")
    typer.echo(
        f"mean |z_c / true - 1|: head alone {result['error_head']:.4f}, stored fit {result['error_stored']:.4f}, "
        f"new fit {result['error_fit']:.4f}"
    )
    info = result["file"]
    typer.echo(f"wrote {info['path']} ({info['bytes'] / 1e6:.1f} MB, {info['dtype']}, sha256 {info['sha256'][:16]}…)")
