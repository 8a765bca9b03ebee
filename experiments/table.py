"""One table of headline metrics (mean of the category means) from finished `pcfi evaluate` runs.

    .venv/bin/python experiments/table.py LABEL=eval_out/RUN [LABEL=eval_out/RUN ...] [--out docs/results/NAME]

Prints markdown (and, with --out, writes NAME.md and NAME.json). Nothing is re-measured: the rows
are the runs' own results.json, so the command that made each run is the one to cite for it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pc_from_image.io.atomic import atomic_write_text  # noqa: E402

COLUMNS = {"chamfer_l2": ("CD x1000", 1000.0), "emd": ("EMD x1000", 1000.0), "iou": ("IoU 32^3", 1.0),
           "fscore": ("F@0.01", 1.0), "depth_mae": ("depth MAE x10", 10.0)}


def headline(run: Path) -> dict:
    """run (a `pcfi evaluate --out` folder) -> {"method", "weights", "views", metric: scaled category mean}."""
    method = json.loads((run / "results.json").read_text())["methods"][0]
    row = {"method": method["name"], "weights": method["weights"], "views": len(method["samples"])}
    for key, (_, scale) in COLUMNS.items():
        row[key] = method["category_mean"][key] * scale
    return row


def markdown(rows: dict[str, dict]) -> str:
    head = "| run | views | " + " | ".join(label for label, _ in COLUMNS.values()) + " |"
    lines = [head, "|---|---:|" + "---:|" * len(COLUMNS)]
    for label, row in rows.items():
        lines.append(f"| {label} | {row['views']} | " + " | ".join(f"{row[k]:.3f}" for k in COLUMNS) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=DIR")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    rows = {}
    for spec in args.runs:
        label, sep, folder = spec.partition("=")
        if not sep:
            raise SystemExit(f"{spec!r}: give LABEL=DIR")
        rows[label] = headline(Path(folder))
    text = markdown(rows)
    print(text)
    if args.out:
        atomic_write_text(args.out.with_suffix(".md"), text + "\n")
        atomic_write_text(args.out.with_suffix(".json"), json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
