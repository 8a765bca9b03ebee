"""CUDA benchmark (issue 7, deliverable 3): the `paper` preset's forward latency at batch 1
(median of >= 50 synchronised runs after warm-up; the paper reports 51 ms per image on its GPU),
throughput at batch 16, the cpu preset and the PSGN baseline beside it, and training samples/s per
stage (depth, completion, joint with AMP off and on) through bench/train.py's time_stage on a tiny
rendered set; peak GPU memory (torch.cuda.max_memory_allocated) of each part.

    bash bench/gpu.sh [--json FILE]          # = python -m bench.gpu; JSON also to $OUT/gpu.json

Every part has a time budget and the whole run a deadline (DEADLINE_S), so it ends in under
8 minutes; a part that would start after the deadline is reported as skipped. Exit code 2
without a CUDA device.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.machine import machine, write_json

DEADLINE_S = 400.0  # no part starts later than this; the longest part's budget keeps the total < 8 min
PAPER_MS = 51.0


def no_cuda_message(torch) -> str | None:
    """Why this torch cannot benchmark a GPU, or None when it can."""
    if torch.version.cuda is None:
        return (f"bench/gpu.sh: this torch ({torch.__version__}, {sys.executable}) is a build without CUDA; run it with a "
                "CUDA build of torch, e.g. PYTHON=/path/to/python bash bench/gpu.sh")
    if not torch.cuda.is_available():
        return f"bench/gpu.sh: torch {torch.__version__} (CUDA {torch.version.cuda}) sees no CUDA device; run it on a machine with an NVIDIA GPU"
    return None


class Runner:
    """Collects rows, prints each as it comes, writes the JSON after every part."""

    def __init__(self, json_paths: list[Path]) -> None:
        self.t0 = time.perf_counter()
        self.rows: list[dict] = []
        self.json_paths = json_paths
        self.header: dict = {}

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def part(self, name: str, fn, *args) -> None:
        import torch

        if self.elapsed() > DEADLINE_S:
            self.add({"part": name, "value": None, "unit": "", "peak_gpu_mib": None, "notes": f"skipped: past the {DEADLINE_S:.0f} s deadline"})
            return
        torch.cuda.synchronize()
        torch.cuda.empty_cache()
        torch.cuda.reset_peak_memory_stats()
        t = time.perf_counter()
        try:
            for row in fn(*args):
                row.setdefault("peak_gpu_mib", round(torch.cuda.max_memory_allocated() / 2**20, 1))
                row["part_s"] = round(time.perf_counter() - t, 1)
                self.add(row)
        except Exception as exc:  # noqa: BLE001 - one failed part must not hide the others
            self.add({"part": name, "value": None, "unit": "", "peak_gpu_mib": None, "notes": f"failed: {type(exc).__name__}: {exc}"})
        self.save()

    def add(self, row: dict) -> None:
        self.rows.append(row)
        v = "-" if row["value"] is None else f"{row['value']:.2f} {row['unit']}"
        mem = "" if row.get("peak_gpu_mib") is None else f"{row['peak_gpu_mib']:.0f} MiB"
        print(f"{row['part']:44s} {v:>16s} {mem:>10s}  {row.get('notes', '')}", flush=True)

    def save(self) -> None:
        for path in self.json_paths:
            write_json(path, {**self.header, "seconds": round(self.elapsed(), 1), "rows": self.rows})


def forward_parts(preset: str, kind: str, budget_b1: float, budget_b16: float) -> list[dict]:
    """b1 latency (median, >= 50 runs unless the budget ends first) and b16 throughput on cuda."""
    import torch

    from bench.forward import example_batch
    from pc_from_image.config import get_preset

    torch.manual_seed(0)
    cfg = get_preset(preset)
    if kind == "psgn":
        from pc_from_image.models.baselines.psgn import PSGN

        model = PSGN(cfg).cuda().eval()
    else:
        from pc_from_image.models.pipeline import DepthIntermediationNet

        model = DepthIntermediationNet(cfg).cuda().eval()
    label = f"{preset} {'PSGN' if kind == 'psgn' else 'pipeline'}"
    rows = []
    for batch, budget, min_runs, max_runs, warmup in ((1, budget_b1, 50, 300, 10), (16, budget_b16, 10, 100, 3)):
        image, mask, K, _ = example_batch(cfg, batch)
        image, mask, K = image.cuda(), mask.cuda(), K.cuda()

        def fn():
            with torch.inference_mode():
                return model(image, mask) if kind == "psgn" else model(image, mask, K)

        for _ in range(warmup):
            fn()
        torch.cuda.synchronize()
        times, start = [], time.perf_counter()
        while len(times) < max_runs and (len(times) < min_runs or time.perf_counter() - start < budget):
            t = time.perf_counter()
            fn()
            torch.cuda.synchronize()
            times.append(time.perf_counter() - t)
        med = statistics.median(times)
        if batch == 1:
            note = f"{len(times)} runs, min {1e3 * min(times):.1f} ms" + (f"; paper: {PAPER_MS:.0f} ms" if (preset, kind) == ("paper", "pipeline") else "")
            rows.append({"part": f"forward {label}, batch 1", "value": 1e3 * med, "unit": "ms", "runs": len(times), "notes": note})
        else:
            rows.append({"part": f"forward {label}, batch 16", "value": 16 / med, "unit": "img/s", "runs": len(times),
                         "notes": f"{len(times)} runs, {1e3 * med:.1f} ms per batch"})
        rows[-1]["peak_gpu_mib"] = round(torch.cuda.max_memory_allocated() / 2**20, 1)
        torch.cuda.reset_peak_memory_stats()
    return rows


def data_part(root: Path, size: int) -> list[dict]:
    from bench.train import make_data

    t = time.perf_counter()
    make_data(root, size, objects=2, views=4, workers=min(8, os.cpu_count() or 1))
    return [{"part": f"render the training set (32 views, {size} px)", "value": time.perf_counter() - t, "unit": "s", "peak_gpu_mib": None,
             "notes": "setup (CPU ray casting), not a target"}]


def train_part(stage: str, data: Path, out: Path, amp: bool, batch: int, budget: float) -> list[dict]:
    from bench.train import time_stage

    r = time_stage(stage, data, out, "paper", batch, warmup=3, steps=40, device="cuda", amp=amp, budget_s=budget)
    return [{"part": f"train {stage} (paper, batch {batch}, amp {'on' if amp else 'off'})", "value": r["samples_per_s"], "unit": "samples/s",
             "peak_gpu_mib": None if r["peak_gpu_mb"] is None else round(r["peak_gpu_mb"], 1), "runs": r["timed_steps"],
             "notes": f"{r['timed_steps']} steps, {r['ms_per_step_median']:.0f} ms/step (data {r['data_ms_per_step_median']:.0f} ms)", "detail": r}]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench/gpu.sh", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON here ($OUT/gpu.json is written when $OUT is set)")
    ap.add_argument("--batch", type=int, default=16, help="training batch size")
    args = ap.parse_args(argv)
    import torch

    why = no_cuda_message(torch)
    if why:
        print(why, file=sys.stderr)
        return 2
    torch.backends.cudnn.benchmark = True
    paths = [p for p in (args.json, Path(os.environ["OUT"]) / "gpu.json" if os.environ.get("OUT") else None) if p is not None]
    run = Runner(paths)
    run.header = {"bench": "gpu", "gpu": torch.cuda.get_device_name(0), "cuda": torch.version.cuda, "machine": machine(torch.get_num_threads()),
                  "cudnn_benchmark": True}
    print(f"{run.header['gpu']}, torch {torch.__version__}, CUDA {torch.version.cuda}\n")
    print(f"{'part':44s} {'value':>16s} {'peak GPU':>10s}  notes")
    run.part("forward paper pipeline", forward_parts, "paper", "pipeline", 30.0, 30.0)
    run.part("forward cpu pipeline", forward_parts, "cpu", "pipeline", 10.0, 10.0)
    run.part("forward paper PSGN", forward_parts, "paper", "psgn", 10.0, 10.0)
    with tempfile.TemporaryDirectory(prefix="pcfi-gpu-bench-") as tmp:
        tmp = Path(tmp)
        from pc_from_image.config import get_preset

        run.part("render the training set", data_part, tmp / "data", get_preset("paper").depth.input_size)
        for stage, amp in (("depth", False), ("completion", False), ("joint", False), ("joint", True)):
            run.part(f"train {stage} amp {amp}", train_part, stage, tmp / "data", tmp / f"run-{stage}-{int(amp)}", amp, args.batch, 30.0)
    print(f"\n{run.elapsed():.0f} s in all" + (f"; JSON: {', '.join(map(str, paths))}" if paths else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
