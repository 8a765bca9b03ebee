"""Learning curves: a validation metric of training runs against the samples they have seen.

    .venv/bin/python experiments/curves.py --run runs/depth-q25 --metric depth_l1 \
        --flat-plane data_out/synth13 --out docs/images/curve_depth.png
    .venv/bin/python experiments/curves.py --run runs/comp-a --run runs/comp-b --metric chamfer --scale 1000 \
        --out docs/images/curve_completion.png

Reads each run's log.jsonl (its `val` records and the batch size of its config.json; samples
seen = step x batch x world size). `--flat-plane DATA` adds the reference a depth network has to
beat: every val view's relative depth replaced by a plane at its true median (the best constant
per view under L1), on the same evenly spaced val views the run validated on. Prints JSON, then
a markdown table; writes the plot.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def read_curve(run: Path, metric: str) -> list[tuple[int, float]]:
    """[(samples seen, val metric)] of one run folder, in step order."""
    from pc_from_image.training.run_folder import read_log

    cfg = json.loads((run / "config.json").read_text())
    train = cfg.get("train", cfg)
    batch = int(train["batch_size"])
    points = []
    world = 1
    for rec in read_log(run / "log.jsonl"):  # a partial last line (a run killed mid-write) skipped
        if rec.get("event") in ("start", "resume"):
            world = int(rec.get("world_size", 1))
        if rec.get("event") == "val" and metric in rec.get("metrics", {}):
            points.append((int(rec["step"]) * batch * world, float(rec["metrics"][metric])))
    if not points:
        raise ValueError(f"{run}/log.jsonl has no val record with {metric!r}")
    return sorted(set(points))


def flat_plane_mae(data: str, val_items: int, split: str = "val") -> float:
    """Pixel-pooled MAE of a per-view median plane on ``val_items`` evenly spaced views of the
    split (0 = all; pooled over pixels like the depth_l1 validation term)."""
    from experiments.depth_error import depth_errors

    return depth_errors(None, data, split, val_items)["mae"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", action="append", required=True, type=Path, help="run folder (repeat for more curves)")
    ap.add_argument("--metric", required=True, help="val metric name in log.jsonl, e.g. depth_l1, chamfer")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply the metric (1000 for CD x1000)")
    ap.add_argument("--flat-plane", default=None, help="data set folder: add the median-plane reference line")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = ap.parse_args()

    curves = {str(r): [(n, v * args.scale) for n, v in read_curve(r, args.metric)] for r in args.run}
    report: dict = {"metric": args.metric, "scale": args.scale, "curves": curves}
    if args.flat_plane:
        items = int(json.loads((args.run[0] / "config.json").read_text()).get("train", {}).get("val_items", 0))
        report["flat_plane"] = flat_plane_mae(args.flat_plane, items) * args.scale
    print(json.dumps(report, indent=1))
    print(f"\n| run | samples seen | val {args.metric} |\n|---|---:|---:|")
    for name, pts in curves.items():
        for n, v in pts:
            print(f"| {name} | {n} | {v:.4f} |")
    if "flat_plane" in report:
        print(f"| flat plane at the median | – | {report['flat_plane']:.4f} |")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    for name, pts in curves.items():
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=Path(name).name)
    if "flat_plane" in report:
        ax.axhline(report["flat_plane"], color="gray", linestyle="--", label="flat plane at the true median")
    ax.set_xlabel("training samples seen")
    ax.set_ylabel(f"val {args.metric}" + (f" x{args.scale:g}" if args.scale != 1 else ""))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)


if __name__ == "__main__":
    main()
