"""Training throughput per stage (samples/s), parameter counts and checkpoint sizes per preset.

    .venv/bin/python bench/train.py            # cpu preset, batch 8, 2 threads, 10 timed steps per stage
    .venv/bin/python bench/train.py --quick    # 3 timed steps per stage (smoke)
    .venv/bin/python bench/train.py --json runs/bench_train.json

Each stage runs the real training step of pc_from_image.training.loop (data loading, forward,
the stage's losses, backward, Adam) on a small procedural data set rendered at the preset's input
size into a temporary folder. Target: >= 8 samples/s in the joint stage of the cpu preset on 2 cores.
Prints a JSON report, then markdown tables. `python -m bench --only train,sizes` runs the same
steps (data_rows, stage_rows, size_rows) into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: the repo root, not bench/, goes first on sys.path
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import torch

from bench.machine import machine
from pc_from_image.training.stage_table import TRAIN_STAGES

STAGES = TRAIN_STAGES  # every `pcfi train` stage (training/stage_table.py)
JOINT_TARGET = 8.0


def machine_with_gpu(threads: int) -> dict:
    return {**machine(threads), "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None}


def make_data(root: Path, size: int, objects: int, views: int, workers: int = 1) -> Path:
    """Render `objects` per category of 4 categories x `views` at `size` px into root (all train)."""
    from pc_from_image.data.config import SplitConfig, SynthConfig
    from pc_from_image.data.synth import synthesize

    base = SynthConfig()
    cfg = SynthConfig(
        size=size,
        objects_per_category=objects,
        categories=("chair", "car", "airplane", "table"),
        camera=dataclasses.replace(base.camera, views=views),
        split=SplitConfig(train=1.0, val=0.0, rule="sorted"),
    )
    synthesize(root, cfg, workers=workers)
    return root


def time_stage(stage: str, data: Path, out: Path, preset: str, batch: int, warmup: int, steps: int, device: str, amp: bool,
               budget_s: float | None = None, **train_fields) -> dict:
    """Time `steps` real training steps after `warmup` ones; budget_s stops the timed steps early
    once that many seconds are spent on them (never before 2 timed steps). train_fields: more
    TrainConfig fields (e.g. completion_cache); building a completion cache is not timed."""
    from pc_from_image.training.batches import epoch_batches, to_device
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.distributed import setup_distributed
    from pc_from_image.training.loop import Trainer

    cfg = TrainConfig(stage=stage, data=str(data), out=str(out), preset=preset, batch_size=batch, steps=10**6, device=device, amp=amp, progress=False,
                      **train_fields).validate()
    cuda = device != "cpu" and torch.cuda.is_available()
    if cuda:
        torch.cuda.reset_peak_memory_stats()
    run = Trainer(cfg, setup_distributed(device))
    run.build()
    run.load_data()
    fetch, step, cpu = [], [], []
    epoch = 0
    timed_since = None

    def _more() -> bool:
        if len(step) >= warmup + steps:
            return False
        if budget_s is None or timed_since is None or len(step) < warmup + 2:
            return True
        return time.perf_counter() - timed_since < budget_s

    while _more():
        batches = epoch_batches(run.sampler, epoch, batch)
        if not batches:
            raise ValueError(f"{data}: no full batch of {batch} samples in an epoch; render more views or lower the batch")
        loader = iter(run.loader(run.train_set, batches, epoch))
        while _more():
            if len(step) == warmup and timed_since is None:
                timed_since = time.perf_counter()
            t0 = time.perf_counter()
            c0 = time.process_time()
            try:
                b = to_device(next(loader), run.device)
            except StopIteration:
                break
            t1 = time.perf_counter()
            run.train_step(b)
            if run.device.type == "cuda":
                torch.cuda.synchronize()
            t2 = time.perf_counter()
            cpu.append(time.process_time() - c0)
            fetch.append(t1 - t0)
            step.append(t2 - t1)
        epoch += 1
    f, s = fetch[warmup:], step[warmup:]
    total = sum(f) + sum(s)
    c = cpu[warmup:]
    threads = torch.get_num_threads()
    return {
        "samples_per_s": batch * len(s) / total,
        "ms_per_step_median": 1000 * statistics.median(a + b for a, b in zip(f, s)),
        "data_ms_per_step_median": 1000 * statistics.median(f),
        "compute_ms_per_step_median": 1000 * statistics.median(s),
        "cpu_s_per_sample": sum(c) / (batch * len(c)),
        # CPU seconds spread over the torch threads: what an unshared machine would at best reach.
        "samples_per_s_if_unshared": batch * len(c) * threads / sum(c),
        "timed_steps": len(s),
        "trained_parameters": sum(p.numel() for p in run.params),
        "peak_gpu_mb": torch.cuda.max_memory_allocated() / 2**20 if cuda else None,
    }


def preset_sizes(preset: str, tmp: Path) -> dict:
    """Parameter counts per sub-network and checkpoint sizes (weights only / with Adam state)."""
    from pc_from_image.training.checkpoint import build_model, save_checkpoint
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.stages import model_config_for, model_kind

    out = {}
    for stage in ("joint", "pcn", "psgn"):
        cfg = TrainConfig(stage=stage, data="d", out="o", preset=preset)
        model_cfg = model_config_for(cfg)
        kind = model_kind(stage)
        torch.manual_seed(0)
        model = build_model(kind, model_cfg)
        counts = {"total": sum(p.numel() for p in model.parameters())}
        for name, child in model.named_children():
            counts[name] = sum(p.numel() for p in child.parameters())
        opt = torch.optim.Adam(model.parameters(), lr=1e-4)
        payload = {"model_kind": kind, "stage": stage, "config": {"model": model_cfg.to_dict(), "train": cfg.to_dict()},
                   "preprocessing": model_cfg.preprocessing(), "model": model.state_dict(), "step": 0}
        weights = save_checkpoint(tmp / f"{preset}-{stage}-w.pt", payload).stat().st_size
        for p in model.parameters():
            p.grad = torch.zeros_like(p)
        opt.step()  # creates exp_avg / exp_avg_sq (a zero gradient moves nothing)
        full = save_checkpoint(tmp / f"{preset}-{stage}-full.pt", {**payload, "optimizer": opt.state_dict()}).stat().st_size
        name = {"joint": "pipeline (grid)", "pcn": "pipeline (pcn)", "psgn": "psgn"}[stage]
        out[name] = {"parameters": counts, "checkpoint_mb_weights": weights / 1e6, "checkpoint_mb_with_adam": full / 1e6}
        del model, opt
    return out


HARNESS_PRESET = "cpu"


def harness_data(ctx) -> Path:
    """The rendered set the harness's training units share (ctx.scratch/train_data)."""
    return ctx.scratch / "train_data"


