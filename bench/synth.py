"""Throughput of `pcfi synth`: views/s (RGB + depth + mask + cameras + GT, written) and MB / 1000 views.

    .venv/bin/python bench/synth.py                 # 13 categories x 4 objects x 12 views, 128 px, 2 workers
    .venv/bin/python bench/synth.py --objects 8 --size 224 --workers 1

Also times the stages of one object in this process (ray cast, full render of a view, GT
samples, encoding). Writes into a temporary folder that is deleted afterwards.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def stage_timings(size: int, repeats: int = 3) -> dict[str, float]:
    from pc_from_image.data.cameras import sample_views
    from pc_from_image.data.config import SynthConfig
    from pc_from_image.data.format import encode_object
    from pc_from_image.data.gt import sample_surface_points
    from pc_from_image.data.render import MeshRenderer, sample_appearance, sample_background, sample_light
    from pc_from_image.data.shapes import CATEGORIES, generate_shape
    from pc_from_image.data.synth import render_object

    cfg = SynthConfig(size=size)
    rng = np.random.default_rng(0)
    cast, render, shape_t, gt, encode = [], [], [], [], []
    for i, cat in enumerate(CATEGORIES):
        t = time.perf_counter()
        shape = generate_shape(cat, i, 0)
        shape_t.append(time.perf_counter() - t)
        r = MeshRenderer(shape.mesh, shape.part_ids)
        app = sample_appearance(len(shape.part_names), cfg.render, rng)
        for cam in sample_views(cfg.camera, size, rng)[:repeats]:
            t = time.perf_counter()
            r.cast(cam)
            cast.append(time.perf_counter() - t)
            _, bg = sample_background(cfg.render, size, rng)
            t = time.perf_counter()
            r.render(cam, app, sample_light(cfg.render, rng), bg)
            render.append(time.perf_counter() - t)
        t = time.perf_counter()
        sample_surface_points(shape.mesh, cfg.gt_points, rng, shape.part_ids)
        gt.append(time.perf_counter() - t)
        rec = render_object(cat, i, cfg)
        t = time.perf_counter()
        encode_object(rec, cfg.compress_level)
        encode.append(time.perf_counter() - t)
    ms = lambda xs: 1000 * statistics.median(xs)  # noqa: E731
    return {"shape": ms(shape_t), "ray cast / view": ms(cast), "render / view (cast+shade+bg)": ms(render),
            "gt samples / object": ms(gt), "encode / object": ms(encode)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", type=int, default=4, help="objects per category")
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    from pc_from_image.data.config import SynthConfig
    from pc_from_image.data.synth import synthesize

    base = SynthConfig()
    cfg = SynthConfig(seed=args.seed, size=args.size, objects_per_category=args.objects,
                      camera=dataclasses.replace(base.camera, views=args.views))
    for name, value in stage_timings(args.size).items():
        print(f"{name:32s} {value:8.2f} ms")
    with tempfile.TemporaryDirectory(prefix="pcfi-bench-synth-") as tmp:
        t = time.perf_counter()
        s = synthesize(Path(tmp), cfg, workers=args.workers)
        wall = time.perf_counter() - t
        if s.failed:
            raise SystemExit(f"{len(s.failed)} objects failed, e.g. {s.failed[0]}")
        print(f"synth {s.written} objects x {args.views} views at {args.size}^2, {args.workers} workers: "
              f"{s.views_written / wall:.1f} views/s (wall {wall:.1f} s, incl. process start-up and manifest)")
        print(f"size on disk: {s.bytes_written / 1e6:.1f} MB = {s.mb_per_1000_views:.1f} MB per 1000 views")


if __name__ == "__main__":
    main()
