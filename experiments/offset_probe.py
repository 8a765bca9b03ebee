"""Can the image tell each view's depth offset? A ridge probe on the depth network's pool5 map.

    .venv/bin/python experiments/offset_probe.py --data data_out/mixr5s --weights runs/depth19/best.pt \
        --train-items 2000 --items 260

The offset of a view is the L1-optimal constant to add to its predicted relative depth (the median of
gt - pred over the mask, as experiments/depth_error.py). On ``--train-items`` evenly spaced views of
``--fit-split`` the probe fits a ridge regression (features standardised, intercept free, the ridge weight
picked among ``--lambdas`` on every fifth of those views) from the pool5 map, flattened (the input of
``depth.offset_head``) or averaged over its cells, to the offset. ``--fit-split`` equal to ``--split``
fits on that split's objects the scored views do not use: the network fits its train views better than
unseen ones, so their leftover offsets may differ. On ``--items`` evenly spaced views of ``--split`` it
reports the masked MAE of the prediction as it is, with the probe's offset added, with the fit views'
mean offset added, and with the true offset (the oracle), and the share of the offset's variance the
probe explains (R^2). Prints JSON, then a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def ridge_fit(x, y, lam: float):
    """Ridge regression with a free intercept: x (N, F), y (N,) float64 arrays, lam >= 0 -> (w (F,), b).

    Minimises |x w + b - y|^2 + lam |w|^2 (the intercept is not penalised): centre x and y, then solve
    (xc^T xc + lam I) w = xc^T yc, or its dual form (xc xc^T + lam I) a = yc, w = xc^T a, when N < F."""
    import numpy as np

    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or y.shape != (x.shape[0],):
        raise ValueError(f"x must be (N, F) and y (N,), got {x.shape} and {y.shape}")
    if lam < 0:
        raise ValueError(f"lam must be >= 0, got {lam}")
    mx, my = x.mean(0), y.mean()
    xc, yc = x - mx, y - my
    n, f = xc.shape
    if n < f:
        w = xc.T @ np.linalg.solve(xc @ xc.T + lam * np.eye(n), yc)
    else:
        w = np.linalg.solve(xc.T @ xc + lam * np.eye(f), xc.T @ yc)
    return w, float(my - mx @ w)


def fit_views(n: int, views: int, scored: list[int], items: int) -> list[int]:
    """``items`` evenly spaced indices among the n views of a split (``views`` per object, in object order) whose
    objects none of the ``scored`` indices belong to: a probe fitted and scored on one split sees other objects."""
    from pc_from_image.training.loop import evenly_spaced

    taken = {i // views for i in scored}
    pool = [i for i in range(n) if i // views not in taken]
    return [pool[j] for j in evenly_spaced(len(pool), items)]


def view_records(model, data: str, split: str, pick):
    """Per view: (pool5 map flattened (F,), its cell mean (C,), offset, pred (M,), gt (M,)) for the views
    ``pick(n views, views per object)`` returns, ``model`` (a loaded pipeline) in eval mode; pred and gt are
    the masked relative depths (float64 tensors)."""
    import torch

    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.training.samples import TrainingSamples

    net = model.depth_net
    dataset = SynthDataset(data, split, preload=False, n_points=1)
    samples = TrainingSamples(dataset, model.config)
    out = []
    with torch.no_grad():
        for i in pick(len(samples), dataset.views):
            item = samples[i]
            image, mask = item["image"][None], item["mask"][None]
            _, x5 = net.encoder(net._input(image, mask))
            m = item["mask"][0]
            pred = net(image, mask)[0][0, 0][m].double()
            gt = item["gt_depth_rel"][0][m].double()
            out.append((x5[0].flatten().double().numpy(), x5[0].mean((1, 2)).double().numpy(), float((gt - pred).median()), pred, gt))
    return out


def probe(train, test, features: int, lambdas: list[float]) -> dict[str, float]:
    """Fit on ``train`` records (every fifth picks the ridge weight, then all of them refit), score on ``test``:
    features 0 = the pool5 map flattened, 1 = its cell mean."""
    import numpy as np

    if len(train) < 5:
        raise ValueError(f"the probe needs at least 5 fit views (every fifth picks the ridge weight), got {len(train)}")
    x = np.stack([r[features] for r in train])
    y = np.array([r[2] for r in train])
    scale = x.std(0) + 1e-8
    x = x / scale
    # every fifth view picks the weight: the views are in category order, so a tail would be a few categories only
    hold = np.arange(len(train)) % 5 == 4
    pick = {}
    for lam in lambdas:
        w, b = ridge_fit(x[~hold], y[~hold], lam)
        pick[lam] = float(np.abs(x[hold] @ w + b - y[hold]).mean())
    lam = min(pick, key=pick.get)
    w, b = ridge_fit(x, y, lam)
    xt = np.stack([r[features] for r in test]) / scale
    yt = np.array([r[2] for r in test])
    guess = xt @ w + b
    pixels = sum(len(r[3]) for r in test)

    def mae(shift) -> float:
        return sum(float((r[3] + s - r[4]).abs().sum()) for r, s in zip(test, shift)) / pixels

    return {
        "lambda": lam,
        "mae": mae(np.zeros(len(test))),
        "mae + probe offset": mae(guess),
        "mae + fit mean offset": mae(np.full(len(test), y.mean())),
        "mae + true offset": mae(yt),
        "offset r2": float(1 - ((guess - yt) ** 2).sum() / max(((yt - yt.mean()) ** 2).sum(), 1e-12)),
        "offset std": float(yt.std()),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--weights", required=True, help="checkpoint with a depth network")
    ap.add_argument("--split", default="val", help="the split the probe is scored on")
    ap.add_argument("--fit-split", default="train",
                    help="the split the probe is fitted on; the same as --split = that split's other objects")
    ap.add_argument("--items", type=int, default=260, help="evenly spaced views of --split")
    ap.add_argument("--train-items", type=int, default=2000, help="evenly spaced --fit-split views to fit on")
    ap.add_argument("--lambdas", type=float, nargs="+", default=[1.0, 10.0, 100.0, 1e3, 1e4, 1e5])
    args = ap.parse_args(argv)
    import torch

    from pc_from_image.models.build import load_model
    from pc_from_image.training.loop import evenly_spaced

    model, _ = load_model(args.weights, torch.device("cpu"))
    model.eval()
    scored = lambda n, views: list(evenly_spaced(n, args.items))  # noqa: E731
    if args.fit_split == args.split:
        fitted = lambda n, views: fit_views(n, views, scored(n, views), args.train_items)  # noqa: E731
    else:
        fitted = lambda n, views: list(evenly_spaced(n, args.train_items))  # noqa: E731
    train = view_records(model, args.data, args.fit_split, fitted)
    test = view_records(model, args.data, args.split, scored)
    rows = {name: probe(train, test, k, args.lambdas) for k, name in enumerate(("pool5 map flattened", "pool5 cell mean"))}
    print(json.dumps({"weights": args.weights, "data": args.data, "split": args.split, "fit split": args.fit_split, "fit views": len(train),
                      "views": len(test), "probes": rows}, indent=1))
    print(f"\n{len(test)} {args.split} views, probe fitted on {len(train)} {args.fit_split} views\n")
    print("| probe input | ridge weight | MAE | + probe offset | + fit views' mean offset | + true offset | offset R^2 | offset std |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        print(f"| {name} | {r['lambda']:g} | {r['mae']:.4f} | {r['mae + probe offset']:.4f} | {r['mae + fit mean offset']:.4f} "
              f"| {r['mae + true offset']:.4f} | {r['offset r2']:.3f} | {r['offset std']:.4f} |")


if __name__ == "__main__":
    main()
