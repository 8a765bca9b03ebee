"""A/B of the grid encoding's nearest search on real partial clouds: scipy's cKDTree against
point-cloud-utils' nanoflann (what encoding/bps.py uses), interleaved, same thread count.

The clouds are the shipped model's back-projected depth maps of the example photos. Prints one
line per setting: median ms per cloud for each, the share of identical indices, and the largest
excess squared distance of nanoflann's choice over cKDTree's (0 = never farther).

    .venv/bin/python bench/search_partial_clouds.py [THREADS]
"""
# ruff: noqa: E402  (the repository root goes on sys.path before the bench imports)

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
import point_cloud_utils as pcu
import torch
from scipy.spatial import cKDTree

from bench.forward import example_batch
from bench.machine import REPO
from pc_from_image.encoding.bps import _grid_np
from pc_from_image.inference.weights import SHIPPED_WEIGHTS
from pc_from_image.training.checkpoint import load_model


def main() -> None:
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    torch.set_num_threads(threads)
    model, _ = load_model(REPO / SHIPPED_WEIGHTS)
    model.for_inference()
    image, mask, K, _ = example_batch(model.config, 6)
    with torch.inference_mode():
        out = model(image, mask, K)
    grid = _grid_np(32)
    grid32 = grid.astype(np.float32)
    clouds = [np.ascontiguousarray(out["partial"][b][out["partial_valid"][b]].numpy()) for b in range(image.shape[0])]
    t_kd, t_nf, agree, excess = [], [], [], 0.0
    for _ in range(5):
        for c in clouds:
            t = time.perf_counter()
            _, i_kd = cKDTree(c, leafsize=32, balanced_tree=False).query(grid, workers=threads)
            t_kd.append(time.perf_counter() - t)
            t = time.perf_counter()
            _, i_nf = pcu.k_nearest_neighbors(grid32, c, 1, num_threads=0 if threads <= 1 else threads)
            t_nf.append(time.perf_counter() - t)
            i_nf = np.asarray(i_nf).reshape(-1)
            agree.append(float((i_kd == i_nf).mean()))
            d_kd = ((c[i_kd].astype(np.float64) - grid) ** 2).sum(1)
            d_nf = ((c[i_nf].astype(np.float64) - grid) ** 2).sum(1)
            excess = max(excess, float((d_nf - d_kd).max()))
    print(f"clouds: {[c.shape[0] for c in clouds]} points; threads {threads}")
    print(f"cKDTree {statistics.median(t_kd) * 1e3:.1f} ms, nanoflann {statistics.median(t_nf) * 1e3:.1f} ms per cloud; "
          f"identical indices {min(agree):.6f} (worst cloud); max excess squared distance {excess:.3g}")


if __name__ == "__main__":
    main()
