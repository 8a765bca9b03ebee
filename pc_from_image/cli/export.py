"""`pcfi export SRC --out DST`: a release checkpoint (no optimizer state, fp16 weights).

Exit code 2 with one line naming the file and the reason for a bad SRC, a bad --dtype or a DST
that cannot be written (a full disk: nothing is left half-written, a DST there before is kept).
"""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail


def export(
    src: Path = typer.Argument(..., help="Checkpoint written by `pcfi train` / `pcfi finetune`."),
    out: Path = typer.Option(..., "--out", help="Release file to write (e.g. weights/pcfi-cpu-surface-synth13.pt)."),
    dtype: str = typer.Option("float16", "--dtype", help="float16 | bfloat16 | float32 storage of the weights."),
    settings: list[str] = typer.Option(
        [], "--set", metavar="KEY=VALUE",
        help="Change a stored model-config field that shapes no weight (repeatable), e.g. depth.flip_test=true; "
        "depth.width=W (larger) widens the trained depth network instead (docs/training.md).",
    ),
) -> None:
    """Strip training state from a checkpoint and store its weights compactly, for shipping."""
    from pc_from_image.io.errors import InputFileError, OutputFileError
    from pc_from_image.overrides import parse_assignments
    from pc_from_image.training.export import export_checkpoint

    try:
        info = export_checkpoint(src, out, dtype, parse_assignments(settings, "--set"))
    except (InputFileError, OutputFileError, ValueError) as exc:
        # OutputFileError: DST could not be written (a full disk); no DST or temporary file is left
        # and a DST there before is unchanged (training.checkpoint.save_checkpoint).
        raise fail(" ".join(str(exc).split())) from None
    except OSError as exc:
        raise fail(f"{exc.filename or out}: {exc.strerror or exc}") from None
    typer.echo(f"wrote {info['path']} ({info['bytes'] / 1e6:.1f} MB, {info['dtype']}, sha256 {info['sha256'][:16]}…)")
