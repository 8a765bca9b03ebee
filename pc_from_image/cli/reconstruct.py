"""`pcfi reconstruct INPUT... --out DIR`: photos (+ masks) -> point clouds, depth, previews, sidecars.

Exit codes: 0 every photo succeeded (or was skipped as already done), 1 some photos failed (each
reported on one line), 2 usage errors: bad options, unusable weights, an --out that cannot be
written. See docs/reconstruct.md.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from pc_from_image.cli.errors import fail
from pc_from_image.inference.weights import SHIPPED_WEIGHTS, WEIGHTS_ENV, default_weights  # noqa: F401 - light: os, pathlib
from pc_from_image.io.cloud_formats import output_formats  # light: the registry, no numpy

INTERRUPTED_EXIT = 130  # the shell's code for a run ended by Ctrl-C (128 + SIGINT)


def _check_out(out: Path) -> None:
    """Create --out and prove it writable, or fail with exit code 2 (before the model is loaded)."""
    import tempfile

    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".pcfi-write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise fail(f"{out}: cannot write the output folder ({exc.strerror or exc}); choose another --out") from None


def reconstruct(
    inputs: list[Path] = typer.Argument(..., metavar="INPUT", help="Photos and/or folders of photos (searched recursively).", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder (created).", show_default=False),
    mask: str = typer.Option(None, "--mask", help="Mask FILE for a single photo, or 'auto' (alpha channel, else GrabCut).", show_default=False),
    masks: Path = typer.Option(None, "--masks", help="Folder of masks: <name>.png or <name>_mask.png per photo.", show_default=False),
    focal_px: float = typer.Option(None, "--focal-px", help="Focal length in pixels of the (upright) photo.", show_default=False),
    focal_mm: float = typer.Option(None, "--focal-mm", help="Focal length in mm (needs --sensor-mm).", show_default=False),
    sensor_mm: float = typer.Option(None, "--sensor-mm", help="Sensor width in mm along the upright photo's width.", show_default=False),
    fov: float = typer.Option(None, "--fov", help="Horizontal field of view in degrees (when EXIF has no focal length).", show_default=False),
    formats: str = typer.Option("ply", "--format", help=f"Cloud formats, comma-separated: {', '.join(output_formats())}."),
    frame: str = typer.Option("object", "--frame", help="'object' (view object frame) or 'camera' (the photo's camera frame, object-radius units)."),
    points: int = typer.Option(None, "--points", help="Resample the completed cloud to N points (N <= the model's).", show_default=False),
    sampling: str = typer.Option("fps", "--sampling", help="How --points picks points: 'fps' (farthest point) or 'random'."),
    seed: int = typer.Option(None, "--seed", help="Seed for --sampling random (default 0) or a random fps start.", show_default=False),
    batch_size: int = typer.Option(16, "--batch-size", help="Photos per forward pass."),
    skip_existing: bool = typer.Option(False, "--skip-existing", help="Skip photos whose outputs (sidecar included) already exist."),
    save_mask: bool = typer.Option(False, "--save-mask", help="Also write X.mask.png: the mask used (file, alpha or auto), at the photo's size."),
    fsync: bool = typer.Option(False, "--fsync", help="Flush each output to disk before its rename (survives a power loss; slower)."),
    weights: Path = typer.Option(None, "--weights", help=f"Checkpoint (default ${WEIGHTS_ENV}, else {SHIPPED_WEIGHTS}).", show_default=False),
    device: str = typer.Option("auto", "--device", help="cpu, cuda or auto."),
) -> None:
    """Reconstruct the full 3D point cloud of the masked object in each photo."""
    import time

    started = time.perf_counter()
    from pc_from_image.devices import DEVICES
    from pc_from_image.inference.outputs import OutputOptions
    from pc_from_image.preprocess.prepare import AUTO, FocalOptions

    fmt_list = tuple(f.strip().lower() for f in formats.split(",") if f.strip())
    try:
        focal = FocalOptions(focal_px, focal_mm, sensor_mm, fov).validate()
        options = OutputOptions(formats=fmt_list, frame=frame, points=points, sampling=sampling, seed=seed, fsync=fsync, save_mask=save_mask)
    except ValueError as exc:
        raise fail(f"{' '.join(str(exc).split())}; see pcfi reconstruct --help") from None
    if batch_size < 1:
        raise fail(f"--batch-size: must be >= 1, got {batch_size}")
    if device not in DEVICES:
        raise fail(f"--device: must be cpu, cuda or auto, got {device!r}")
    mask_arg: Path | str | None = None
    if mask is not None:
        mask_arg = AUTO if mask == AUTO else Path(mask)
        if mask_arg != AUTO and not Path(mask).is_file():
            raise fail(f"{mask}: no such mask file; check --mask (or use --mask auto)")
    if masks is not None and not masks.is_dir():
        raise fail(f"{masks}: no such folder; check --masks")
    if weights is None:
        weights = default_weights()
        if weights is None:
            raise fail(
                f"no weights: {SHIPPED_WEIGHTS} is not here and ${WEIGHTS_ENV} is not set; pass --weights FILE "
                f"(a checkpoint of `pcfi train`, e.g. runs/joint/best.pt) or set {WEIGHTS_ENV}"
            )

    from pc_from_image.inference.inputs import collect_jobs

    try:
        jobs = collect_jobs(list(inputs), mask_arg, masks, out)
    except ValueError as exc:
        raise fail(str(exc)) from None
    _check_out(out)

    from pc_from_image.inference.reconstructor import Reconstructor
    from pc_from_image.io.errors import InputFileError

    try:
        rec = Reconstructor(weights, device=device, batch_size=batch_size)
    except InputFileError as exc:
        raise fail(str(exc)) from None
    except ValueError as exc:
        raise fail(" ".join(str(exc).split())) from None
    if points is not None and points > rec.num_points:
        raise fail(f"--points {points} exceeds the {rec.num_points} points the model {weights} predicts; choose N <= {rec.num_points}")

    _run(jobs, rec, out, focal, options, skip_existing, started)


def _run(jobs, rec, out: Path, focal, options, skip_existing: bool, started: float) -> None:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.table import Table

    from pc_from_image.inference.batch import Interrupted, run_jobs, summarise

    console = Console(stderr=True)
    columns = (TextColumn("[bold]reconstruct"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn())
    done = []
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("photos", total=len(jobs))

        def _report(outcome) -> None:
            done.append(outcome)
            if outcome.status == "failed":
                bar.console.print(f"error: {outcome.message}", markup=False, highlight=False, soft_wrap=True)
            bar.advance(task)

        try:
            outcomes = run_jobs(jobs, rec, out, focal, options, skip_existing, on_outcome=_report)
        except Interrupted as stop:
            outcomes = None
            interrupted = stop
    for line in note_lines(done):
        console.print(line, markup=False, highlight=False, soft_wrap=True)
    if outcomes is None:
        console.print(
            f"interrupted: {interrupted.written} written, {interrupted.left} left; rerun with --skip-existing",
            markup=False, highlight=False, soft_wrap=True,
        )
        raise typer.Exit(code=INTERRUPTED_EXIT)
    summary = summarise(outcomes, started)
    table = Table(title=f"pcfi reconstruct -> {out}", show_header=False)
    table.add_row("ok / failed / skipped", f"{summary.ok} / {summary.failed} / {summary.skipped}")
    table.add_row("time", f"{summary.seconds:.1f} s ({summary.images_per_second:.2f} images/s)")
    table.add_row("weights", rec.describe())
    console.print(table)
    if summary.failed:
        raise typer.Exit(code=1)


NOTE_SUMMARY = {
    "border": "the object touches the image border (it may be cut off; the crop is padded with black)",
    "small": "the object is under half the network's input size across (the crop is enlarged)",
}
MAX_NAMED = 5  # photos named in a summary line; the rest are counted


def note_lines(outcomes) -> list[str]:
    """One `warning:` line per kind of note over all photos of a run (each photo's own text is in its sidecar)."""
    by_kind: dict[str, list[str]] = {}
    for outcome in outcomes:
        for note in outcome.notes:
            by_kind.setdefault(note.kind, []).append(str(outcome.job.image))
    total = len(outcomes)
    lines = []
    for kind, names in by_kind.items():
        shown = ", ".join(names[:MAX_NAMED]) + (f" and {len(names) - MAX_NAMED} more" if len(names) > MAX_NAMED else "")
        what = NOTE_SUMMARY.get(kind, kind)
        lines.append(f"warning: {len(names)} of {total} photos: {what}: {shown} (details in their .json)")
    return lines
