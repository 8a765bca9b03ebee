"""The centre-depth calibration with and without z_c tied to the focal length, on held-out views.

    .venv/bin/python experiments/calibration_fits.py --weights weights/pcfi-cpu-surface-mix50.pt \
        --fit-data data_out/mixf12 --items 520 --test synth13=data_out/synth13 --test real=data_out/real-meshes

`pcfi calibrate`'s fit, log z_c = a log z_head + b log(2 fx / S) + c, lets z_c scale as fx^(a + b), so a
wrong focal length distorts the partial cloud (docs/results.md §15). Held to a + b = 1 it stays
proportional to fx (a wrong focal length only moves the object along its ray): log z_c - log(2 fx / S) =
a (log z_head - log(2 fx / S)) + c. Both are fitted on ``--items`` evenly spaced views of ``--fit-data``'s
``--fit-split`` (val); every row is the mean |z_c / true - 1| on the fit's views and on 130 test views of each
``--test`` set, for the head alone, the checkpoint's stored fit, both new fits and a constant z_c = 3
radii. Prints JSON, then a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def fit_focal_proportional(head: np.ndarray, focal: np.ndarray, true: np.ndarray) -> tuple[float, float, float]:
    """(a, 1 - a, c) minimising sum (a (head - focal) + c - (true - focal))^2; each argument (V,) logs
    as in training.calibration.CenterDepthLogs. Raises ValueError for under 2 views or no spread."""
    x, y = np.asarray(head, np.float64) - focal, np.asarray(true, np.float64) - focal
    if x.shape[0] < 2 or not x.std() > 1e-12:
        raise ValueError(f"need >= 2 views whose head depth varies against 2 fx / S, got {x.shape[0]}")
    a, c = np.linalg.lstsq(np.stack([x, np.ones_like(x)], axis=1), y, rcond=None)[0]
    return float(a), float(1.0 - a), float(c)


def rows(weights: str, fit_data: str, items: int, tests: dict[str, str], test_items: int = 130, fit_split: str = "val") -> dict:
    import torch

    from pc_from_image.models.build import load_model
    from pc_from_image.models.depth import IDENTITY_FIT
    from pc_from_image.training.calibration import fit_center_depth, relative_depth_error, split_logs

    model, _ = load_model(weights, torch.device("cpu"))
    fit_logs = split_logs(model, fit_data, fit_split, items)
    fits = {
        "head alone": IDENTITY_FIT,
        "stored fit": tuple(model.config.depth.center_depth_fit),
        "new fit (pcfi calibrate)": fit_center_depth(fit_logs),
        "new fit, a + b = 1": fit_focal_proportional(fit_logs.head, fit_logs.focal, fit_logs.true),
        "constant z_c = 3": (0.0, 0.0, float(np.log(3.0))),
    }
    sets = {f"{fit_data} {fit_split} ({fit_logs.head.shape[0]})": fit_logs}
    sets.update({f"{name} test": split_logs(model, path, "test", test_items) for name, path in tests.items()})
    return {"fits": {k: list(v) for k, v in fits.items()},
            "errors": {s: {k: relative_depth_error(logs, f) for k, f in fits.items()} for s, logs in sets.items()}}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--fit-data", required=True, help="rendered set the fits are made on (its --fit-split)")
    ap.add_argument("--items", type=int, default=520)
    ap.add_argument("--fit-split", default="val", help="split the fits are made on (not train: the head has memorised it)")
    ap.add_argument("--test", action="append", default=[], help="NAME=DIR: a rendered set scored on its test split")
    ap.add_argument("--test-items", type=int, default=130)
    args = ap.parse_args(argv)
    tests = dict(t.split("=", 1) for t in args.test)
    out = rows(args.weights, args.fit_data, args.items, tests, args.test_items, args.fit_split)
    print(json.dumps(out, indent=1))
    names = list(out["fits"])
    print("\n| mean abs(z_c / true - 1) | " + " | ".join(names) + " |\n|---|" + "---:|" * len(names))
    for s, errs in out["errors"].items():
        print(f"| {s} | " + " | ".join(f"{errs[n]:.4f}" for n in names) + " |")
    print("\nfits (a, b, c): " + "; ".join(f"{n} ({', '.join(f'{v:.4f}' for v in f)})" for n, f in out["fits"].items()))


if __name__ == "__main__":
    main()
