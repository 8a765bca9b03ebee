"""Procedural data set generation: shapes -> renders + GT samples -> object files + manifest.

Every object is a pure function of (config, category, index): its shape comes from
`generate_shape(category, index, seed)` and its cameras, material, lights, backgrounds and GT
samples from independent streams of one SeedSequence(seed, crc32(category), index), so the
result does not depend on the number of workers or on the order they finish in. Finished
objects are skipped on a re-run (files appear atomically, so a file present is complete).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import platform
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pc_from_image import __version__
from pc_from_image.data.cameras import ViewCamera, crop_to_object, sample_views
from pc_from_image.data.config import SPLITS, SynthConfig
from pc_from_image.data.format import (
    FORMAT_NAME,
    FORMAT_VERSION,
    MANIFEST_NAME,
    ObjectRecord,
    assign_splits,
    object_id,
    object_relpath,
    read_manifest,
    remove_stale_temps,
    write_manifest,
    write_object,
)
from pc_from_image.data.gt import sample_surface_points
from pc_from_image.data.render import MeshRenderer, RenderedView, sample_appearance, sample_background, sample_light

ShapeFn = Callable[[str, int, int], object]
"""generate_shape(category, index, seed) -> an object with .mesh, .part_ids, .part_names, .variant
(and optionally .surface, a data.surface.SurfaceMaterials with the mesh's own colours / textures)."""

_RADIUS_TOLERANCE = 1e-4


def default_categories() -> tuple[str, ...]:
    from pc_from_image.data.shapes import CATEGORIES

    return tuple(CATEGORIES)


def _default_shape_fn(category: str, index: int, seed: int):
    from pc_from_image.data.shapes import generate_shape

    return generate_shape(category, index, seed)


def object_seed_sequence(seed: int, category: str, index: int) -> np.random.SeedSequence:
    """The root of all randomness of one object (crc32 keeps it independent of category order)."""
    return np.random.SeedSequence([int(seed), zlib.crc32(category.encode()), int(index)])


def render_with_redraws(
    render: Callable[[ViewCamera], RenderedView], camera: ViewCamera, draw_camera: Callable[[], ViewCamera], min_pixels: int, redraws: int
) -> tuple[ViewCamera, RenderedView]:
    """Render ``camera``; while the silhouette has fewer than ``min_pixels`` pixels, render a new
    ``draw_camera()`` (at most ``redraws`` times). Returns the first view that has enough, else the one
    with the largest silhouette (the first of equals), with its camera. A thin model seen edge-on
    shows (almost) nothing: such a view teaches the depth network nothing and gives the completion
    no visible point."""
    best_cam, best = camera, render(camera)
    tries = 0
    while int(best.mask.sum()) < min_pixels and tries < redraws:
        cam = draw_camera()
        out = render(cam)
        tries += 1
        if int(out.mask.sum()) > int(best.mask.sum()):
            best_cam, best = cam, out
    return best_cam, best


def render_object(category: str, index: int, cfg: SynthConfig, shape_fn: ShapeFn | None = None) -> ObjectRecord:
    """Generate, render (cfg.camera.views views) and sample one object."""
    shape = (shape_fn or _default_shape_fn)(category, index, cfg.seed)
    mesh = shape.mesh
    radius = float(np.linalg.norm(np.asarray(mesh.vertices), axis=1).max())
    if radius > 1.0 + _RADIUS_TOLERANCE:
        raise ValueError(
            f"{object_id(category, index)}: mesh reaches radius {radius:.6f}; shapes must lie in the unit "
            "bounding sphere at the origin"
        )
    part_ids = np.asarray(shape.part_ids)
    part_names = list(getattr(shape, "part_names", []))
    n_parts = max(len(part_names), int(part_ids.max()) + 1 if len(part_ids) else 1)
    # The fifth stream (redraws) leaves the first four, and so every kept view, as before it existed.
    cam_ss, app_ss, view_ss, gt_ss, redraw_ss = object_seed_sequence(cfg.seed, category, index).spawn(5)
    vertices = np.asarray(mesh.vertices)

    def framed(cam: ViewCamera) -> ViewCamera:
        return cam if cfg.crop_margin is None else crop_to_object(cam, vertices, cfg.size, cfg.crop_margin)

    cameras = [framed(cam) for cam in sample_views(cfg.camera, cfg.size, np.random.default_rng(cam_ss))]
    redraw_rng = np.random.default_rng(redraw_ss)
    one_view = dataclasses.replace(cfg.camera, views=1)

    def draw_camera() -> ViewCamera:
        return framed(sample_views(one_view, cfg.size, redraw_rng)[0])
    appearance = sample_appearance(n_parts, cfg.render, np.random.default_rng(app_ss))
    view_rng = np.random.default_rng(view_ss)
    # a shape with its own materials (a library mesh) is shown as it is, not in random colours
    renderer = MeshRenderer(mesh, part_ids, getattr(shape, "surface", None))
    v, s = len(cameras), cfg.size
    rgb = np.empty((v, s, s, 3), np.uint8)
    depth = np.empty((v, s, s), np.float32)
    mask = np.empty((v, s, s), bool)
    light = np.empty((v, 3))
    kinds = []
    for i, cam in enumerate(cameras):
        light[i] = sample_light(cfg.render, view_rng)
        kind, background = sample_background(cfg.render, s, view_rng)
        cameras[i], out = render_with_redraws(
            lambda c: renderer.render(c, appearance, light[i], background, kind), cam, draw_camera,
            cfg.camera.min_mask_pixels, cfg.camera.max_redraws,
        )
        rgb[i], depth[i], mask[i] = out.rgb, out.depth, out.mask
        kinds.append(kind)
    points, point_parts = sample_surface_points(mesh, cfg.gt_points, np.random.default_rng(gt_ss), part_ids)
    return ObjectRecord(
        object_id=object_id(category, index),
        category=category,
        index=int(index),
        seed=int(cfg.seed),
        rgb=rgb,
        depth=depth,
        mask=mask,
        K=np.stack([cam.intrinsics.as_vector() for cam in cameras]),
        R=np.stack([cam.R for cam in cameras]),
        c=np.stack([cam.c for cam in cameras]),
        view_params=np.array([[cam.azimuth_deg, cam.elevation_deg, cam.distance, cam.fov_deg] for cam in cameras]),
        light=light,
        backgrounds=kinds,
        points=points,
        point_parts=point_parts,
        part_names=part_names,
        variant=dict(getattr(shape, "variant", {}) or {}),
    )


def _make_object_file(root: str, category: str, index: int, cfg: SynthConfig, shape_fn: ShapeFn | None):
    """Worker: render one object and write its file atomically -> (object id, bytes, seconds)."""
    t0 = time.perf_counter()
    rec = render_object(category, index, cfg, shape_fn)
    nbytes = write_object(Path(root, object_relpath(category, index)), rec, cfg.compress_level)
    return rec.object_id, nbytes, time.perf_counter() - t0


@dataclass
class SynthSummary:
    """What one `synthesize` call did."""

    root: Path
    planned: int  # objects the config asks for
    written: int  # objects rendered by this call
    skipped: int  # objects already on disk (resumed)
    failed: list[tuple[str, str]] = field(default_factory=list)  # (object id, error)
    views_written: int = 0
    bytes_written: int = 0
    seconds: float = 0.0
    total_bytes: int = 0  # size of all listed object files
    split_counts: dict = field(default_factory=dict)  # split -> objects

    @property
    def views_per_second(self) -> float:
        return self.views_written / self.seconds if self.seconds > 0 else 0.0

    @property
    def mb_per_1000_views(self) -> float:
        return self.bytes_written / 1e6 / self.views_written * 1000 if self.views_written else 0.0


def _versions() -> dict:
    import trimesh

    try:
        from importlib.metadata import version

        embree = version("embreex")
    except Exception:  # noqa: BLE001 - only informative
        embree = "unknown"
    return {
        "package": __version__,
        "format": FORMAT_VERSION,
        "numpy": np.__version__,
        "trimesh": trimesh.__version__,
        "embreex": embree,
        "python": platform.python_version(),
    }


def _check_resume(root: Path, cfg: SynthConfig) -> None:
    if not Path(root, MANIFEST_NAME).exists():
        return
    old = read_manifest(root)
    old_cfg = SynthConfig.from_dict(old["config"])
    if old_cfg.content_dict() != cfg.content_dict():
        a, b = old_cfg.content_dict(), cfg.content_dict()
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        raise ValueError(
            f"{root} holds a data set made with a different config (differs in: {', '.join(diff)}); "
            "use a new output folder or the same options to resume"
        )


def build_manifest(root: Path, cfg: SynthConfig, categories: tuple[str, ...], category_names: tuple[str, ...], status: str) -> dict:
    """Manifest of the objects the config defines that exist on disk."""
    objects = [(cat, i) for cat in categories for i in range(cfg.objects_per_category)]
    present = [(cat, i) for cat, i in objects if Path(root, object_relpath(cat, i)).is_file()]
    splits = assign_splits(present, cfg.seed, cfg.split)
    entries = []
    per_category: dict[str, dict[str, int]] = {cat: {s: 0 for s in SPLITS} for cat in categories}
    total_bytes = 0
    for cat, i in present:
        oid = object_id(cat, i)
        rel = object_relpath(cat, i)
        size = Path(root, rel).stat().st_size
        total_bytes += size
        entries.append({"id": oid, "category": cat, "index": i, "split": splits[oid], "file": rel, "bytes": size})
        per_category[cat][splits[oid]] += 1
    views = cfg.camera.views
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "versions": _versions(),
        "status": status,
        "seed": cfg.seed,
        "size": cfg.size,
        "views_per_object": views,
        "gt_points": cfg.gt_points,
        "config": cfg.to_dict(),
        "category_names": list(category_names),
        "categories": list(categories),
        "counts": {
            "objects": len(entries),
            "views": len(entries) * views,
            "bytes": total_bytes,
            "per_split": {s: sum(per_category[c][s] for c in categories) for s in SPLITS},
            "per_category": per_category,
        },
        "splits": {s: [e["id"] for e in entries if e["split"] == s] for s in SPLITS},
        "objects": entries,
    }


