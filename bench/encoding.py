"""Benchmark of the k=32 grid BPS encoding against the bare nearest-neighbour queries it wraps.

    .venv/bin/python bench/encoding.py [--quick] [--threads 2] [--k 32] [--n 1024]

Prints one JSON object, then a markdown table. Per input cloud (N points, object frame) and method,
the median over repeats of one call:
  ours         bps_encode(points (1, N, 3) float32 tensor, k) -> delta, gather and grid included
  ours_w2      the same with workers=2
  ours_b8      bps_encode on a batch of 8 such clouds, divided by 8
  bare         cKDTree(points).query(grid)          (what a user would write; grid prebuilt, float64)
  bare_w2      cKDTree(points).query(grid, workers=2)
  pcu          point_cloud_utils.k_nearest_neighbors(grid, points, 1)   (nanoflann, float32)
  cdist        chunked torch.cdist + argmin (8192 grid rows per chunk)
Methods are interleaved per repeat (rotating order) so they see the same load on shared cores;
ours_over_bare is the median of the per-repeat ratios.
Targets (issue 2): ours <= 25 ms and ours / bare <= 1.3 at k=32, N=1024.
`python -m bench --only encoding` runs the same code (rows()) into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: the repo root, not bench/, goes first on sys.path
    sys.path[0] = str(Path(__file__).resolve().parents[1])

import numpy as np
import torch
from scipy.spatial import cKDTree

from bench.machine import machine
from bench.timing import interleaved_ms
from pc_from_image.encoding.bps import bps_encode, grid_points

TARGET_MS = 25.0
TARGET_RATIO = 1.3


def clouds(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Inputs in the object frame (inside the unit sphere): synthetic and procedural partial clouds."""
    out = {"uniform_cube": rng.uniform(-0.57, 0.57, (n, 3))}
    v = rng.normal(size=(4 * n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    out["sphere_surface"] = 0.95 * v[:n]
    out["visible_hemisphere"] = 0.95 * v[v[:, 2] > 0][:n]
    try:
        import trimesh

        from pc_from_image.data.shapes import generate_shape

        for category in ("chair", "airplane", "lamp"):
            mesh = generate_shape(category, 0, 0).mesh
            pts, face = trimesh.sample.sample_surface(mesh, 8 * n, seed=1)
            front = pts[mesh.face_normals[face][:, 2] > 0]  # facing a camera on +z (no occlusion test)
            out[f"{category}_front"] = front[rng.choice(len(front), n, replace=False)]
    except Exception as exc:  # the shape generator is optional for this bench
        print(f"procedural shapes skipped: {exc}", file=sys.stderr)
    return out


def run(k: int = 32, n: int = 1024, repeats: int = 15, max_clouds: int | None = None, threads: int | None = None) -> dict:
    """The whole benchmark -> the JSON report (module docstring); max_clouds keeps the first few inputs."""
    grid = grid_points(k, dtype=torch.float64).numpy()
    grid32 = np.ascontiguousarray(grid.astype(np.float32))
    try:
        import point_cloud_utils as pcu
    except ImportError:
        pcu = None

    results = {}
    inputs = list(clouds(n, np.random.default_rng(0)).items())[:max_clouds]
    for name, pts in inputs:
        pts = np.ascontiguousarray(pts)
        pts32 = np.ascontiguousarray(pts.astype(np.float32))
        t32 = torch.from_numpy(pts32)[None]
        batch = t32.expand(8, -1, -1).contiguous()

        # Same answer as the bare query (distances; indices can differ only on exact ties).
        delta = bps_encode(t32, k)
        d_bare, _ = cKDTree(pts32).query(grid)
        if not np.allclose(delta.double().norm(dim=-1)[0].numpy(), d_bare, atol=1e-6):
            raise RuntimeError(f"{name}: bps_encode distances disagree with cKDTree's")

        def cdist_chunked():
            g = torch.from_numpy(grid32)
            with torch.no_grad():
                return torch.cat([torch.cdist(g[i : i + 8192], t32[0]).argmin(1) for i in range(0, len(g), 8192)])

        fns = {
            "ours": lambda: bps_encode(t32, k),
            "ours_w2": lambda: bps_encode(t32, k, workers=2),
            "bare": lambda: cKDTree(pts).query(grid),
            "bare_w2": lambda: cKDTree(pts).query(grid, workers=2),
        }
        if pcu is not None:
            fns["pcu"] = lambda: pcu.k_nearest_neighbors(grid32, pts32, 1)
        row, per_repeat = interleaved_ms(fns, repeats)
        row["ours_over_bare"] = float(np.median([r["ours"] / r["bare"] for r in per_repeat]))
        if pcu is not None:
            row["ours_over_pcu"] = float(np.median([r["ours"] / r["pcu"] for r in per_repeat]))
        slow, _ = interleaved_ms(
            {"ours_b8": lambda: bps_encode(batch, k), "cdist": cdist_chunked}, max(1, repeats // 5)
        )
        row["ours_b8"] = slow["ours_b8"] / 8
        row["cdist"] = slow["cdist"]
        results[name] = row

    worst = max(r["ours"] for r in results.values())
    worst_ratio = max(r["ours_over_bare"] for r in results.values())
    over_25 = [n for n, r in results.items() if r["ours"] > TARGET_MS]
    return {
        "bench": "encoding",
        "k": k,
        "n_points": n,
        "repeats": repeats,
        "machine": machine(threads),
        "ms_per_cloud": results,
        "targets": {
            "ours_ms_max": worst,
            "ours_le_25ms": worst <= TARGET_MS,
            "clouds_over_25ms": over_25,
            "ours_over_bare_max": worst_ratio,
            "ours_le_1.3x_bare": worst_ratio <= TARGET_RATIO,
        },
    }


def rows(ctx) -> list[dict]:
    """Harness rows (bench/rows.py): per method the worst input cloud (largest value)."""
    from bench.rows import make_row

    ctx.torch()
    report = run(repeats=2 if ctx.quick else 15, max_clouds=2 if ctx.quick else None, threads=ctx.threads)
    res = report["ms_per_cloud"]
    size = f"k={report['k']} (32768 grid points), N={report['n_points']}"
    out = []
    for key, id, name, unit in (
        ("ours", "encoding.ours_ms", "bps_encode (search + gather), 1 worker", "ms"),
        ("ours_w2", "encoding.ours_w2_ms", "bps_encode, 2 workers", "ms"),
        ("ours_b8", "encoding.ours_b8_ms", "bps_encode, batch 8, per cloud", "ms"),
        ("bare", "encoding.ckdtree_ms", "bare cKDTree(points).query(grid)", "ms"),
        ("bare_w2", "encoding.ckdtree_w2_ms", "bare cKDTree query, workers=2", "ms"),
        ("pcu", "encoding.pcu_ms", "point_cloud_utils.k_nearest_neighbors", "ms"),
        ("cdist", "encoding.cdist_ms", "chunked torch.cdist + argmin", "ms"),
        ("ours_over_bare", "encoding.ours_over_ckdtree", "bps_encode / bare cKDTree (same input, interleaved)", "x"),
        ("ours_over_pcu", "encoding.ours_over_pcu", "bps_encode / point_cloud_utils", "x"),
    ):
        values = {c: r[key] for c, r in res.items() if key in r}
        if not values:
            continue
        cloud = max(values, key=values.get)
        out.append(make_row(id, name, values[cloud], unit, ctx.threads, repeats=report["repeats"],
                            notes=f"{size}; worst of {len(values)} clouds: {cloud}", extra={"per_cloud": values}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="few repeats (CI smoke)")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--k", type=int, default=32)
    ap.add_argument("--n", type=int, default=1024)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    report = run(args.k, args.n, 3 if args.quick else 15, threads=torch.get_num_threads())
    results = report["ms_per_cloud"]
    print(json.dumps(report, indent=2))
    cols = ["ours", "ours_w2", "ours_b8", "bare", "bare_w2", "pcu", "cdist", "ours_over_bare"]
    print(f"\n| cloud (k={args.k}, N={args.n}) | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name, row in results.items():
        print(f"| {name} | " + " | ".join(f"{row[c]:.2f}" if c in row else "-" for c in cols) + " |")
    print(f"\nms per cloud, median of {report['repeats']}; {report['machine']['cores']} cores, "
          f"torch threads {report['machine']['torch_threads']}, load {report['machine']['load_1min']}")


if __name__ == "__main__":
    main()
