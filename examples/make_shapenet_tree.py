"""Write a few procedural shapes as a miniature ShapeNetCore.v2 tree, to try `pcfi render` without ShapeNet.

    .venv/bin/python examples/make_shapenet_tree.py /tmp/ShapeNetCore.v2 [--per-category 3]
    .venv/bin/pcfi render --shapenet /tmp/ShapeNetCore.v2 --out data_out/shapenet-mini --views 2 --size 64

Layout and frame as ShapeNetCore.v2 ships them: <root>/<synset>/<model id>/models/model_normalized.obj,
+Y up, front facing -Z (our canonical frame faces +Z, so the mesh is turned 180 degrees about Y).
Model ids are made-up hex strings; the OBJ is written by trimesh.
"""

from __future__ import annotations

import argparse
import hashlib
import math
from pathlib import Path

import trimesh

from pc_from_image.data.adapters.shapenet import synset_of
from pc_from_image.data.shapes import generate_shape

CATEGORIES = ("chair", "airplane", "car")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", type=Path)
    ap.add_argument("--per-category", type=int, default=3)
    args = ap.parse_args()
    to_file = trimesh.transformations.rotation_matrix(math.pi, [0, 1, 0])
    for category in CATEGORIES:
        for i in range(args.per_category):
            mesh = generate_shape(category, i, seed=7).mesh.copy()
            mesh.apply_transform(to_file)
            model_id = hashlib.sha1(f"{category}-{i}".encode()).hexdigest()[:16]
            path = args.root / synset_of(category) / model_id / "models" / "model_normalized.obj"
            path.parent.mkdir(parents=True, exist_ok=True)
            mesh.export(path)
    print(f"wrote {len(CATEGORIES) * args.per_category} models under {args.root}")


if __name__ == "__main__":
    main()
