"""Full variety measurement of the procedural shape set (prints a table, then JSON).

    .venv/bin/python bench/shape_variety.py [--instances 20] [--references 10] [--points 2048] [--seed 0]

Per category: mean pairwise squared Chamfer (paper eq. 4) between instances ('spread'), the
Chamfer between two independent samplings of one instance ('noise'), their ratio; then a
1-nearest-neighbour classifier by Chamfer (first `references` instances of each category are
references, the rest queries; canonical pose, nothing aligned) with its 13x13 confusion.
"""

from __future__ import annotations

import argparse
import json
import time

from rich.console import Console
from rich.table import Table

from pc_from_image.data.shapes import CATEGORIES, generate_shape
from pc_from_image.data.shapes.variety import measure_variety


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--references", type=int, default=10)
    ap.add_argument("--points", type=int, default=2048)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    shapes = {c: [generate_shape(c, i, args.seed) for i in range(args.instances)] for c in CATEGORIES}
    t_gen = time.perf_counter() - t0
    report = measure_variety(shapes, args.points, args.references, seed=args.seed)
    t_all = time.perf_counter() - t0
    console = Console(width=140)
    table = Table(title=f"shape variety ({args.instances} instances, {args.points} points, seed {args.seed})")
    for col in ("category", "spread (CD)", "noise (CD)", "ratio", "1-NN correct"):
        table.add_column(col, justify="right")
    for i, c in enumerate(CATEGORIES):
        n_q = int(report.confusion[i].sum())
        table.add_row(c, f"{report.spread[c]:.4f}", f"{report.noise[c]:.5f}", f"{report.ratio(c):.1f}",
                      f"{report.confusion[i, i]}/{n_q}")
    console.print(table)
    conf = Table(title=f"1-NN confusion (rows: true, cols: predicted) accuracy {report.accuracy:.3f}")
    conf.add_column("")
    for c in CATEGORIES:
        conf.add_column(c[:4], justify="right")
    for i, c in enumerate(CATEGORIES):
        conf.add_row(c, *[str(v) if v else "." for v in report.confusion[i]])
    console.print(conf)
    print(json.dumps({
        "instances": args.instances, "references": args.references, "points": args.points, "seed": args.seed,
        "spread": report.spread, "noise": report.noise,
        "ratio": {c: report.ratio(c) for c in CATEGORIES},
        "accuracy": report.accuracy, "confusion": report.confusion.tolist(),
        "categories": list(CATEGORIES), "seconds_generate": t_gen, "seconds_total": t_all,
    }, indent=1))


if __name__ == "__main__":
    main()
