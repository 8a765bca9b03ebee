"""Where in the image a depth network's relative-depth error is: silhouette edge, self-occlusion edges, interior.

    .venv/bin/python experiments/depth_where.py --data data_out/mixr5s --items 260 --split val \
        --weights runs/depth19/best.pt --figure docs/images/depth_where.png

On ``--items`` evenly spaced views (eval mode), every masked pixel falls in one bucket, tested in order:
"silhouette edge" (within ``--edge`` pixels of the silhouette, by OpenCV's distance transform), "depth
edge" (the true relative depth spans more than ``--jump`` radii over its 3x3 masked neighbourhood: a
self-occlusion), "interior" (the rest). Per bucket: the share of pixels, MAE (radii), the share of the
summed error, and the shape error (each view's medians aligned, as experiments/depth_error.py). Then
the MAE per category. ``--figure`` draws ``--show`` of the views, evenly spaced: image, true depth, prediction, |error|.
Prints JSON, then markdown tables.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])

BUCKETS = ("silhouette edge", "depth edge", "interior")


def pixel_buckets(mask, gt, edge: float, jump: float):
    """Bucket index (0, 1, 2 = BUCKETS) of every pixel of one view: mask (S, S) bool, gt (S, S) float
    tensors -> (S, S) int64 tensor (-1 outside the mask)."""
    import cv2
    import numpy as np
    import torch
    import torch.nn.functional as F

    dist = cv2.distanceTransform(np.pad(mask.numpy().astype(np.uint8), 1), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    big = torch.tensor(1e3, dtype=gt.dtype)
    hi = F.max_pool2d(torch.where(mask, gt, -big)[None, None], 3, 1, 1)[0, 0]
    lo = -F.max_pool2d(torch.where(mask, -gt, -big)[None, None], 3, 1, 1)[0, 0]
    out = torch.full(mask.shape, 2, dtype=torch.int64)
    out[(hi - lo) > jump] = 1
    out[torch.from_numpy(dist) <= edge] = 0
    out[~mask] = -1
    return out


def depth_where(weights: str, data: str, split: str, items: int, edge: float, jump: float, keep: int):
    """Per-bucket and per-category sums over the views, and the maps of ``keep`` of them (evenly spaced) for the figure."""
    import torch

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.models.build import load_model
    from pc_from_image.training.loop import evenly_spaced
    from pc_from_image.training.samples import TrainingSamples

    model, _ = load_model(weights, torch.device("cpu"))
    model.eval()
    cfg = model.config
    dataset = SynthDataset(data, split, preload=False, n_points=1)
    samples = TrainingSamples(dataset, cfg)
    names = dataset.category_names
    stats = {b: {"pixels": 0, "abs": 0.0, "shape": 0.0} for b in BUCKETS}
    per_cat: dict[str, list[float]] = {}
    shown = []
    picked = evenly_spaced(len(samples), items)
    show = {picked[j] for j in evenly_spaced(len(picked), keep)} if keep else set()
    with torch.no_grad():
        for i in picked:
            item = samples[i]
            m = item["mask"][0]
            gt = item["gt_depth_rel"][0]
            pred = model.depth_net(item["image"][None], item["mask"][None])[0][0, 0]
            err = (pred - gt).abs()
            serr = ((pred - pred[m].median()) - (gt - gt[m].median())).abs()
            bucket = pixel_buckets(m, gt, edge, jump)
            for k, b in enumerate(BUCKETS):
                sel = bucket == k
                stats[b]["pixels"] += int(sel.sum())
                stats[b]["abs"] += float(err[sel].double().sum())
                stats[b]["shape"] += float(serr[sel].double().sum())
            cat = int(item["category"])
            name = names[cat]
            acc = per_cat.setdefault(name, [0.0, 0])
            acc[0] += float(err[m].double().sum())
            acc[1] += int(m.sum())
            if i in show:
                shown.append((item["image"], m, gt, pred, err))
    total_px = sum(s["pixels"] for s in stats.values())
    total_abs = sum(s["abs"] for s in stats.values())
    rows = {
        b: {
            "pixel_share": s["pixels"] / max(total_px, 1),
            "mae": s["abs"] / max(s["pixels"], 1),
            "error_share": s["abs"] / max(total_abs, 1e-12),
            "shape": s["shape"] / max(s["pixels"], 1),
        }
        for b, s in stats.items()
    }
    rows["all"] = {"pixel_share": 1.0, "mae": total_abs / max(total_px, 1), "error_share": 1.0,
                   "shape": sum(s["shape"] for s in stats.values()) / max(total_px, 1)}
    cats = {c: v[0] / max(v[1], 1) for c, v in sorted(per_cat.items())}
    return rows, cats, shown, cfg


def draw(shown, cfg, path: str) -> None:
    """One row per view: the image, the true relative depth, the prediction, |error| (radii)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    mean = np.array(cfg.depth.mean).reshape(3, 1, 1)
    std = np.array(cfg.depth.std).reshape(3, 1, 1)
    fig, axes = plt.subplots(len(shown), 4, figsize=(8, 2 * len(shown)), squeeze=False)
    for row, (image, m, gt, pred, err) in zip(axes, shown):
        rgb = np.clip(image.numpy() * std + mean, 0, 1).transpose(1, 2, 0)
        mm = m.numpy()
        lo, hi = float(gt[m].min()), float(gt[m].max())
        panels = [(rgb, None, "image"), (np.where(mm, gt.numpy(), np.nan), (lo, hi), "true"),
                  (np.where(mm, pred.numpy(), np.nan), (lo, hi), "predicted"),
                  (np.where(mm, err.numpy(), np.nan), (0.0, 0.3), f"|error|, mean {float(err[m].mean()):.3f}")]
        for ax, (img, rng, title) in zip(row, panels):
            if rng is None:
                ax.imshow(img)
            else:
                ax.imshow(img, vmin=rng[0], vmax=rng[1], cmap="magma" if title.startswith("|") else "viridis")
            ax.set_title(title, fontsize=7)
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--items", type=int, default=260, help="evenly spaced views (0 = all)")
    ap.add_argument("--weights", required=True, help="checkpoint with a depth network")
    ap.add_argument("--edge", type=float, default=1.5, help="silhouette-edge band, pixels")
    ap.add_argument("--jump", type=float, default=0.1, help="depth edge: the 3x3 range of true depth above this (radii)")
    ap.add_argument("--figure", default=None, help="PNG of --show of the views, evenly spaced")
    ap.add_argument("--show", type=int, default=6)
    args = ap.parse_args()
    rows, cats, shown, cfg = depth_where(args.weights, args.data, args.split, args.items, args.edge, args.jump,
                                         args.show if args.figure else 0)
    print(json.dumps({"buckets": rows, "categories": cats}, indent=1))
    print(f"\n{args.weights} on {args.data} {args.split}, {args.items} views; silhouette edge <= {args.edge} px, "
          f"depth edge: 3x3 range > {args.jump} radii\n")
    print("| pixels | share of pixels | MAE | share of the error | shape error |\n|---|---:|---:|---:|---:|")
    for b, r in rows.items():
        print(f"| {b} | {r['pixel_share']:.3f} | {r['mae']:.4f} | {r['error_share']:.3f} | {r['shape']:.4f} |")
    print("\n| category | MAE |\n|---|---:|")
    for c, v in cats.items():
        print(f"| {c} | {v:.4f} |")
    if args.figure:
        draw(shown, cfg, args.figure)


if __name__ == "__main__":
    main()
