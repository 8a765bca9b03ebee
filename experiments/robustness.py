"""Robustness of a checkpoint to depth noise and to a wrong focal length (paper §4.4, Fig. (a), (b)).

    .venv/bin/python experiments/robustness.py --weights weights/pcfi-cpu-surface-mix50.pt \
        --data data_out/synth13 --limit 130 --out docs/results

Evaluates the test split once per setting (evaluation/perturb.py): Gaussian noise on the predicted
depth at PSNR 20, 25, ..., 50 dB, and the focal length the pipeline is given scaled by 0.7 ... 1.3.
Writes OUT/noise.{md,json,png} and OUT/focal.{md,json,png}: mean (of category means) CD, EMD, IoU,
F-score and depth error per setting, next to the clean evaluation of the same views.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import headline, markdown_table, run_eval, save_figure, write_report  # noqa: E402

PSNRS = (20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0)
FOCAL_SCALES = (0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3)


def sweep(weights: str, data: str, limit: int, settings: list[dict], fast: dict) -> list[dict]:
    rows = []
    for s in settings:
        result, secs = run_eval([weights], data, limit, **fast, **s)
        rows.append({"setting": s, "seconds": round(secs, 1), "means": headline(result.methods[0]), "samples": result.header["samples"]})
        print(f"{s}: " + ", ".join(f"{k} {v:.3f}" for k, v in rows[-1]["means"].items() if v is not None), flush=True)
    return rows


def plot(rows: list[dict], x_of, xlabel: str, clean: dict, title: str, path: Path, reverse_x: bool = False) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [("CD x1000", "lower"), ("EMD x1000", "lower"), ("IoU 32^3", "higher")]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    xs = [x_of(r["setting"]) for r in rows]
    for ax, (label, better) in zip(axes, labels):
        ax.plot(xs, [r["means"][label] for r in rows], "o-", label="perturbed")
        ax.axhline(clean[label], color="gray", ls="--", label="clean")
        ax.set_xlabel(xlabel)
        ax.set_title(f"{label} ({better} is better)")
        if reverse_x:
            ax.invert_xaxis()
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(title)
    save_figure(fig, path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--limit", type=int, default=130, help="evenly spaced test views per setting")
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--only", choices=("noise", "focal"), default=None)
    ap.add_argument("--emd-points", type=int, default=1024)
    args = ap.parse_args(argv)
    command = "python experiments/robustness.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    fast = {"emd_points": args.emd_points}
    t0 = time.perf_counter()
    clean_rows = sweep(args.weights, args.data, args.limit, [{}], fast)
    clean = clean_rows[0]["means"]
    if args.only in (None, "noise"):
        t1 = time.perf_counter()
        rows = sweep(args.weights, args.data, args.limit, [{"depth_noise_psnr": p} for p in PSNRS], fast)
        table = markdown_table("depth noise PSNR", [("clean", clean)] + [(f"{r['setting']['depth_noise_psnr']:g} dB", r["means"]) for r in rows])
        plot(rows, lambda s: s["depth_noise_psnr"], "PSNR of the predicted depth (dB)", clean, f"Depth noise ({args.weights})", args.out / "noise.png", reverse_x=True)
        write_report(args.out, "noise", "Robustness to depth noise", command, table,
                     {"weights": args.weights, "clean": clean_rows[0], "rows": rows}, time.perf_counter() - t1 + clean_rows[0]["seconds"])
    if args.only in (None, "focal"):
        t1 = time.perf_counter()
        rows = sweep(args.weights, args.data, args.limit, [{"focal_scale": f} for f in FOCAL_SCALES if f != 1.0], fast)
        rows.insert(len([f for f in FOCAL_SCALES if f < 1.0]), {"setting": {"focal_scale": 1.0}, **{k: clean_rows[0][k] for k in ("seconds", "means", "samples")}})
        table = markdown_table("focal length used", [(f"{(r['setting']['focal_scale'] - 1) * 100:+.0f} %", r["means"]) for r in rows])
        plot(rows, lambda s: (s["focal_scale"] - 1) * 100, "focal length error (%)", clean, f"Focal length error ({args.weights})", args.out / "focal.png")
        write_report(args.out, "focal", "Robustness to a wrong focal length", command, table,
                     {"weights": args.weights, "rows": rows}, time.perf_counter() - t1 + clean_rows[0]["seconds"])
    print(f"wrote {args.out}/ in {(time.perf_counter() - t0) / 60:.1f} min")


if __name__ == "__main__":
    main()
