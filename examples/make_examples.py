"""Write the shipped example photos: renders of held-out (test-split) procedural shapes.

Each example is a 320 x 320 JPEG "photo" with busy clutter backgrounds and textured surfaces,
its mask as PNG under masks/, the focal length in real EXIF tags (FocalLength +
FocalPlaneXResolution, as a camera writes them), and the ground-truth surface cloud in the
view's object frame under gt/ (so `pcfi compare` can score a reconstruction).

    python examples/make_examples.py            # rewrites examples/ deterministically
"""

from __future__ import annotations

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


def main() -> None:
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
        Image.fromarray(rec.rgb[v]).save(HERE / f"{name}.jpg", quality=92, exif=exif_for_focal(float(rec.K[v, 0]), SIZE))
        Image.fromarray(rec.mask[v].astype(np.uint8) * 255).save(HERE / "masks" / f"{name}.png")
        gt_view = rec.points.astype(np.float64) @ rec.R[v].T  # canonical -> view object frame
        save_cloud(HERE / "gt" / f"{name}.ply", gt_view)
        listing.append({"file": f"{name}.jpg", "object": rec.object_id, "split": "test", "view": int(v),
                        "focal_px": float(rec.K[v, 0]), "fov_deg": float(rec.view_params[v, 3])})
    (HERE / "examples.json").write_text(json.dumps(listing, indent=2) + "\n")
    print(json.dumps(listing, indent=2))


if __name__ == "__main__":
    main()