def synthesize(
    root: Path,
    cfg: SynthConfig,
    workers: int = 1,
    progress: Callable[[int, int, str], None] | None = None,
    shape_fn: ShapeFn | None = None,
    category_names: tuple[str, ...] | None = None,
    counts: dict[str, int] | None = None,
) -> SynthSummary:
    """Render every object of `cfg` missing under `root`, then (re)write root/manifest.json.

    workers: processes (1 = in this process). progress(done, total, object_id) is called after
    each object. shape_fn / category_names replace the procedural shape set (tests, adapters);
    counts (category -> objects, each <= cfg.objects_per_category) lets categories of an adapter
    have fewer objects, so that one worker pool renders them all.
    Raises ValueError if root holds a data set made with a different content config.
    Workers are spawned (not forked), so a script calling this with workers > 1 needs the usual
    `if __name__ == "__main__":` guard; shape_fn must then be importable (module level).
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    root = Path(root)
    names = tuple(category_names) if category_names is not None else default_categories()
    categories = tuple(cfg.categories) or names
    unknown = [c for c in categories if c not in names]
    if unknown:
        raise ValueError(f"unknown categories {unknown}; choose from {list(names)}")
    root.mkdir(parents=True, exist_ok=True)
    _check_resume(root, cfg)
    write_manifest(root, build_manifest(root, cfg, categories, names, "running"))
    remove_stale_temps(root)

    counts = counts or {}
    too_many = {c: n for c, n in counts.items() if n > cfg.objects_per_category}
    if too_many:
        raise ValueError(f"counts exceed objects_per_category ({cfg.objects_per_category}): {too_many}")
    planned = [(cat, i) for cat in categories for i in range(counts.get(cat, cfg.objects_per_category))]
    todo = [(cat, i) for cat, i in planned if not Path(root, object_relpath(cat, i)).is_file()]
    summary = SynthSummary(root=root, planned=len(planned), written=0, skipped=len(planned) - len(todo))
    t0 = time.perf_counter()
    done = 0

    def _record(result) -> None:
        nonlocal done
        oid, nbytes, _ = result
        summary.written += 1
        summary.views_written += cfg.camera.views
        summary.bytes_written += nbytes
        done += 1
        if progress:
            progress(done, len(todo), oid)

    def _fail(cat: str, i: int, exc: BaseException) -> None:
        nonlocal done
        summary.failed.append((object_id(cat, i), f"{type(exc).__name__}: {exc}"))
        done += 1
        if progress:
            progress(done, len(todo), object_id(cat, i))

    if workers == 1 or len(todo) <= 1:
        for cat, i in todo:
            try:
                _record(_make_object_file(str(root), cat, i, cfg, shape_fn))
            except Exception as exc:  # noqa: BLE001 - reported per object in the summary
                _fail(cat, i, exc)
    else:
        # spawn, not fork: the parent may run threads (rich's live display) that fork would copy mid-lock
        ctx = multiprocessing.get_context("spawn")
        pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
        futures: dict = {}
        try:
            for cat, i in todo:
                futures[pool.submit(_make_object_file, str(root), cat, i, cfg, shape_fn)] = (cat, i)
            for fut in cf.as_completed(futures):
                cat, i = futures[fut]
                try:
                    _record(fut.result())
                except Exception as exc:  # noqa: BLE001
                    _fail(cat, i, exc)
        except BaseException:
            # Ctrl-C: drop the queued objects instead of rendering them all before exiting (the
            # objects already written stay valid; a re-run resumes). Cancel each future here:
            # shutdown(cancel_futures=True) alone is lost when the pool is garbage-collected
            # before its manager thread sees the flag, and the interpreter then waits for all.
            for fut in futures:
                fut.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    summary.seconds = time.perf_counter() - t0
    manifest = build_manifest(root, cfg, categories, names, "complete" if not summary.failed else "incomplete")
    write_manifest(root, manifest)
    summary.total_bytes = manifest["counts"]["bytes"]
    summary.split_counts = manifest["counts"]["per_split"]
    return summary
