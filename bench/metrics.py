"""Benchmark of the metrics on 1024-point clouds: Chamfer, exact EMD (ours and POT's ot.emd on the
same inputs), the approximate EMD and its error against exact, voxel IoU and compare_clouds.

    .venv/bin/python bench/metrics.py [--quick] [--threads 2] [--n 1024] [--pairs 10]

Prints one JSON object, then a markdown table. Times are medians over repeats in ms per call (per
cloud pair), methods interleaved per repeat so they see the same load on shared cores.
Pairs: `random` = two independent uniform clouds in [-1, 1]^3; `structured` = two independent
surface samplings of one procedural shape (pc_from_image.data.shapes), the second one scaled by 2 %
and jittered by 0.01 (a good prediction), falling back to a deformed sphere if the shapes are absent.
Targets: CD <= 5 ms, exact EMD <= 150 ms (issue 2), exact EMD <= 100 ms (issue 7).
`python -m bench --only metrics` runs the same code (rows()) into docs/benchmarks.md.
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

from bench.machine import machine
from bench.timing import interleaved_ms
from pc_from_image.metrics.chamfer import chamfer_distance
from pc_from_image.metrics.emd import APPROX_MAX_RELATIVE_EXCESS, emd_approx, emd_exact
from pc_from_image.metrics.iou import voxel_iou
from pc_from_image.metrics.report import compare_clouds


def make_pairs(n: int, count: int, seed: int = 0) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    rng = np.random.default_rng(seed)
    random = [(rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, (n, 3))) for _ in range(count)]
    structured = []
    try:
        import trimesh

        from pc_from_image.data.shapes import CATEGORIES, generate_shape

        for i in range(count):
            mesh = generate_shape(CATEGORIES[i % len(CATEGORIES)], i // len(CATEGORIES), seed).mesh
            gt = trimesh.sample.sample_surface(mesh, n, seed=2 * i)[0]
            pred = trimesh.sample.sample_surface(mesh, n, seed=2 * i + 1)[0] * 1.02 + 0.01 * rng.normal(size=(n, 3))
            structured.append((np.asarray(pred), np.asarray(gt)))
    except Exception as exc:  # the shape generator is optional for this bench
        print(f"procedural shapes unavailable ({exc}); structured pairs are deformed spheres", file=sys.stderr)
        for _ in range(count):
            u, v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
            gt = 0.9 * u / np.linalg.norm(u, axis=1, keepdims=True)
            pred = 0.9 * np.array([1.0, 0.95, 1.05]) * v / np.linalg.norm(v, axis=1, keepdims=True)
            structured.append((pred + 0.01 * rng.normal(size=(n, 3)), gt))
    return {"random": random, "structured": structured}


def run(n: int = 1024, repeats: int = 11, n_pairs: int = 10, threads: int | None = None) -> dict:
    """The whole benchmark -> the JSON report (module docstring)."""
    pairs = make_pairs(n, n_pairs)
    try:
        import ot
    except ImportError:
        ot = None

    a, b = pairs["structured"][0]
    a32, b32 = torch.tensor(a, dtype=torch.float32)[None], torch.tensor(b, dtype=torch.float32)[None]
    a8 = torch.tensor(np.stack([p for p, _ in pairs["random"][:1] * 8]), dtype=torch.float32)
    b8 = torch.tensor(np.stack([g for _, g in pairs["random"][:1] * 8]), dtype=torch.float32)

    def cd_backward(x, y):
        x = x.clone().requires_grad_(True)
        chamfer_distance(x, y).sum().backward()

    with torch.no_grad():
        fast, _ = interleaved_ms(
            {
                "chamfer_l2": lambda: chamfer_distance(a32, b32),
                "chamfer_l1": lambda: chamfer_distance(a32, b32, squared=False),
                "iou_32": lambda: voxel_iou(a, b),
            },
            repeats,
        )
    fast["chamfer_fwd_bwd"], _ = interleaved_ms({"x": lambda: cd_backward(a32, b32)}, repeats)
    fast["chamfer_fwd_bwd"] = fast["chamfer_fwd_bwd"]["x"]
    b8_ms, _ = interleaved_ms({"x": lambda: cd_backward(a8, b8)}, repeats)
    fast["chamfer_fwd_bwd_b8_per_pair"] = b8_ms["x"] / 8

    emd_fns = {
        "emd_exact": lambda: emd_exact(a, b),
        "emd_approx": lambda: emd_approx(a32.double(), b32.double()),
        "compare_clouds": lambda: compare_clouds(a, b, protocol="object"),
    }
    w = np.full(len(a), 1.0 / len(a))
    if ot is not None:
        emd_fns["pot_ot_emd"] = lambda: float(ot.emd2(w, w, ot.dist(a, b)))  # cost matrix included, as ours
    slow, _ = interleaved_ms(emd_fns, max(3, repeats // 2))
    times = {**fast, **slow}

    agreement = {}
    if ot is not None:
        diffs = [abs(emd_exact(p, g) - ot.emd2(w, w, ot.dist(p, g))) for p, g in pairs["structured"][:3]]
        agreement["max_abs_diff_ours_vs_pot"] = float(max(diffs))

    errors = {}
    for kind, items in pairs.items():
        rel = []
        for p, g in items:
            exact = emd_exact(p, g)
            approx = float(emd_approx(torch.tensor(p)[None], torch.tensor(g)[None])[0])
            rel.append((approx - exact) / exact)
        rel = np.array(rel)
        errors[kind] = {"pairs": len(rel), "mean_rel_excess": float(rel.mean()), "max_rel_excess": float(rel.max()),
                        "min_rel_excess": float(rel.min())}
    worst = max(e["max_rel_excess"] for e in errors.values())

    report = {
        "bench": "metrics",
        "n_points": n,
        "repeats": repeats,
        "machine": machine(threads),
        "ms_per_pair": times,
        "emd_exact_agreement": agreement,
        "emd_approx_error_vs_exact": errors,
        "targets": {
            "chamfer_l2_le_5ms": times["chamfer_l2"] <= 5.0,
            "emd_exact_le_150ms": times["emd_exact"] <= 150.0,
            "emd_exact_le_100ms": times["emd_exact"] <= 100.0,
            "emd_approx_never_below_exact": min(e["min_rel_excess"] for e in errors.values()) >= -1e-12,
            "emd_approx_within_stated_bound": worst <= APPROX_MAX_RELATIVE_EXCESS,
            "stated_bound": APPROX_MAX_RELATIVE_EXCESS,
        },
    }
    return report


def rows(ctx) -> list[dict]:
    """Harness rows (bench/rows.py): ms per 1024-point pair per metric, the POT reference and the
    approximate EMD's error."""
    from bench.rows import make_row

    ctx.torch()
    report = run(repeats=3 if ctx.quick else 11, n_pairs=1 if ctx.quick else 10, threads=ctx.threads)
    t = report["ms_per_pair"]
    n = report["n_points"]
    pair = f"N={n}, structured pair (two samplings of one shape)"
    out = []
    for key, id, name, notes in (
        ("chamfer_l2", "metrics.chamfer_l2_ms", "Chamfer (squared, eq. 4), forward", pair),
        ("chamfer_l1", "metrics.chamfer_l1_ms", "Chamfer-L1 (Euclidean), forward", pair),
        ("chamfer_fwd_bwd", "metrics.chamfer_fwd_bwd_ms", "Chamfer forward + backward", pair),
        ("chamfer_fwd_bwd_b8_per_pair", "metrics.chamfer_fwd_bwd_b8_ms", "Chamfer forward + backward, batch 8, per pair", f"N={n}, random pairs"),
        ("emd_exact", "metrics.emd_exact_ms", "exact EMD (ours, bijection)", pair),
        ("pot_ot_emd", "metrics.pot_emd_ms", "POT ot.emd2 (reference, cost matrix included)", pair),
        ("emd_approx", "metrics.emd_approx_ms", "approximate EMD", pair + ", float64"),
        ("iou_32", "metrics.iou_ms", "voxel IoU at 32^3 (GAL protocol)", pair),
        ("compare_clouds", "metrics.compare_clouds_ms", "compare_clouds (every metric, object protocol)", pair),
    ):
        if key in t:
            out.append(make_row(id, name, t[key], "ms", ctx.threads, repeats=report["repeats"], notes=notes))
    if "pot_ot_emd" in t and t["pot_ot_emd"] > 0:
        agree = report["emd_exact_agreement"].get("max_abs_diff_ours_vs_pot")
        out.append(make_row("metrics.emd_exact_over_pot", "exact EMD ours / POT (same pairs, interleaved)", t["emd_exact"] / t["pot_ot_emd"], "x",
                            ctx.threads, repeats=report["repeats"], notes=f"max |ours - POT| = {agree:.2e}" if agree is not None else ""))
    errors = report["emd_approx_error_vs_exact"]
    worst = max(e["max_rel_excess"] for e in errors.values())
    bound = report["targets"]["stated_bound"]
    out.append(make_row("metrics.emd_approx_max_excess", "approximate EMD: worst excess over exact", 100 * worst, "%", ctx.threads,
                        repeats=sum(e["pairs"] for e in errors.values()), notes="pairs: " + ", ".join(f"{k} {e['pairs']}" for k, e in errors.items()) + "; "
                        "target = the bound pc_from_image.metrics.emd states", target={"op": "<=", "value": 100 * bound, "source": "metrics.emd.APPROX_MAX_RELATIVE_EXCESS"}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="few repeats and pairs (CI smoke)")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--n", type=int, default=1024, help="points per cloud")
    ap.add_argument("--pairs", type=int, default=10, help="pairs per kind for the approximate-EMD error")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    report = run(args.n, 3 if args.quick else 11, 2 if args.quick else args.pairs, threads=torch.get_num_threads())
    times, errors, repeats = report["ms_per_pair"], report["emd_approx_error_vs_exact"], report["repeats"]
    print(json.dumps(report, indent=2))
    print(f"\n| metric (N={args.n}) | ms per pair |")
    print("|---|---|")
    for name, ms in times.items():
        print(f"| {name} | {ms:.2f} |")
    print("\n| approx EMD vs exact | pairs | mean excess | max excess |")
    print("|---|---|---|---|")
    for kind, e in errors.items():
        print(f"| {kind} | {e['pairs']} | {100 * e['mean_rel_excess']:.2f} % | {100 * e['max_rel_excess']:.2f} % |")
    m = report["machine"]
    print(f"\nmedian of {repeats}; {m['cores']} cores ({m['cpu']}), torch threads {m['torch_threads']}, load {m['load_1min']}")


if __name__ == "__main__":
    main()
