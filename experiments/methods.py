"""One table and one bar chart comparing several checkpoints on the same test views.

    .venv/bin/python experiments/methods.py --name grid --title "Grid size" \
        --method "8^3=runs/cpu-grid8/best.pt" --method "16^3=runs/cpu-grid16/best.pt" \
        --data data_out/synth13 --limit 390 --out docs/results

Every --method LABEL=CHECKPOINT is one row (evaluation.evaluate in one run, so all rows see the same
views, the same GT samples and the same EMD resampling). Writes OUT/NAME.{md,json,png}; the full
per-category tables of the same run go to OUT/NAME/ (results.md/csv/json of `pcfi evaluate`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import headline, markdown_table, run_eval, save_figure, write_report  # noqa: E402


def plot(rows: list[tuple[str, dict]], title: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [("CD x1000", "lower"), ("EMD x1000", "lower"), ("IoU 32^3", "higher")]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    names = [n for n, _ in rows]
    for ax, (label, better) in zip(axes, labels):
        vals = [r[label] for _, r in rows]
        bars = ax.bar(range(len(rows)), vals, color=[f"C{i}" for i in range(len(rows))])
        ax.bar_label(bars, fmt="%.3f", fontsize=8)
        ax.set_xticks(range(len(rows)), names, rotation=20, ha="right", fontsize=8)
        ax.set_title(f"{label} ({better} is better)")
    fig.suptitle(title)
    save_figure(fig, path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--name", required=True, help="file stem of the outputs")
    ap.add_argument("--title", required=True)
    ap.add_argument("--method", action="append", required=True, metavar="LABEL=CHECKPOINT")
    ap.add_argument("--data", required=True)
    ap.add_argument("--limit", type=int, default=390)
    ap.add_argument("--out", type=Path, default=Path("docs/results"))
    ap.add_argument("--depth-source", choices=("predicted", "gt"), default="predicted", help="gt: complete the GT partial cloud (oracle)")
    args = ap.parse_args(argv)
    pairs = []
    for item in args.method:
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            ap.error(f"--method must be LABEL=CHECKPOINT, got {item!r}")
        pairs.append((label, path))
    command = "python experiments/methods.py " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    result, secs = run_eval([p for _, p in pairs], args.data, args.limit, depth_source=args.depth_source)
    from pc_from_image.evaluation.outputs import write_outputs

    write_outputs(result, args.out / args.name)
    rows = [(label, headline(m)) for (label, _), m in zip(pairs, result.methods)]
    extra = [{"label": label, "weights": m.weights, "stage": m.stage, "step": m.step, "sha256": m.sha256, "means": r}
             for (label, _), m, (_, r) in zip(pairs, result.methods, rows)]
    plot(rows, args.title, args.out / f"{args.name}.png")
    table = markdown_table("method", rows) + f"\n{result.header['samples']} test views ({result.header['selection']}); per-category tables: [{args.name}/results.md]({args.name}/results.md)\n"
    write_report(args.out, args.name, args.title, command, table, {"methods": extra, "samples": result.header["samples"]}, secs)
    print(table)


if __name__ == "__main__":
    main()