def data_rows(ctx) -> list[dict]:
    """Harness unit: render the tiny training set once for the stage units (cpu preset size)."""
    from bench.rows import make_row
    from pc_from_image.config import get_preset

    ctx.torch()
    size = get_preset(HARNESS_PRESET).depth.input_size
    objects, views = (1, 2) if ctx.quick else (3, 4)
    t = time.perf_counter()
    make_data(harness_data(ctx), size, objects=objects, views=views)
    seconds = time.perf_counter() - t
    n = 4 * objects * views
    return [make_row("train.data_s", f"render the training set ({n} views at {size} px, 1 worker)", seconds, "s", ctx.threads,
                     notes="setup of the stage rows below, not a target")]


def stage_rows(ctx, stage: str, cached: bool = False) -> list[dict]:
    """Harness unit: samples/s of one training stage (time_stage) on the set data_rows rendered;
    cached: the completion stage on its completion cache (built before the timed steps)."""
    from bench.measure import self_peak_rss_mb
    from bench.rows import make_row

    ctx.torch()
    data = harness_data(ctx)
    if not data.is_dir():
        raise FileNotFoundError(f"{data}: no training set; run the train:data unit first")
    batch, warmup, steps = (2, 0, 2) if ctx.quick else (8, 2, 10)
    name = f"{stage}_cached" if cached else stage
    extra = {"completion_cache": str(ctx.scratch / "completion-cache")} if cached else {}
    r = time_stage(stage, data, ctx.scratch / f"run-{name}", HARNESS_PRESET, batch, warmup, steps, "cpu", False, **extra)
    notes = (f"{HARNESS_PRESET} preset, batch {batch}; ms/step {r['ms_per_step_median']:.0f} (data {r['data_ms_per_step_median']:.0f}, "
             f"compute {r['compute_ms_per_step_median']:.0f}); {r['cpu_s_per_sample']:.3f} CPU s/sample; "
             f"{r['trained_parameters'] / 1e6:.2f} M trained params")
    label = f"{stage} stage, from the completion cache" if cached else f"{stage} stage"
    return [make_row(f"train.{name}.samples_per_s", label, r["samples_per_s"], "samples/s", ctx.threads,
                     repeats=r["timed_steps"], notes=notes, extra=r, peak_rss_mb=self_peak_rss_mb(),
                     peak_scope="peak RSS of the bench process (model, Adam state, data loading)")]


