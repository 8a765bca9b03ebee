"""What the ablation scripts share: run one evaluation, pull the headline means, write md/json/PNG."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

# Headline metrics of the ablation tables: (summary key, column label, scale, better).
HEADLINE = (
    ("chamfer_l2", "CD x1000", 1000.0, "lower"),
    ("emd", "EMD x1000", 1000.0, "lower"),
    ("iou", "IoU 32^3", 1.0, "higher"),
    ("fscore", "F@0.01", 1.0, "higher"),
    ("depth_mae", "depth MAE x10", 10.0, "lower"),
)


def run_eval(weights: list[str], data: str, limit: int, **kw: Any):
    """evaluation.evaluate.evaluate on the test split, no progress bar; returns (EvalResult, seconds)."""
    from pc_from_image.evaluation.evaluate import evaluate

    t0 = time.perf_counter()
    result = evaluate(weights, data, split="test", limit=limit, device="cpu", seed=0, **kw)
    return result, time.perf_counter() - t0


def headline(method) -> dict[str, float | None]:
    """Mean of the category means of every HEADLINE metric, scaled as in the tables."""
    means = method.summary["category_mean"]
    return {label: (None if means.get(key) is None else means[key] * scale) for key, label, scale, _ in HEADLINE}


def markdown_table(first_col: str, rows: list[tuple[str, dict[str, float | None]]]) -> str:
    labels = [label for _, label, _, _ in HEADLINE if any(r.get(label) is not None for _, r in rows)]
    lines = [f"| {first_col} | " + " | ".join(labels) + " |", "|---|" + "---:|" * len(labels)]
    for name, r in rows:
        cells = ["" if r.get(label) is None else f"{r[label]:.3f}" for label in labels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def atomic_write(path: Path, data: bytes | str) -> None:
    """pc_from_image.io.atomic, creating the folder first (the outputs go to a new docs/results/)."""
    from pc_from_image.io.atomic import atomic_write_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, data.encode() if isinstance(data, str) else data)


def save_figure(fig, path: Path) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    atomic_write(path, buf.getvalue())


def commit() -> dict | None:
    from pc_from_image.evaluation.provenance import git_commit

    return git_commit()


def write_report(out: Path, name: str, title: str, command: str, table_md: str, payload: dict, seconds: float) -> None:
    """OUT/NAME.md (title, command, commit, wall time, table) and OUT/NAME.json (payload + provenance)."""
    c = commit()
    code = f"{c['hash'][:12]}{' (modified)' if c['dirty'] else ''}" if c else "unknown"
    md = f"## {title}\n\ncommand: `{command}`  \ncommit: {code}; wall time {seconds / 60:.1f} min\n\n{table_md}\n![{title}]({name}.png)\n"
    atomic_write(out / f"{name}.md", md)
    payload = {"title": title, "command": command, "commit": c, "wall_s": round(seconds, 1), **payload}
    atomic_write(out / f"{name}.json", json.dumps(payload, indent=1) + "\n")
