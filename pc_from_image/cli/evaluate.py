"""`pcfi evaluate --weights W [--weights W2 ...] --data DIR|synth:DIR|pix3d:ROOT`: the paper's tables (docs/evaluation.md)."""

from __future__ import annotations

import enum
from pathlib import Path

import typer

from pc_from_image.cli.errors import fail
from pc_from_image.data.sources import data_forms
from pc_from_image.devices import DEVICES
from pc_from_image.evaluation.sources import eval_data_kinds


class Protocol(str, enum.Enum):
    """Normalisation of both clouds before measuring (docs/metrics.md)."""

    object = "object"
    pix3d = "pix3d"


Device = enum.Enum("Device", {name: name for name in DEVICES}, type=str)  # where the networks run: a choice of devices.DEVICES


def evaluate(
    weights: list[Path] = typer.Option(..., "--weights", help="Checkpoint from `pcfi train` (repeat for more rows).", show_default=False, metavar="FILE"),
    data: str = typer.Option(..., "--data", help="Rendered data set: DIR or synth:DIR (from `pcfi synth` / `pcfi render`); or pix3d:ROOT (Pix3D chairs).", show_default=False, metavar=data_forms(eval_data_kinds(), described=False)),
    split: str = typer.Option("test", "--split", help="train | val | test (Pix3D: train | test).", metavar="SPLIT"),
    protocol: Protocol = typer.Option(Protocol.object, "--protocol", help="'object' (GT bounding sphere -> unit sphere) or 'pix3d' (each cloud bbox-centred, longest side 1)."),
    limit: int = typer.Option(0, "--limit", help="Evaluate N evenly spaced views of the split (deterministic); 0 = all.", metavar="N"),
    out: Path = typer.Option(None, "--out", help="Write results.md, results.csv and results.json to this folder.", show_default=False, metavar="DIR"),
    batch_size: int = typer.Option(8, "--batch-size", help="Views per forward pass.", metavar="B"),
    device: Device = typer.Option(Device.auto, "--device", help="auto (cuda when present) | cpu | cuda."),
    seed: int = typer.Option(0, "--seed", help="Seed of torch and of the EMD resampling.", metavar="INT"),
    gt_points: int = typer.Option(0, "--gt-points", help="GT points per view for CD, F-score and IoU; 0 = all stored.", metavar="M"),
    tau: float = typer.Option(0.01, "--tau", help="F-score threshold in the protocol's unit (0.01 = 1 %).", metavar="TAU"),
    emd_points: int = typer.Option(1024, "--emd-points", help="Points per cloud for the exact EMD (seeded resampling).", metavar="P"),
    workers: int = typer.Option(0, "--workers", help="Threads for the per-view metrics; 0 = one per CPU core.", metavar="T"),
    depth_noise_psnr: float = typer.Option(None, "--depth-noise-psnr", help="Ablation: Gaussian noise at this PSNR (dB) on the predicted depth.", show_default=False, metavar="DB"),
    depth_source: str = typer.Option("predicted", "--depth-source", help="predicted (full pipeline) | gt (oracle: complete the GT partial cloud) | gt-center (predicted depth, GT centre) | gt-depth (GT depth, predicted centre).", metavar="predicted|gt|gt-center|gt-depth"),
    focal_scale: float = typer.Option(1.0, "--focal-scale", help="Ablation: give the pipeline fx, fy times this (1.2 = 20 % too long).", metavar="S"),
    as_json: bool = typer.Option(False, "--json", help="Print the report as JSON (without per-view records) instead of tables."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar (stderr)."),
) -> None:
    """Measure checkpoints on a data set split: CD, EMD, IoU, F-score, depth error per category."""
    from rich.console import Console

    from pc_from_image.io.errors import InputFileError

    try:
        from pc_from_image.evaluation.evaluate import evaluate as run

        result = run(
            [str(w) for w in weights],
            data,
            split=split,
            protocol=protocol.value,
            limit=limit,
            batch_size=batch_size,
            device=device.value,
            seed=seed,
            gt_points=gt_points,
            fscore_tau=tau,
            emd_points=emd_points,
            workers=workers,
            depth_noise_psnr=depth_noise_psnr,
            focal_scale=focal_scale,
            depth_source=depth_source,
            progress=progress,
            console=Console(stderr=True),
        )
    except (InputFileError, FileNotFoundError, ValueError) as exc:
        raise fail(" ".join(str(exc).split())) from None

    from pc_from_image.evaluation.outputs import print_report, to_json_text, write_outputs

    written = {}
    if out is not None:
        try:
            written = write_outputs(result, out)
        except OSError as exc:
            raise fail(f"{out}: cannot write the results ({exc.strerror or exc}); give a writable --out folder") from None
    if as_json:
        typer.echo(to_json_text(result, samples=False), nl=False)
    else:
        print_report(result)
    if written:
        Console(stderr=True).print("wrote " + ", ".join(str(p) for p in written.values()), markup=False, highlight=False)