def size_rows(ctx) -> list[dict]:
    """Harness unit: parameters and checkpoint sizes per preset (quick: the cpu preset only)."""
    from bench.rows import make_row

    ctx.torch()
    out = []
    for preset in ("cpu",) if ctx.quick else ("cpu", "paper"):
        tmp = ctx.scratch / f"sizes-{preset}"
        tmp.mkdir(parents=True, exist_ok=True)
        for net, r in preset_sizes(preset, tmp).items():
            key = {"pipeline (grid)": "pipeline", "pipeline (pcn)": "pcn", "psgn": "psgn"}[net]
            parts = ", ".join(f"{k} {v / 1e6:.2f} M" for k, v in r["parameters"].items() if k != "total")
            out.append(make_row(f"sizes.{preset}.{key}.params_m", f"{preset}: {net}, parameters", r["parameters"]["total"] / 1e6, "M", ctx.threads,
                                notes=parts, extra=r["parameters"]))
            paper = "; the paper reports 180 MB for its model" if (preset, key) == ("paper", "pipeline") else ""
            out.append(make_row(f"sizes.{preset}.{key}.checkpoint_mb", f"{preset}: {net}, checkpoint (fp32 weights)", r["checkpoint_mb_weights"], "MB",
                                ctx.threads, notes=f"{r['checkpoint_mb_with_adam']:.1f} MB with Adam state{paper}"))
        for f in tmp.iterdir():
            f.unlink()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 timed steps per stage (smoke)")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--preset", default="cpu", help="preset whose stages are timed")
    ap.add_argument("--batch", type=int, default=8, help="batch size")
    ap.add_argument("--steps", type=int, default=10, help="timed steps per stage")
    ap.add_argument("--device", default="cpu", help="cpu | cuda | auto")
    ap.add_argument("--amp", action="store_true", help="mixed precision")
    ap.add_argument("--stages", default=",".join(STAGES), help="comma-separated stages to time")
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON report here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    warmup, steps = (1, 3) if args.quick else (2, args.steps)

    from pc_from_image.config import get_preset

    size = get_preset(args.preset).depth.input_size
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        data = make_data(tmp / "data", size, objects=2 if args.quick else 3, views=4)
        data_s = time.perf_counter() - t
        timings = {}
        for stage in args.stages.split(","):
            timings[stage] = time_stage(stage, data, tmp / f"run-{stage}", args.preset, args.batch, warmup, steps, args.device, args.amp)
        sizes = {p: preset_sizes(p, tmp) for p in ("cpu", "paper")}

    report = {
        "bench": "train",
        "preset": args.preset,
        "batch": args.batch,
        "input_size": size,
        "amp": args.amp,
        "device": args.device,
        "warmup_steps": warmup,
        "machine": machine_with_gpu(torch.get_num_threads()),
        "data_seconds": data_s,
        "stages": timings,
        "presets": sizes,
        "targets": {"joint_samples_per_s_ge_8": timings.get("joint", {}).get("samples_per_s", 0.0) >= JOINT_TARGET},
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        from pc_from_image.io.atomic import atomic_write_text

        args.json.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.json, text + "\n")
    print(f"\n| stage ({args.preset}, batch {args.batch}, {args.device}) | samples/s | CPU s/sample | samples/s if unshared | ms/step | data ms | compute ms | trained params |")
    print("|---|---|---|---|---|---|---|---|")
    for stage, r in timings.items():
        print(f"| {stage} | {r['samples_per_s']:.2f} | {r['cpu_s_per_sample']:.3f} | {r['samples_per_s_if_unshared']:.2f} | {r['ms_per_step_median']:.0f} | {r['data_ms_per_step_median']:.0f} | "
              f"{r['compute_ms_per_step_median']:.0f} | {r['trained_parameters']:,} |")
    print("\n| preset | network | parameters | per part | checkpoint MB (weights) | MB (+ Adam) |")
    print("|---|---|---|---|---|---|")
    for preset, nets in sizes.items():
        for name, r in nets.items():
            parts = ", ".join(f"{k} {v / 1e6:.2f} M" for k, v in r["parameters"].items() if k != "total")
            print(f"| {preset} | {name} | {r['parameters']['total'] / 1e6:.2f} M | {parts} | "
                  f"{r['checkpoint_mb_weights']:.1f} | {r['checkpoint_mb_with_adam']:.1f} |")
    m = report["machine"]
    print(f"\n{steps} timed steps after {warmup} warm-up; {m['cores']} cores ({m['cpu']}), "
          f"torch threads {m['torch_threads']}, load {m['load_1min']}")


if __name__ == "__main__":
    main()
