"""The Chamfer distance of predicted clouds split into its two directions, and what pruning stray points does.

    .venv/bin/python experiments/chamfer_split.py --data data_out/synth13 --split test --items 130 \
        --weights weights/pcfi-cpu-surface-mix50.pt --weights weights/psgn-cpu-synth13.pt

On ``--items`` evenly spaced views (pcfi evaluate's selection and `object` protocol), per view:
accuracy = mean over predicted points of the squared distance to the nearest GT point, completeness =
mean over GT points of the squared distance to the nearest predicted point (CD = their sum, paper
eq. 4), and the share of the accuracy term that the worst 10 % of predicted points carry. Then the
same CD after a GT-free statistical outlier pruning of the prediction: the fraction q of points with
the largest mean distance to their k nearest predicted neighbours are replaced by copies of randomly
drawn kept points (the cloud keeps its size). ``--oracle W`` adds W's completion fed the true partial
cloud and centre. Prints JSON, then a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])

PRUNE_FRACTIONS = (0.05, 0.1, 0.2)


def directions(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """pred: (N, 3), gt: (M, 3) -> (d_pred (N,), d_gt (M,)) squared nearest-neighbour distances."""
    from scipy.spatial import cKDTree

    d_pred, _ = cKDTree(gt).query(pred)
    d_gt, _ = cKDTree(pred).query(gt)
    return d_pred**2, d_gt**2


def prune(pred: np.ndarray, fraction: float, k: int = 8, seed: int = 0) -> np.ndarray:
    """pred: (N, 3) -> (N, 3): the ceil(fraction N) points farthest from their k neighbours replaced by
    copies of kept points drawn at random (seeded)."""
    from scipy.spatial import cKDTree

    n = pred.shape[0]
    drop = int(np.ceil(fraction * n))
    if drop == 0:
        return pred
    dist, _ = cKDTree(pred).query(pred, k=k + 1)
    score = dist[:, 1:].mean(axis=1)
    order = np.argsort(score)
    keep, gone = order[: n - drop], order[n - drop :]
    out = pred.copy()
    out[gone] = pred[np.random.default_rng(seed).choice(keep, size=drop)]
    return out


def split_rows(weights: str, data: str, split: str, items: int, oracle: bool = False) -> dict[str, float]:
    """One checkpoint's row; oracle: the completion fed the GT partial cloud and centre (pcfi evaluate --depth-source gt)."""
    import torch
    from torch.utils.data import DataLoader, Subset

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.evaluation.evaluate import _eval_forward
    from pc_from_image.metrics.normalize import normalize_pair
    from pc_from_image.training.batches import evenly_spaced
    from pc_from_image.training.checkpoint import load_model
    from pc_from_image.training.samples import TrainingSamples
    from pc_from_image.training.stages import StageForward

    model, ckpt = load_model(weights, torch.device("cpu"))
    forward = (StageForward(model, "completion") if oracle else StageForward(model, ckpt["stage"], _eval_forward(ckpt))).eval()
    views = SynthDataset(data, split, preload=False, n_points=16384)
    indices = evenly_spaced(len(views), items)
    loader = DataLoader(TrainingSamples(Subset(views, indices), model.config), batch_size=8, shuffle=False)
    acc, comp, worst, pruned = [], [], [], {q: [] for q in PRUNE_FRACTIONS}
    torch.manual_seed(0)
    with torch.inference_mode():
        for batch in loader:
            out = forward(batch)
            for p_raw, g_raw in zip(out["points"].float().numpy().astype(np.float64), batch["gt_points"].numpy().astype(np.float64)):
                p, g = normalize_pair(p_raw, g_raw, "object")
                d_p, d_g = directions(p, g)
                acc.append(d_p.mean())
                comp.append(d_g.mean())
                top = np.sort(d_p)[-max(1, len(d_p) // 10):]
                worst.append(top.sum() / max(d_p.sum(), 1e-12))
                for q in PRUNE_FRACTIONS:
                    a, b = directions(prune(p, q), g)
                    pruned[q].append(a.mean() + b.mean())
    row = {"views": len(acc), "cd": float(np.mean(acc) + np.mean(comp)), "accuracy": float(np.mean(acc)),
           "completeness": float(np.mean(comp)), "worst10_share": float(np.mean(worst))}
    row.update({f"cd_pruned_{q:g}": float(np.mean(v)) for q, v in pruned.items()})
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--items", type=int, default=130, help="evenly spaced views")
    ap.add_argument("--weights", action="append", default=[], help="checkpoint (repeat)")
    ap.add_argument("--oracle", action="append", default=[], help="depth-intermediation checkpoint, also run from the GT partial cloud (repeat)")
    args = ap.parse_args()
    rows = {w: split_rows(w, args.data, args.split, args.items) for w in args.weights}
    rows.update({f"{w} (GT depth and centre)": split_rows(w, args.data, args.split, args.items, oracle=True) for w in args.oracle})
    print(json.dumps(rows, indent=1))
    cols = ["cd", "accuracy", "completeness", "worst10_share"] + [f"cd_pruned_{q:g}" for q in PRUNE_FRACTIONS]
    print("\n| weights | CD x1000 | accuracy x1000 | completeness x1000 | worst 10 % share of accuracy | "
          + " | ".join(f"CD x1000, {q:g} pruned" for q in PRUNE_FRACTIONS) + " |")
    print("|---|" + "---:|" * len(cols))
    for name, r in rows.items():
        cells = [f"{r[c] * (1 if c == 'worst10_share' else 1000):.3f}" for c in cols]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
