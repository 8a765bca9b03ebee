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
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pc_from_image.encoding.bps import bps_encode, grid_points  # noqa: E402


def machine(threads: int) -> dict:
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"cpu": model, "cores": os.cpu_count(), "torch_threads": threads, "load_1min": load,
            "torch": torch.__version__, "numpy": np.__version__}


def interleaved_ms(fns: dict, repeats: int) -> tuple[dict, list[dict]]:
    """Time every fn once per repeat in a rotating order, so all methods see the same machine load
    (the cores are shared). -> (median ms per name, per-repeat ms dicts)."""
    names = list(fns)
    for fn in fns.values():
        fn()  # warm-up
    rows = []
    for r in range(repeats):
        row = {}
        for name in names[r % len(names):] + names[: r % len(names)]:
            t = time.perf_counter()
            fns[name]()
            row[name] = (time.perf_counter() - t) * 1e3
        rows.append(row)
    return {n: float(np.median([row[n] for row in rows])) for n in names}, rows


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="few repeats (CI smoke)")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--k", type=int, default=32)
    ap.add_argument("--n", type=int, default=1024)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    repeats = 3 if args.quick else 15
    grid = grid_points(args.k, dtype=torch.float64).numpy()
    grid32 = np.ascontiguousarray(grid.astype(np.float32))
    try:
        import point_cloud_utils as pcu
    except ImportError:
        pcu = None

    results = {}
    for name, pts in clouds(args.n, np.random.default_rng(0)).items():
        pts = np.ascontiguousarray(pts)
        pts32 = np.ascontiguousarray(pts.astype(np.float32))
        t32 = torch.from_numpy(pts32)[None]
        batch = t32.expand(8, -1, -1).contiguous()

        # Same answer as the bare query (distances; indices can differ only on exact ties).
        delta = bps_encode(t32, args.k)
        d_bare, _ = cKDTree(pts32).query(grid)
        assert np.allclose(delta.double().norm(dim=-1)[0].numpy(), d_bare, atol=1e-6), name

        def cdist_chunked():
            g = torch.from_numpy(grid32)
            with torch.no_grad():
                return torch.cat([torch.cdist(g[i : i + 8192], t32[0]).argmin(1) for i in range(0, len(g), 8192)])

        fns = {
            "ours": lambda: bps_encode(t32, args.k),
            "ours_w2": lambda: bps_encode(t32, args.k, workers=2),
            "bare": lambda: cKDTree(pts).query(grid),
            "bare_w2": lambda: cKDTree(pts).query(grid, workers=2),
        }
        if pcu is not None:
            fns["pcu"] = lambda: pcu.k_nearest_neighbors(grid32, pts32, 1)
        row, per_repeat = interleaved_ms(fns, repeats)
        row["ours_over_bare"] = float(np.median([r["ours"] / r["bare"] for r in per_repeat]))
        slow, _ = interleaved_ms(
            {"ours_b8": lambda: bps_encode(batch, args.k), "cdist": cdist_chunked}, max(1, repeats // 5)
        )
        row["ours_b8"] = slow["ours_b8"] / 8
        row["cdist"] = slow["cdist"]
        results[name] = row

    worst = max(r["ours"] for r in results.values())
    worst_ratio = max(r["ours_over_bare"] for r in results.values())
    over_25 = [n for n, r in results.items() if r["ours"] > 25.0]
    report = {
        "bench": "encoding",
        "k": args.k,
        "n_points": args.n,
        "repeats": repeats,
        "machine": machine(torch.get_num_threads()),
        "ms_per_cloud": results,
        "targets": {
            "ours_ms_max": worst,
            "ours_le_25ms": worst <= 25.0,
            "clouds_over_25ms": over_25,
            "ours_over_bare_max": worst_ratio,
            "ours_le_1.3x_bare": worst_ratio <= 1.3,
        },
    }
    print(json.dumps(report, indent=2))
    cols = ["ours", "ours_w2", "ours_b8", "bare", "bare_w2", "pcu", "cdist", "ours_over_bare"]
    print(f"\n| cloud (k={args.k}, N={args.n}) | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name, row in results.items():
        print(f"| {name} | " + " | ".join(f"{row[c]:.2f}" if c in row else "-" for c in cols) + " |")
    print(f"\nms per cloud, median of {repeats}; {report['machine']['cores']} cores, "
          f"torch threads {report['machine']['torch_threads']}, load {report['machine']['load_1min']}")


if __name__ == "__main__":
    main()
