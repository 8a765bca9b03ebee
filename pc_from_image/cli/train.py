"""`pcfi train --stage S --data DIR --out RUN`: one training stage (docs/training.md).

Thin: every option is one field of training.config.TrainConfig. Under torchrun
(`torchrun --nproc_per_node=N -m pc_from_image train ...` or `torchrun $(which pcfi) train ...`)
each process runs this command and training.loop joins the job.
"""

from __future__ import annotations

from pathlib import Path

import typer

from pc_from_image.cli.errors import fail
from pc_from_image.config import PRESETS
from pc_from_image.data.sources import data_forms, kinds_providing
from pc_from_image.training.config import TRAIN_DATA
from pc_from_image.training.stage_table import TRAIN_STAGES


def train(
    stage: str = typer.Option("joint", "--stage", help=" | ".join(TRAIN_STAGES) + "."),
    data: str = typer.Option(..., "--data", metavar=data_forms(kinds_providing(TRAIN_DATA), described=False), help="Rendered data set folder (from `pcfi synth` / `pcfi render`).", show_default=False),
    out: Path = typer.Option(..., "--out", help="Run folder: last.pt, best.pt, log.jsonl, config.json.", show_default=False),
    preset: str = typer.Option("cpu", "--preset", help="Model preset: " + ", ".join(sorted(PRESETS)) + "."),
    overrides: list[str] = typer.Option(None, "--set", help="Model-config override KEY=VALUE, e.g. depth.width=0.25 (repeatable)."),
    categories: list[str] = typer.Option(None, "--categories", help="Categories to train on (repeat or comma-separate); default all."),
    steps: int = typer.Option(1000, "--steps", help="Optimizer steps to reach (a resumed run continues up to it)."),
    batch_size: int = typer.Option(8, "--batch-size", help="Samples per step per process."),
    lr: float = typer.Option(1e-4, "--lr", help="Adam learning rate."),
    lr_schedule: str = typer.Option("constant", "--lr-schedule", help="constant | cosine (to 0 at --steps)."),
    warmup_steps: int = typer.Option(0, "--warmup-steps", help="Linear learning-rate warm-up steps."),
    grad_clip: float = typer.Option(0.0, "--grad-clip", help="Clip the gradient norm to this; 0 = off."),
    seed: int = typer.Option(0, "--seed", help="Seed of initialisation and data order."),
    gt_points: int = typer.Option(2048, "--gt-points", help="Ground-truth points per sample."),
    eval_every: int = typer.Option(500, "--eval-every", help="Validate every this many steps (and at the end); 0 = end only."),
    val_items: int = typer.Option(0, "--val-items", help="Validate on this many val views (evenly spaced); 0 = all."),
    log_every: int = typer.Option(20, "--log-every", help="Training record in log.jsonl every this many steps."),
    checkpoint_every_s: float = typer.Option(300.0, "--checkpoint-every-s", help="Seconds between periodic last.pt writes."),
    max_minutes: float = typer.Option(0.0, "--max-minutes", help="Stop early after this many minutes of training (summed over resumes); 0 = off."),
    weights: list[str] = typer.Option(None, "--weight", help="Loss weight NAME=VALUE over the stage's defaults, e.g. projection=0.1 (repeatable)."),
    num_workers: int = typer.Option(0, "--num-workers", help="DataLoader worker processes."),
    preload: str = typer.Option("memory", "--preload", help="memory | memmap | lazy."),
    mirror: bool = typer.Option(False, "--mirror/--no-mirror", help="Also train on every view mirrored left-right (geometry mirrored exactly)."),
    color_jitter: float = typer.Option(0.0, "--color-jitter", help="Random brightness / contrast / saturation / gamma / noise of every train image at this strength (0 = off, 1 = standard, at most 2)."),
    completion_cache: str = typer.Option("", "--completion-cache", help="Stage completion: folder of cached GT-partial encodings and grid targets, built on first use."),
    cache_views: int = typer.Option(0, "--cache-views", help="Views per train object in the completion cache (0 = all)."),
    cache_depth_from: str = typer.Option("", "--cache-depth-from", help="Checkpoint whose frozen depth network makes the cached partial clouds (default: ground-truth depth)."),
    device: str = typer.Option("auto", "--device", help="auto | cpu | cuda."),
    amp: bool = typer.Option(False, "--amp/--no-amp", help="Mixed precision (fp16 on cuda, bf16 on cpu)."),
    init_from: list[Path] = typer.Option(None, "--init-from", help="Checkpoint of an earlier stage to start from; repeat to combine stages trained apart (e.g. depth and completion)."),
    resume: bool = typer.Option(False, "--resume", help="Continue OUT/last.pt at its step."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress bar."),
) -> None:
    """Train one stage: depth / completion pretraining, joint end-to-end, or a baseline."""
    from pc_from_image.training.config import TrainConfig, parse_assignments

    try:
        cfg = TrainConfig(
            stage=stage,
            data=data,
            out=str(out),
            preset=preset,
            overrides=parse_assignments(overrides or [], "--set"),
            categories=tuple(c.strip() for item in (categories or []) for c in item.split(",") if c.strip()),
            steps=steps,
            batch_size=batch_size,
            lr=lr,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            grad_clip=grad_clip,
            seed=seed,
            gt_points=gt_points,
            eval_every=eval_every,
            val_items=val_items,
            log_every=log_every,
            checkpoint_every_s=checkpoint_every_s,
            max_minutes=max_minutes,
            loss_weights=parse_assignments(weights or [], "--weight"),
            num_workers=num_workers,
            preload=preload,
            mirror=mirror,
            color_jitter=color_jitter,
            completion_cache=completion_cache,
            cache_views=cache_views,
            cache_depth_from=cache_depth_from,
            device=device,
            amp=amp,
            init_from=(str(init_from[0]) if len(init_from) == 1 else [str(p) for p in init_from]) if init_from else None,
            resume=resume,
            progress=progress,
        ).validate()
    except ValueError as exc:
        raise fail(str(exc)) from None

    from pc_from_image.cli.run_report import run_and_report
    from pc_from_image.training.loop import train as run_training

    run_and_report(run_training, cfg, cfg.stage, lambda best: f"val {best['name']}")
