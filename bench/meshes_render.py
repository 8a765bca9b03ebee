"""Throughput of `pcfi render --meshes`: views/s of textured artist-made meshes (RGB + depth + mask
+ cameras + GT samples, written), end to end through render_library.

    nice .venv/bin/python bench/meshes_render.py data_out/meshes            # 48 textured models, 12 views, 128 px, 2 workers
    .venv/bin/python bench/meshes_render.py LIB --models 16 --workers 1 --json out.json

`--keep DIR` keeps the rendered set (its source.json then names a deleted temporary library).
Picks the first `--models` models with at least one textured part, round-robin over the
library's categories (ids sorted), links them into a temporary sub-library and renders it into a
temporary folder (both deleted afterwards). Also times the stages of a few models in this
process. Prints a table and one JSON object (stdout; --json also writes it to a file).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def pick_models(manifest: dict, n: int) -> list[dict]:
    """n textured models, round-robin over categories so that cars and planes are in with the furniture."""
    by_cat: dict[str, list[dict]] = {}
    for m in sorted(manifest["models"], key=lambda m: m["id"]):
        if m.get("textured_parts", 0) > 0:
            by_cat.setdefault(m["category"] if ":" not in m["category"] else "other", []).append(m)
    picked: list[dict] = []
    depth = 0
    while len(picked) < n and any(depth < len(v) for v in by_cat.values()):
        picked += [v[depth] for _, v in sorted(by_cat.items()) if depth < len(v)]
        depth += 1
    return picked[:n]


def sub_library(library: Path, models: list[dict], folder: Path) -> Path:
    """A library folder whose manifest lists only `models`, their GLBs symlinked (nothing copied)."""
    manifest = json.loads((library / "manifest.json").read_text())
    (folder / "meshes").mkdir(parents=True)
    for m in models:
        os.symlink((library / m["file"]).resolve(), folder / m["file"])
    manifest["models"] = models
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def stage_timings(library: Path, models: list[dict], size: int) -> dict[str, float]:
    from pc_from_image.data.cameras import sample_views
    from pc_from_image.data.config import SynthConfig
    from pc_from_image.data.gt import sample_surface_points
    from pc_from_image.data.meshlib.textured import read_glb
    from pc_from_image.data.render import MeshRenderer, sample_appearance, sample_background, sample_light
    from pc_from_image.data.surface import surface_from_geometries

    cfg = SynthConfig(size=size)
    rng = np.random.default_rng(0)
    load, build, render, gt = [], [], [], []
    for m in models:
        t = time.perf_counter()
        mesh, parts, surface = surface_from_geometries(read_glb((library / m["file"]).read_bytes()))
        load.append(time.perf_counter() - t)
        t = time.perf_counter()
        r = MeshRenderer(mesh, parts, surface)
        r.cast(sample_views(cfg.camera, size, rng)[0])  # embree builds its BVH on the first cast
        build.append(time.perf_counter() - t)
        app = sample_appearance(int(parts.max()) + 1, cfg.render, rng)
        for cam in sample_views(cfg.camera, size, rng)[:3]:
            _, bg = sample_background(cfg.render, size, rng)
            t = time.perf_counter()
            r.render(cam, app, sample_light(cfg.render, rng), bg)
            render.append(time.perf_counter() - t)
        t = time.perf_counter()
        sample_surface_points(mesh, cfg.gt_points, rng, parts)
        gt.append(time.perf_counter() - t)
    ms = lambda xs: round(1000 * statistics.median(xs), 2)  # noqa: E731
    return {"load GLB + surface / model": ms(load), "BVH + first cast / model": ms(build),
            "render / view (cast+texture+shade+bg)": ms(render), "gt samples / model": ms(gt)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("library", type=Path, help="mesh library (pcfi meshes import --out)")
    ap.add_argument("--models", type=int, default=48)
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None, help="also write the JSON result here")
    ap.add_argument("--keep", type=Path, default=None, help="render into this folder and keep it (e.g. for pcfi meshes sheet)")
    args = ap.parse_args()

    from pc_from_image.data.config import SynthConfig
    from pc_from_image.data.meshlib.library import read_library
    from pc_from_image.data.meshlib.render_library import render_library

    manifest = read_library(args.library)
    models = pick_models(manifest, args.models)
    if not models:
        raise SystemExit(f"{args.library}: no textured model in the library")
    stages = stage_timings(args.library, models[:6], args.size)
    base = SynthConfig()
    cfg = SynthConfig(size=args.size, camera=dataclasses.replace(base.camera, views=args.views))
    with tempfile.TemporaryDirectory(prefix="pcfi-bench-meshes-") as tmp:
        lib = sub_library(args.library, models, Path(tmp, "lib"))
        out = args.keep if args.keep is not None else Path(tmp, "out")
        if args.keep is not None and args.keep.exists():
            raise SystemExit(f"--keep {args.keep}: exists; give a new folder (a resumed render would time nothing)")
        t = time.perf_counter()
        s = render_library(lib, out, cfg, workers=args.workers)
        wall = time.perf_counter() - t
    if s.failed:
        raise SystemExit(f"{len(s.failed)} models failed, e.g. {s.failed[0]}")
    result = {
        "bench": "meshes_render",
        "models": s.written,
        "categories": sorted({m["category"] if ":" not in m["category"] else "other" for m in models}),
        "triangles_median": int(statistics.median(m["triangles"] for m in models)),
        "views": s.views_written,
        "size": args.size,
        "workers": args.workers,
        "cpu_count": os.cpu_count(),
        "wall_s": round(wall, 2),
        "views_per_s": round(s.views_written / wall, 1),
        "stages_ms": stages,
    }
    rows = [("models (textured)", result["models"]), ("median triangles", result["triangles_median"]),
            ("views", result["views"]), ("image", f"{args.size}x{args.size}"), ("workers / cores", f"{args.workers} / {os.cpu_count()}"),
            ("wall (s, incl. process start-up, manifest)", result["wall_s"]), ("views / s", result["views_per_s"])]
    rows += [(k + " (ms, median)", v) for k, v in stages.items()]
    width = max(len(k) for k, _ in rows)
    print("\n".join(f"| {k:<{width}} | {v} |" for k, v in rows))
    text = json.dumps(result, sort_keys=True)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
