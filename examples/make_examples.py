"""Write the shipped example photos: renders of held-out (test-split) procedural shapes.

Each example is a 320 x 320 JPEG "photo" with busy clutter backgrounds and textured surfaces,
its mask as PNG under masks/, the focal length in real EXIF tags (FocalLength +
FocalPlaneXResolution, as a camera writes them), and the ground-truth surface cloud in the
view's object frame under gt/ (so `pcfi compare` can score a reconstruction).

    python examples/make_examples.py            # rewrites examples/ deterministically
    python examples/make_examples.py --meshes data_out/meshes   # plus the real_*.jpg examples

The ``real_*`` examples are renders of artist-made models of the project's mesh library (`pcfi
meshes import`; models of its test split, with their own textures), credited in examples.json
with their creator and licence as the library's manifest gives them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
from PIL import Image

from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.format import assign_splits
from pc_from_image.data.render import RenderConfig
from pc_from_image.data.synth import render_object
from pc_from_image.io.clouds import save_cloud

HERE = Path(__file__).resolve().parent
CATEGORIES = ("chair", "airplane", "car", "table", "lamp", "sofa")
SEED = 0  # the seed of the training set (data_out/synth13): its test split holds these objects
POOL = 200  # objects per category in that set
SIZE = 320
SENSOR_MM = 36.0  # written as FocalPlaneXResolution; any value gives the same focal in pixels


def first_test_index(category: str) -> int:
    splits = assign_splits([(category, i) for i in range(POOL)], SEED, SplitConfig())
    return next(i for i in range(POOL) if splits[f"{category}-{i:05d}"] == "test")


def exif_for_focal(focal_px: float, width: int) -> Image.Exif:
    exif = Image.Exif()
    ifd = exif.get_ifd(0x8769)
    ifd[0x920A] = round(focal_px * SENSOR_MM / width, 4)  # FocalLength, mm
    ifd[0xA20E] = round(width / (SENSOR_MM / 10.0), 4)  # FocalPlaneXResolution, px per cm
    ifd[0xA210] = 3  # FocalPlaneResolutionUnit: centimetre
    ifd[0xA002] = width  # PixelXDimension: the width the resolution refers to
    return exif


# (file stem, render category, library model id, view): test-split models of data_out/meshes.
REAL_EXAMPLES = (
    ("real_chair", "chair", "sh3d-blendswap-cc-0-antiquechair", 4),
    ("real_airliner", "airplane", "fg-757-757-300", 2),
    ("real_car", "car", "sh3d-katorlegaz-vw-new-beetle", 4),
)


def write_example(name: str, rec, v: int) -> None:
    """The photo (JPEG with focal EXIF), mask and view-frame GT cloud of view ``v`` of a rendered object."""
    Image.fromarray(rec.rgb[v]).save(HERE / f"{name}.jpg", quality=92, exif=exif_for_focal(float(rec.K[v, 0]), SIZE))
    Image.fromarray(rec.mask[v].astype(np.uint8) * 255).save(HERE / "masks" / f"{name}.png")
    gt_view = rec.points.astype(np.float64) @ rec.R[v].T  # canonical -> view object frame
    save_cloud(HERE / "gt" / f"{name}.ply", gt_view)


def real_examples(library: Path, cfg: SynthConfig) -> list[dict]:
    from pc_from_image.data.meshlib.render_library import LibraryShapes, library_index, model_split

    index = library_index(str(library))
    listing = []
    for name, category, model_id, v in REAL_EXAMPLES:
        ids = [m["id"] for m in index[category]]
        if model_id not in ids:
            raise SystemExit(f"{library}: no model {model_id!r}; import the full library with `pcfi meshes import --out {library}`")
        entry = index[category][ids.index(model_id)]
        if model_split(0, model_id, SplitConfig()) != "test":
            raise SystemExit(f"{model_id} is not in the test split of the mesh library; pick a held-out model")
        rec = render_object(category, ids.index(model_id), cfg, shape_fn=LibraryShapes(str(library)))
        write_example(name, rec, v)
        listing.append({"file": f"{name}.jpg", "object": model_id, "split": "test", "view": int(v),
                        "focal_px": float(rec.K[v, 0]), "fov_deg": float(rec.view_params[v, 3]),
                        "model": entry["name"], "creator": entry["creator"], "licence": entry["licence"], "source": entry["source"]})
    return listing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=Path, default=None, help="mesh library (pcfi meshes import) for the real_* examples")
    args = parser.parse_args()
    cfg = SynthConfig(
        seed=SEED,
        size=SIZE,
        crop_margin=None,  # a photo shows the whole frame; reconstruct crops it
        camera=dataclasses.replace(SynthConfig().camera, views=12),
        render=dataclasses.replace(RenderConfig(), texture_probability=1.0, background_kinds=("clutter",), background_weights=(1.0,)),
    )
    (HERE / "masks").mkdir(exist_ok=True)
    (HERE / "gt").mkdir(exist_ok=True)
    listing = []
    for view, category in enumerate(CATEGORIES):
        index = first_test_index(category)
        rec = render_object(category, index, cfg)
        v = view % rec.rgb.shape[0]
        name = f"{category}"
        write_example(name, rec, v)
        listing.append({"file": f"{name}.jpg", "object": rec.object_id, "split": "test", "view": int(v),
                        "focal_px": float(rec.K[v, 0]), "fov_deg": float(rec.view_params[v, 3])})
    if args.meshes is not None:
        listing += real_examples(args.meshes, cfg)
    (HERE / "examples.json").write_text(json.dumps(listing, indent=2) + "\n")
    print(json.dumps(listing, indent=2))


if __name__ == "__main__":
    main()
