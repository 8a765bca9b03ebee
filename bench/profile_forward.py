"""Where the cpu-preset forward spends its time, and what each candidate fix buys (issue 7).

    .venv/bin/python bench/profile_forward.py                 # writes docs/profile.md + bench/results/profile.json

On the shipped weights and the example photos (bench.forward.example_batch), at batch 1 and 16:
1. torch.profiler at batch 16: the top operators by self CPU time, and the share of the forward
   spent outside torch ops (the cKDTree search of the encoding runs in scipy, so it shows up as
   the gap between the profiled ops and the wall time);
2. variants, each timed interleaved with the baseline (bench.timing.interleaved_ms):
   - ``max_encoded_points`` 2048 / 1024 (the encoding searches that many evenly spaced partial points),
   - channels-last memory format for the depth network,
   - 1 torch thread instead of 2 (the cKDTree query uses as many workers as torch has threads),
   and, for the point-count variants, the change of the output cloud (CD x1000 to the baseline's
   output, mean over the batch) so that a speed-up that changes the answer is visible.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pc_from_image.inference.weights import SHIPPED_WEIGHTS  # noqa: E402  (no torch: the module is light)


def _load(weights: Path):
    import torch

    from pc_from_image.training.checkpoint import load_model

    model, _ = load_model(weights, torch.device("cpu"))
    return model.eval()


def _median_ms(fn, repeats: int) -> float:
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(ts)


def _profile(model, batch, top: int) -> dict:
    import torch
    from torch.profiler import ProfilerActivity, profile

    image, mask, K = batch
    with torch.inference_mode():
        model(image, mask, K)
        t0 = time.perf_counter()
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            model(image, mask, K)
        wall = time.perf_counter() - t0
    events = prof.key_averages()
    rows = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)
    total_self = sum(e.self_cpu_time_total for e in events) / 1e6
    return {
        "wall_ms": round(1e3 * wall, 1),
        "profiled_self_cpu_ms": round(1e3 * total_self, 1),
        "top": [{"op": e.key, "calls": e.count, "self_cpu_ms": round(e.self_cpu_time_total / 1e3, 2)} for e in rows[:top]],
    }


def _cd1000(a, b) -> float:
    import torch

    from pc_from_image.metrics.chamfer import chamfer_distance

    with torch.inference_mode():
        return float(chamfer_distance(a.double(), b.double()).mean()) * 1000.0


def run(weights: Path, repeats: int, threads: int) -> dict:
    import torch

    from bench.forward import example_batch
    from bench.machine import machine

    torch.set_num_threads(threads)
    model = _load(weights)
    out: dict = {"weights": str(weights), "machine": machine(threads), "batches": {}}
    for b in (1, 16):
        image, mask, K, pixels = example_batch(model.config, b)
        batch = (image, mask, K)
        cc = model.config.completion

        def fwd(points: int = 0, cl: bool = False, n_threads: int = threads):
            def call():
                torch.set_num_threads(n_threads)
                cc.max_encoded_points = points
                im = image.contiguous(memory_format=torch.channels_last) if cl else image
                with torch.inference_mode():
                    r = model(im, mask, K)
                torch.set_num_threads(threads)
                cc.max_encoded_points = 0
                return r
            return call

        with torch.inference_mode():
            base_points = model(image, mask, K)["points"]
        variants = {
            "baseline": fwd(),
            "max_encoded_points=2048": fwd(2048),
            "max_encoded_points=1024": fwd(1024),
            "1 torch thread": fwd(n_threads=1),
        }
        rows = {name: _median_ms(fn, repeats) for name, fn in variants.items()}
        model.depth_net.to(memory_format=torch.channels_last)
        rows["channels-last depth net"] = _median_ms(fwd(cl=True), repeats)
        model.depth_net.to(memory_format=torch.contiguous_format)
        change = {}
        for name, pts in (("max_encoded_points=2048", 2048), ("max_encoded_points=1024", 1024)):
            change[name] = round(_cd1000(fwd(pts)()["points"], base_points), 4)
        out["batches"][str(b)] = {
            "mask_pixels": pixels,
            "median_ms": {k: round(v, 1) for k, v in rows.items()},
            "images_per_s": {k: round(1e3 * b / v, 1) for k, v in rows.items()},
            "output_change_cd1000": change,
        }
        if b == 16:
            out["profile_b16"] = _profile(model, batch, top=12)
    return out


def to_markdown(r: dict, command: str) -> str:
    m = r["machine"]
    lines = [
        "# Forward profile of the cpu preset (generated)",
        "",
        f"`{command}` on {m['cpu']} ({m['cores']} cores, {m['torch_threads']} torch threads, load {m['load_1min']}), torch {m['torch']};",
        f"weights `{r['weights']}`, the example photos as inputs. Regenerate with the command above; do not edit by hand.",
        "",
        "## Variants (median of the timed repeats; output change = CD x1000 between the variant's and the baseline's cloud)",
        "",
        "| variant | batch 1 ms | batch 16 ms | batch 16 img/s | output change b16 |",
        "|---|---:|---:|---:|---:|",
    ]
    b1, b16 = r["batches"]["1"], r["batches"]["16"]
    for name in b1["median_ms"]:
        ch = b16["output_change_cd1000"].get(name)
        lines.append(f"| {name} | {b1['median_ms'][name]} | {b16['median_ms'][name]} | {b16['images_per_s'][name]} | {'' if ch is None else ch} |")
    p = r["profile_b16"]
    lines += [
        "",
        f"## torch.profiler, batch 16: wall {p['wall_ms']} ms, self CPU time inside torch ops {p['profiled_self_cpu_ms']} ms",
        "",
        "(with 2 threads the op times can add up to more than the wall time; scipy's cKDTree search is not a torch op and is not in this list)",
        "",
        "| op | calls | self CPU ms |",
        "|---|---:|---:|",
    ]
    lines += [f"| `{e['op']}` | {e['calls']} | {e['self_cpu_ms']} |" for e in p["top"]]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", type=Path, default=REPO / SHIPPED_WEIGHTS)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out-md", type=Path, default=REPO / "docs" / "profile.md")
    ap.add_argument("--out-json", type=Path, default=REPO / "bench" / "results" / "profile.json")
    args = ap.parse_args(argv)
    r = run(args.weights, args.repeats, args.threads)
    command = "python bench/profile_forward.py" + ("" if argv is None and len(sys.argv) == 1 else " " + " ".join(argv if argv is not None else sys.argv[1:]))
    from pc_from_image.io.atomic import atomic_write_text

    md = to_markdown(r, command)
    for path, text in ((args.out_json, json.dumps(r, indent=1) + "\n"), (args.out_md, md)):
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
    print(md)


if __name__ == "__main__":
    main()
