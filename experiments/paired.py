"""Paired comparison of two `pcfi evaluate` runs on the same views (e.g. before / after fine-tuning).

Per view, d = metric(B) - metric(A). Prints JSON and a markdown table: the mean difference, its
standard error and the paired t statistic, the share of views where B is better, and the two-sided
sign-test p-value (exact binomial, ties dropped). Lower is better for every metric but IoU and F.
The views of one object are not independent (same shape, 12 cameras), so ``--by object`` first
averages each object's views and pairs the objects: fewer, independent units, honest p-values.

    .venv/bin/python experiments/paired.py eval_out/A eval_out/B [--by view|object] [--out docs/results/NAME-paired]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pc_from_image.io.atomic import atomic_write_text  # noqa: E402

METRICS = {"chamfer_l2": ("CD x1000", 1000.0, False), "emd": ("EMD x1000", 1000.0, False), "iou": ("IoU 32^3", 1.0, True),
           "fscore": ("F@0.01", 1.0, True), "depth_mae": ("depth MAE x10", 10.0, False)}


def sign_test_p(wins: int, losses: int) -> float:
    """Two-sided exact binomial p-value of wins vs losses under p = 1/2 (ties already dropped)."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def paired_stats(a: list[float], b: list[float], higher_is_better: bool) -> dict[str, float]:
    """a, b: per-view values of one metric (same views, same order) -> mean_a, mean_b, mean_diff (b - a),
    se, t, better (share of views where b is better), p_sign."""
    if len(a) != len(b) or len(a) < 2:
        raise ValueError(f"need two equally long lists of at least 2 views, got {len(a)} and {len(b)}")
    d = [y - x for x, y in zip(a, b)]
    n = len(d)
    mean = sum(d) / n
    var = sum((x - mean) ** 2 for x in d) / (n - 1)
    se = math.sqrt(var / n)
    wins = sum((x > 0) if higher_is_better else (x < 0) for x in d)
    losses = sum((x < 0) if higher_is_better else (x > 0) for x in d)
    return {"mean_a": sum(a) / n, "mean_b": sum(b) / n, "mean_diff": mean, "se": se, "t": mean / se if se > 0 else 0.0,
            "better": wins / n, "p_sign": sign_test_p(wins, losses)}


def per_object(samples: list[dict], key: str) -> tuple[list[str], list[float]]:
    """Samples named "OBJECT/viewNN" -> (objects in first-seen order, the mean of ``key`` over each one's views)."""
    sums: dict[str, list[float]] = {}
    for s in samples:
        obj = s["name"].rsplit("/", 1)[0]
        sums.setdefault(obj, []).append(float(s[key]))
    return list(sums), [sum(v) / len(v) for v in sums.values()]


def _samples(run: Path) -> tuple[str, list[dict]]:
    method = json.loads((run / "results.json").read_text())["methods"][0]
    return method["name"], method["samples"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--by", choices=("view", "object"), default="view", help="pair views, or per-object means of the views")
    ap.add_argument("--out", type=Path, default=None, help="write OUT.json and OUT.md too")
    args = ap.parse_args()
    (name_a, sa), (name_b, sb) = _samples(args.a), _samples(args.b)
    if [s["name"] for s in sa] != [s["name"] for s in sb]:
        raise SystemExit(f"{args.a} and {args.b} scored different views; run both with the same --data/--split/--limit")
    rows = {}
    units = len(sa)
    for key, (label, scale, higher) in METRICS.items():
        if args.by == "object":
            (_, va), (_, vb) = per_object(sa, key), per_object(sb, key)
            units = len(va)
        else:
            va, vb = [s[key] for s in sa], [s[key] for s in sb]
        rows[label] = paired_stats([v * scale for v in va], [v * scale for v in vb], higher)
    unit = "objects (each the mean of its views)" if args.by == "object" else "views"
    report = {"a": {"run": str(args.a), "method": name_a}, "b": {"run": str(args.b), "method": name_b}, "views": len(sa),
              "by": args.by, "units": units, "metrics": rows}
    lines = [f"A = `{name_a}` ({args.a}), B = `{name_b}` ({args.b}); {len(sa)} views, {units} paired {unit}; mean over {args.by}s.", "",
             f"| metric | A | B | B - A | s.e. | t | B better on ({args.by}s) | sign test p |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for label, st in rows.items():
        lines.append(f"| {label} | {st['mean_a']:.3f} | {st['mean_b']:.3f} | {st['mean_diff']:+.3f} | {st['se']:.3f} | {st['t']:+.2f} | "
                     f"{100 * st['better']:.0f} % | {st['p_sign']:.2g} |")
    print(json.dumps(report))
    print("\n".join(lines))
    if args.out:
        atomic_write_text(args.out.with_suffix(".json"), json.dumps(report, indent=2) + "\n")
        atomic_write_text(args.out.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
