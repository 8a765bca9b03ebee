"""Views whose mask is (nearly) empty: the renders a thin model can give from some cameras.

    .venv/bin/python experiments/empty_views.py --data data_out/mixf25 --min-pixels 20

Reads every object of the data set (all splits; a mixed set's entries point into its sources) and
lists each view with fewer than --min-pixels mask pixels: id, split, view, pixels. Prints JSON.

    .venv/bin/python experiments/empty_views.py --data data_out/real-meshes-s1 --rerender data_out/meshes

also renders every such object again from its set's stored config, once as stored (which must give
the stored masks back: the check that the re-render is the same render) and once with the
renderer's camera redraws at --min-pixels (data.synth.render_with_redraws), and lists the views'
pixel counts before and after.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path[0] = str(Path(__file__).resolve().parents[1])


def mask_pixels(mask: np.ndarray) -> list[int]:
    """Silhouette pixels of every view: mask (V, S, S) bool -> V counts."""
    return [int(x) for x in mask.reshape(mask.shape[0], -1).sum(axis=1)]


def small_views(root: Path, min_pixels: int) -> list[tuple[str, str, int, int]]:
    """(object id, split, view, mask pixels) of every view of root with fewer than min_pixels pixels."""
    from pc_from_image.data.format import read_manifest, read_object

    out = []
    for entry in read_manifest(root)["objects"]:
        pixels = mask_pixels(read_object(root / entry["file"]).mask)
        out += [(entry["id"], entry["split"], v, n) for v, n in enumerate(pixels) if n < min_pixels]
    return out


def rerender(root: Path, views: list[tuple[str, str, int, int]], library: Path, min_pixels: int) -> list[dict]:
    """Per object of ``views``: its views' mask pixels as stored, re-rendered as stored, and re-rendered
    with redraws at min_pixels; ``same`` says whether the re-render as stored equals the stored masks."""
    import dataclasses

    from pc_from_image.data.config import SynthConfig
    from pc_from_image.data.format import read_manifest, read_object
    from pc_from_image.data.meshlib.render_library import LibraryShapes
    from pc_from_image.data.synth import render_object

    entries = {e["id"]: e for e in read_manifest(root)["objects"]}
    out = []
    for oid in dict.fromkeys(v[0] for v in views):
        entry = entries[oid]
        path = (root / entry["file"]).resolve()
        source = path.parents[2]  # SET/objects/CATEGORY/FILE
        manifest = read_manifest(source)
        cfg = SynthConfig.from_dict(manifest["config"])
        shape_fn = LibraryShapes(str(library.resolve())) if manifest.get("source", {}).get("kind") == "meshlib" else None
        stored = read_object(path).mask
        plain = render_object(entry["category"], entry["index"], cfg, shape_fn).mask
        fixed_cfg = dataclasses.replace(cfg, camera=dataclasses.replace(cfg.camera, min_mask_pixels=min_pixels))
        fixed = render_object(entry["category"], entry["index"], fixed_cfg, shape_fn).mask
        out.append({"id": oid, "same": bool(np.array_equal(stored, plain)), "stored": mask_pixels(stored), "redrawn": mask_pixels(fixed)})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, type=Path)
    ap.add_argument("--min-pixels", type=int, default=20)
    ap.add_argument("--rerender", type=Path, default=None, help="the mesh library (pcfi meshes import --out) to render the objects again from")
    args = ap.parse_args(argv)
    views = small_views(args.data, args.min_pixels)
    result = {"views": len(views), "empty": sum(1 for v in views if v[3] == 0), "list": views}
    if args.rerender is not None:
        objects = rerender(args.data, views, args.rerender, args.min_pixels)
        result["rerendered"] = objects
        result["same_as_stored"] = all(o["same"] for o in objects)
        result["views_below_after_redraws"] = sum(p < args.min_pixels for o in objects for p in o["redrawn"])
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
