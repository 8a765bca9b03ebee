"""Relative-depth error of depth networks, split into the offset and the shape of the visible surface.

    .venv/bin/python experiments/depth_error.py --data data_out/synth13 --items 260 \
        --weights weights/pcfi-cpu-surface-mix50.pt --weights runs/depth-q25/best.pt

On ``--items`` evenly spaced views of the split (default val, eval mode), pooled over all masked
pixels: MAE = mean |pred - gt| of the relative depth (radii); shape = the same after subtracting
each view's median from the prediction and from the ground truth (what is left once the offset
along the ray is right); offset = after the best offset per view (the median of gt - pred, the L1
optimum); scale+offset = after the least-squares scale and offset per view (what a scale- and
shift-invariant target would leave); the first row is a plane at each view's true median (the reference a
depth network has to beat). Prints JSON, then a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def aligned_depths(pred, gt):
    """One view's prediction mapped onto gt: pred, gt (M,) float64 tensors -> (pred + the best offset (the
    median of gt - pred), the least-squares scale and offset of pred), each (M,)."""
    import torch

    A = torch.stack([pred, torch.ones_like(pred)], dim=1)
    return pred + (gt - pred).median(), (A @ torch.linalg.lstsq(A, gt[:, None]).solution)[:, 0]


def aligned_errors(pred, gt) -> tuple[float, float]:
    """Summed |error| of one view after the best offset and after the least-squares scale and offset
    (``aligned_depths``): pred, gt (M,) float64 tensors -> (offset sum, scale+offset sum)."""
    shifted, fitted = aligned_depths(pred, gt)
    return float((shifted - gt).abs().sum()), float((fitted - gt).abs().sum())


def depth_errors(weights: str | None, data: str, split: str, items: int) -> dict[str, float]:
    """{"mae", "shape", "offset", "scale_offset"} pooled over the picked views; weights None = the median flat plane."""
    import torch

    from pc_from_image.config import get_preset
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.models.build import load_model
    from pc_from_image.training.loop import evenly_spaced
    from pc_from_image.training.samples import TrainingSamples

    model = None
    cfg = get_preset("cpu")
    if weights is not None:
        model, _ = load_model(weights, torch.device("cpu"))
        model.eval()
        cfg = model.config
    samples = TrainingSamples(SynthDataset(data, split, preload=False, n_points=1), cfg)
    mae = shape = offset = scale_offset = 0.0
    count = 0
    with torch.no_grad():
        for i in evenly_spaced(len(samples), items):
            item = samples[i]
            m = item["mask"][0]
            gt = item["gt_depth_rel"][0][m].double()
            if model is None:
                pred = torch.full_like(gt, float(gt.median()))
            else:
                pred = model.depth_net(item["image"][None], item["mask"][None])[0][0, 0][m].double()
            mae += float((pred - gt).abs().sum())
            shape += float(((pred - pred.median()) - (gt - gt.median())).abs().sum())
            o, so = aligned_errors(pred, gt)
            offset += o
            scale_offset += so
            count += int(m.sum())
    n = max(count, 1)
    return {"mae": mae / n, "shape": shape / n, "offset": offset / n, "scale_offset": scale_offset / n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="val")
    ap.add_argument("--items", type=int, default=260, help="evenly spaced views (0 = all)")
    ap.add_argument("--weights", action="append", default=[], help="checkpoint with a depth network (repeat)")
    args = ap.parse_args()
    rows = {"median flat plane": depth_errors(None, args.data, args.split, args.items)}
    for w in args.weights:
        rows[w] = depth_errors(w, args.data, args.split, args.items)
    print(json.dumps(rows, indent=1))
    print("\n| depth | MAE | shape error (medians aligned) | best offset | least-squares scale + offset |\n|---|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {r['mae']:.4f} | {r['shape']:.4f} | {r['offset']:.4f} | {r['scale_offset']:.4f} |")


if __name__ == "__main__":
    main()
