"""`pcfi finetune --data folder:DIR|pix3d:ROOT|DIR --out RUN`: self-supervised adaptation (docs/finetune.md).

Thin: every option is one field of training.finetune.FinetuneConfig.
"""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail
from pc_from_image.data.sources import PHOTOS, RENDERED, data_forms, kinds_providing
from pc_from_image.inference.weights import SHIPPED_WEIGHTS

# The --data / --source forms: the data.sources kinds that provide what fine-tuning reads (training.finetune's
# FINETUNE_DATA and SOURCE_DATA; named again here because that module imports torch, tests/data/test_data_sources.py checks both agree).
_DATA_FORMS = data_forms(kinds_providing(PHOTOS), described=False)
_SOURCE_FORMS = data_forms(kinds_providing(RENDERED), described=False)


def _weights(items: list[str]) -> dict:
    """--weight partial_to_full=1,projection=0.5 (and/or repeated) -> {name: value}."""
    from pc_from_image.training.config import parse_assignments

    return parse_assignments([part for item in items for part in item.split(",") if part.strip()], "--weight")


def finetune(
    data: str = typer.Option(..., "--data", metavar=_DATA_FORMS, help="folder:DIR (photos + masks), pix3d:ROOT (its train photos + masks), or DIR / synth:DIR (a rendered data set).", show_default=False),
    mask: str = typer.Option("file", "--mask", metavar="file|auto", help="folder: each photo needs a mask file or alpha channel (file), or GrabCut guesses the missing ones as `pcfi reconstruct --mask auto` does (auto)."),
    weights: Path = typer.Option(None, "--weights", help=f"Joint-stage checkpoint to start from (default $PCFI_WEIGHTS, else the shipped {SHIPPED_WEIGHTS.as_posix()}; not needed with --resume).", show_default=False),
    out: Path = typer.Option(..., "--out", help="Run folder: last.pt, best.pt, log.jsonl, config.json.", show_default=False),
    steps: int = typer.Option(200, "--steps", help="Optimizer steps to reach (a resumed run continues up to it)."),
    batch_size: int = typer.Option(4, "--batch-size", help="Images per step per process."),
    lr: float = typer.Option(1e-5, "--lr", help="Adam learning rate."),
    lr_schedule: str = typer.Option("constant", "--lr-schedule", help="constant | cosine (to 0 at --steps)."),
    warmup_steps: int = typer.Option(0, "--warmup-steps", help="Linear learning-rate warm-up steps."),
    grad_clip: float = typer.Option(0.0, "--grad-clip", help="Clip the gradient norm to this; 0 = off."),
    seed: int = typer.Option(0, "--seed", help="Seed of the data order."),
    loss_weights: list[str] = typer.Option(None, "--weight", metavar="NAME=VALUE", help="Loss weights partial_to_full=V (L_d, default 0), projection=V (L_p, default 1), coverage=V (default 1); repeatable."),
    freeze_bn: bool = typer.Option(True, "--freeze-bn/--update-bn", help="Keep BatchNorm running statistics (default) or update them."),
    train: str = typer.Option("completion", "--train", help="What adapts: completion (default), decoder (depth decoder + head; the encoder and the centre stay), depth or all."),
    val_fraction: float = typer.Option(0.1, "--val-fraction", help="Held-out share of the images that picks best.pt; 0 = none."),
    eval_every: int = typer.Option(50, "--eval-every", help="Score the held-out images every this many steps (and at start and end)."),
    log_every: int = typer.Option(10, "--log-every", help="Training record in log.jsonl every this many steps."),
    checkpoint_every_s: float = typer.Option(300.0, "--checkpoint-every-s", help="Seconds between periodic last.pt writes."),
    max_minutes: float = typer.Option(0.0, "--max-minutes", help="Stop early after this many minutes of training (summed over resumes); 0 = off."),
    num_workers: int = typer.Option(0, "--num-workers", help="DataLoader worker processes."),
    device: str = typer.Option("auto", "--device", help="auto | cpu | cuda."),
    amp: bool = typer.Option(False, "--amp/--no-amp", help="Mixed precision (fp16 on cuda, bf16 on cpu)."),
    resume: bool = typer.Option(False, "--resume", help="Continue OUT/last.pt at its step."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
    focal_px: float = typer.Option(None, "--focal-px", help="folder: focal length in pixels of every (upright) photo.", show_default=False),
    focal_mm: float = typer.Option(None, "--focal-mm", help="folder: focal length in mm (needs --sensor-mm).", show_default=False),
    sensor_mm: float = typer.Option(None, "--sensor-mm", help="folder: sensor width in mm along the upright photo's width.", show_default=False),
    fov: float = typer.Option(None, "--fov", help="folder: horizontal field of view in degrees (when EXIF has no focal length).", show_default=False),
    pix3d_category: str = typer.Option("chair", "--pix3d-category", help="pix3d: category whose train records are used."),
    pix3d_train_count: int = typer.Option(3000, "--pix3d-train-count", help="pix3d: the first N records of the category are train."),
    source: str = typer.Option("", "--source", metavar=_SOURCE_FORMS, help="Labelled source-domain set (what W was trained on): its supervised loss is added every step; default off."),
    source_weight: float = typer.Option(1.0, "--source-weight", help="Multiplier of the source batch's supervised loss."),
    source_batch_size: int = typer.Option(0, "--source-batch-size", help="Source views per step; 0 = --batch-size."),
    target_weight: float = typer.Option(100.0, "--target-weight", help="Multiplier of the self-supervised loss (it is ~200x smaller than the source loss); 0 with --source = rehearsal alone (the control)."),
) -> None:
    """Fine-tune a trained model on unlabeled photos + masks, without 3D ground truth: by default
    the completion network with the silhouette terms L_p + coverage (the paper's L_d on request:
    --weight partial_to_full=1)."""
    from pc_from_image.training.finetune import FinetuneConfig

    if weights is None and not resume:
        from pc_from_image.inference.weights import NoWeightsError, require_default_weights

        try:
            weights = require_default_weights("--weights ")
        except NoWeightsError as exc:
            raise fail(str(exc)) from None

    try:
        cfg = FinetuneConfig(
            data=data,
            weights=str(weights) if weights else None,
            out=str(out),
            steps=steps,
            batch_size=batch_size,
            lr=lr,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            grad_clip=grad_clip,
            seed=seed,
            loss_weights=_weights(loss_weights or []),
            freeze_bn=freeze_bn,
            train=train,
            val_fraction=val_fraction,
            eval_every=eval_every,
            log_every=log_every,
            checkpoint_every_s=checkpoint_every_s,
            max_minutes=max_minutes,
            num_workers=num_workers,
            device=device,
            amp=amp,
            resume=resume,
            progress=progress,
            focal_px=focal_px,
            focal_mm=focal_mm,
            sensor_mm=sensor_mm,
            fov_deg=fov,
            mask=mask,
            pix3d_category=pix3d_category,
            pix3d_train_count=pix3d_train_count,
            source=source,
            source_weight=source_weight,
            source_batch_size=source_batch_size,
            target_weight=target_weight,
        ).validate()
    except ValueError as exc:
        raise fail(" ".join(str(exc).split())) from None

    from pc_from_image.cli.run_report import run_and_report
    from pc_from_image.training.finetune import finetune as run_finetune

    run_and_report(run_finetune, cfg, "finetune", lambda best: "held-out self-supervised loss")
