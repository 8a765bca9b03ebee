"""Where the pipeline's Chamfer error comes from: the same completion fed each mix of predicted and true inputs.

    .venv/bin/python experiments/error_budget.py --data data_out/synth13 --split test --items 130 \
        --weights weights/pcfi-cpu-surface-mix50.pt

On ``--items`` evenly spaced views (pcfi evaluate's selection, `object` protocol), one checkpoint's
completion runs from partial clouds back-projected from:

- ``pipeline``: the predicted depth and predicted centre (what `pcfi evaluate` scores);
- ``true centre u, v`` / ``true centre z``: the predicted centre with its image position / its depth replaced by the true one;
- ``true centre``: the predicted depth placed at the true centre;
- ``true centre + offset``: the same with the depth shifted by the median of (true - predicted) per view;
- ``true centre + scale, offset``: the depth mapped by the per-view least-squares scale and offset;
- ``true depth``: the true depth at the predicted centre;
- ``oracle``: true depth and centre.

Alignments use the true depth inside the mask: they are diagnostics, not something inference can do.
Also the mean error of the predicted centre in the camera frame (object units). Prints JSON, then a markdown table (CD, accuracy, completeness, all x1000).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])

VARIANTS = ("pipeline", "true centre u, v", "true centre z", "true centre", "true centre + offset", "true centre + scale, offset", "true depth", "oracle")


def align_depth(pred, gt, mask, scale: bool):
    """pred, gt: (B, 1, S, S), mask: (B, 1, S, S) bool -> pred mapped per view onto gt inside the mask:
    median offset (scale False) or least-squares scale and offset (scale True); zero outside the mask."""
    import torch

    from experiments.depth_error import aligned_depths

    out = torch.zeros_like(pred)
    for b in range(pred.shape[0]):
        m = mask[b, 0]
        if not bool(m.any()):
            continue
        shifted, fitted = aligned_depths(pred[b, 0][m].double(), gt[b, 0][m].double())
        out[b, 0][m] = (fitted if scale else shifted).to(pred.dtype)
    return out


def camera_point(center, K):
    """center: (B, 3) = (u_c, v_c, z_c), K: (B, 4) = [fx, fy, cx, cy] -> (B, 3) camera-frame point (object units)."""
    import torch

    z = center[:, 2]
    return torch.stack([(center[:, 0] - K[:, 2]) * z / K[:, 0], (center[:, 1] - K[:, 3]) * z / K[:, 1], z], dim=1)


def budget(weights: str, data: str, split: str, items: int) -> dict[str, dict[str, float]]:
    """{variant: {"cd", "accuracy", "completeness"}} for one checkpoint."""
    import torch
    from torch.utils.data import DataLoader, Subset

    from experiments.chamfer_split import directions
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.geometry.projection import backproject_object
    from pc_from_image.metrics.normalize import normalize_pair
    from pc_from_image.models.depth import center_from_code
    from pc_from_image.training.batches import evenly_spaced
    from pc_from_image.training.checkpoint import load_model
    from pc_from_image.training.samples import TrainingSamples

    model, _ = load_model(weights, torch.device("cpu"))
    model.eval()
    views = SynthDataset(data, split, preload=False, n_points=16384)
    loader = DataLoader(TrainingSamples(Subset(views, evenly_spaced(len(views), items)), model.config), batch_size=8, shuffle=False)
    sums = {v: {"accuracy": [], "completeness": []} for v in VARIANTS}
    centre_err: list[np.ndarray] = []
    torch.manual_seed(0)
    with torch.inference_mode():
        for batch in loader:
            mask = batch["mask"] > 0.5
            depth, code = model.depth_net(batch["image"], batch["mask"])
            c_pred = center_from_code(code, batch["K"].to(depth.dtype), model.config.depth.input_size, model.config.depth.center_depth_fit)
            c_true, d_true = batch["gt_center"], batch["gt_depth_rel"]
            centre_err.append((camera_point(c_pred, batch["K"]) - camera_point(c_true, batch["K"])).numpy())
            inputs = {
                "pipeline": (depth, c_pred),
                "true centre u, v": (depth, torch.cat([c_true[:, :2], c_pred[:, 2:]], dim=1)),
                "true centre z": (depth, torch.cat([c_pred[:, :2], c_true[:, 2:]], dim=1)),
                "true centre": (depth, c_true),
                "true centre + offset": (align_depth(depth, d_true, mask, scale=False), c_true),
                "true centre + scale, offset": (align_depth(depth, d_true, mask, scale=True), c_true),
                "true depth": (d_true, c_pred),
                "oracle": (d_true, c_true),
            }
            for name, (d, c) in inputs.items():
                partial, valid = backproject_object(d[:, 0], mask[:, 0], batch["K"], c)
                points = model.complete(partial, valid)["points"]
                for p_raw, g_raw in zip(points.float().numpy().astype(np.float64), batch["gt_points"].numpy().astype(np.float64)):
                    p, g = normalize_pair(p_raw, g_raw, "object")
                    d_p, d_g = directions(p, g)
                    sums[name]["accuracy"].append(d_p.mean())
                    sums[name]["completeness"].append(d_g.mean())
    rows = {}
    for name, s in sums.items():
        a, c = float(np.mean(s["accuracy"])), float(np.mean(s["completeness"]))
        rows[name] = {"views": len(s["accuracy"]), "cd": a + c, "accuracy": a, "completeness": c}
    err = np.concatenate(centre_err)
    rows["centre error"] = {"mean_abs_xyz": np.abs(err).mean(axis=0).tolist(), "mean_norm": float(np.linalg.norm(err, axis=1).mean())}
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--items", type=int, default=130, help="evenly spaced views")
    ap.add_argument("--weights", required=True, help="depth-intermediation checkpoint")
    args = ap.parse_args()
    rows = budget(args.weights, args.data, args.split, args.items)
    print(json.dumps(rows, indent=1))
    print("\n| inputs of the completion | CD x1000 | accuracy x1000 | completeness x1000 |\n|---|---:|---:|---:|")
    for name, r in rows.items():
        if name == "centre error":
            continue
        print(f"| {name} | {r['cd'] * 1000:.3f} | {r['accuracy'] * 1000:.3f} | {r['completeness'] * 1000:.3f} |")


if __name__ == "__main__":
    main()
