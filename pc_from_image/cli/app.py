"""The `pcfi` command line. Thin: parse, call the library, report.

Nothing here imports torch at module level: `pcfi --help` and `pcfi --version` stay fast.
Each command lives in its own module under `pc_from_image.cli` and imports the heavy
library code inside its function body.
"""

from __future__ import annotations

import typer

from pc_from_image import __version__
from pc_from_image.cli import calibrate as calibrate_cmd
from pc_from_image.cli import compare as compare_cmd
from pc_from_image.cli import evaluate as evaluate_cmd
from pc_from_image.cli import export as export_cmd
from pc_from_image.cli import finetune as finetune_cmd
from pc_from_image.cli import meshes as meshes_cmd
from pc_from_image.cli import reconstruct as reconstruct_cmd
from pc_from_image.cli import render as render_cmd
from pc_from_image.cli import synth as synth_cmd
from pc_from_image.cli import train as train_cmd
from pc_from_image.cli import view as view_cmd

app = typer.Typer(
    name="pcfi",
    help="Single-image 3D point clouds by depth intermediation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Click's plain help layout: flags without a "<bool>" placeholder, long option names kept whole
    # (the rich panels cut them at 80 columns), help wrapped to the terminal up to 120 columns.
    rich_markup_mode=None,
    context_settings={"max_content_width": 120},
)


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"pcfi {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Single-image 3D point clouds by depth intermediation."""


app.command("compare")(compare_cmd.compare)
app.command("synth")(synth_cmd.synth)
app.command("render")(render_cmd.render)
app.command("train")(train_cmd.train)
app.command("finetune")(finetune_cmd.finetune)
app.command("reconstruct")(reconstruct_cmd.reconstruct)
app.command("view")(view_cmd.view)
app.command("evaluate")(evaluate_cmd.evaluate)
app.command("export")(export_cmd.export)
app.command("calibrate")(calibrate_cmd.calibrate)
app.add_typer(meshes_cmd.app, name="meshes")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
