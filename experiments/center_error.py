"""Error of the object centre (u_c, v_c, z_c) that depth networks predict, against simple references.

    .venv/bin/python experiments/center_error.py --data data_out/synth13 --split test --items 130 \
        --weights weights/pcfi-cpu-surface-synth13.pt --weights runs/depth-mix-prior/best.pt

On ``--items`` evenly spaced views of the split (eval mode), mean over views: |du|, |dv| the
pixel error of the centre's projection in the S x S crop, |dz/z| the relative error of its depth.
Reference rows, fitted on the same views' ground truth (so they are optimistic):
- "one constant code": u = v = S/2 and the one log-correction s (z_c = (2 fx / S) exp(s), the
  centre head's parametrisation) that fits the views best: a network that ignores the image;
- "the views' mean true depth": u = v = S/2 and one z_c for all views. The synthetic cameras sit
  at nearly one distance, but a network cannot use that: it does not see fx, and in the crop the
  object always spans the same pixels (the crop rule), so z_c = fx rho / h needs rho, the
  fraction of its bounding sphere the silhouette fills, which it must read from the shape.
Prints JSON, then a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def _views(data: str, split: str, items: int, model_cfg):
    from torch.utils.data import Subset

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.loop import evenly_spaced
    from pc_from_image.training.samples import TrainingSamples

    views = SynthDataset(data, split, preload=False, n_points=1)
    return TrainingSamples(Subset(views, evenly_spaced(len(views), items)), model_cfg)


def network_errors(weights: str, data: str, split: str, items: int) -> dict[str, float]:
    """{"du", "dv", "dz"} of one checkpoint's depth network (mean absolute, over the views)."""
    import torch
    from torch.utils.data import DataLoader

    from pc_from_image.models.build import load_model
    from pc_from_image.models.depth import center_from_code

    model, _ = load_model(weights, torch.device("cpu"))
    s = model.config.depth.input_size
    du, dv, dz = [], [], []
    with torch.inference_mode():
        for batch in DataLoader(_views(data, split, items, model.config), batch_size=10):
            _, code = model.depth_net(batch["image"], batch["mask"].float())
            c, g = center_from_code(code, batch["K"], s), batch["gt_center"]
            du += (c[:, 0] - g[:, 0]).abs().tolist()
            dv += (c[:, 1] - g[:, 1]).abs().tolist()
            dz += (c[:, 2] / g[:, 2] - 1).abs().tolist()
    return {"du": sum(du) / len(du), "dv": sum(dv) / len(dv), "dz": sum(dz) / len(dz)}


def reference_errors(data: str, split: str, items: int, size: int) -> dict[str, dict[str, float]]:
    """The two reference rows of the module docstring."""
    import numpy as np
    import torch
    from torch.utils.data import DataLoader

    from pc_from_image.config import get_preset
    from pc_from_image.models.depth import center_from_code, code_from_center

    cfg = get_preset("cpu")
    cfg.depth.input_size = size
    gt, K = [], []
    for batch in DataLoader(_views(data, split, items, cfg), batch_size=10):
        gt.append(batch["gt_center"].double())
        K.append(batch["K"].double())
    g, k = torch.cat(gt), torch.cat(K)
    half = size / 2.0
    du, dv = float((g[:, 0] - half).abs().mean()), float((g[:, 1] - half).abs().mean())
    s_best = code_from_center(g, k, size)[:, 2].median()  # the constant code with the least mean |log z error|
    code = torch.zeros_like(g)
    code[:, 2] = s_best
    z_code = center_from_code(code, k, size)[:, 2]
    z = g[:, 2].numpy()
    return {
        "crop centre, one constant code (no image)": {"du": du, "dv": dv, "dz": float((z_code / g[:, 2] - 1).abs().mean())},
        "crop centre, the views' mean true depth": {"du": du, "dv": dv, "dz": float(np.abs(z.mean() / z - 1).mean())},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--items", type=int, default=130)
    parser.add_argument("--size", type=int, default=128, help="input size S of the reference rows (the networks use their own)")
    parser.add_argument("--weights", action="append", default=[])
    args = parser.parse_args(argv)
    rows = reference_errors(args.data, args.split, args.items, args.size)
    for w in args.weights:
        rows[w] = network_errors(w, args.data, args.split, args.items)
    print(json.dumps({"data": args.data, "split": args.split, "items": args.items, "rows": rows}, indent=1))
    print("\n| centre from | mean abs du (px) | mean abs dv (px) | mean abs dz / z |")
    print("|---|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {r['du']:.2f} | {r['dv']:.2f} | {r['dz']:.4f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
