"""One reader (io.images): a photo gives the same pixels and the same mask through `pcfi reconstruct`'s
input path (inference.inputs + preprocess.prepare) and through the Pix3D and folder adapters."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image, ImageOps

from pc_from_image.data.adapters.folder import FolderConfig, FolderDataset
from pc_from_image.data.adapters.pix3d import Pix3DConfig, Pix3DDataset
from pc_from_image.data.adapters.view_crop import CropConfig
from pc_from_image.inference.inputs import collect_jobs
from pc_from_image.io.images import rgb_array
from pc_from_image.preprocess.prepare import FocalOptions, Preprocessing, prepare
from pc_from_image.preprocess.sources import open_photo

S, MARGIN = 32, 0.1
W, H = 40, 30  # every photo's upright size


def _object(w: int = W, h: int = H) -> np.ndarray:
    """An L (no symmetry: a wrong flip or turn moves it)."""
    m = np.zeros((h, w), bool)
    m[6:24, 8:15] = True
    m[18:24, 8:32] = True
    return m


def _colours(w: int = W, h: int = H) -> np.ndarray:
    """(h, w, 3) uint8 that differ from pixel to pixel, so a shifted or turned decode shows."""
    y, x = np.mgrid[:h, :w]
    return np.stack([(x * 6) % 256, (y * 8) % 256, (x * 3 + y * 5) % 256], axis=2).astype(np.uint8)


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """root/photos: a 16-bit grey PNG, a JPEG with EXIF orientation 6 (stored 30 x 40) and an RGBA
    PNG, with masks/ files for the first two; root/pix3d.json: three chair records of the same files.
    Returns (root, {name: (expected upright rgb, expected mask)})."""
    root = tmp_path_factory.mktemp("one_reader")
    photos = root / "photos"
    (photos / "masks").mkdir(parents=True)
    obj = _object()
    expect = {}

    # 16-bit grey whose low bytes are not 0: the high-byte rule, /257 and clipping all give other values.
    grey16 = (np.arange(W * H).reshape(H, W) * 53 % 65536).astype(np.uint16)
    grey16[obj] = 52000 + 77
    Image.fromarray(grey16).save(photos / "grey16.png")
    soft = obj.astype(np.uint8) * 255
    soft[5, 8:15] = 64  # an anti-aliased edge: object by the lossless rule (grey > 0)
    Image.fromarray(soft).save(photos / "masks" / "grey16.png")
    expect["grey16.png"] = (np.repeat((grey16 >> 8).astype(np.uint8)[..., None], 3, axis=2), obj | (soft > 0))

    # JPEG stored turned (EXIF orientation 6: displayed = stored rotated 90 degrees clockwise); its mask in the stored grid.
    upright = Image.fromarray(_colours())
    stored = upright.transpose(Image.Transpose.ROTATE_90)  # the inverse of orientation 6's turn
    exif = Image.Exif()
    exif[0x0112] = 6
    stored.save(photos / "turned.jpg", quality=92, exif=exif)
    Image.fromarray(obj.astype(np.uint8) * 255).transpose(Image.Transpose.ROTATE_90).save(photos / "masks" / "turned.png")
    with Image.open(photos / "turned.jpg") as im:
        pillow_upright = np.asarray(ImageOps.exif_transpose(im).convert("RGB"))
    assert pillow_upright.shape == (H, W, 3)
    expect["turned.jpg"] = (pillow_upright, obj)

    # RGBA cut-out: its alpha is the mask (alpha > 127); 100 is background, 200 object.
    rgba = np.concatenate([_colours(), np.where(obj, 200, 100).astype(np.uint8)[..., None]], axis=2)
    Image.fromarray(rgba, "RGBA").save(photos / "cutout.png")
    expect["cutout.png"] = (rgba[..., :3], obj)

    # Pix3D records of the same files (a Pix3D mask file may be the RGBA photo itself: the alpha rule).
    masks = {"grey16.png": "photos/masks/grey16.png", "turned.jpg": "photos/masks/turned.png", "cutout.png": "photos/cutout.png"}
    records = [
        {"img": f"photos/{name}", "mask": mask, "category": "chair", "img_size": [W, H], "focal_length": 35.0,
         "rot_mat": np.eye(3).tolist(), "trans_mat": [0.0, 0.0, 3.0]}
        for name, mask in masks.items()
    ]
    (root / "pix3d.json").write_text(json.dumps(records))
    return root, expect


def test_reconstruct_pix3d_and_folder_decode_a_photo_alike(tree):
    root, expect = tree
    pre = Preprocessing(S, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), margin=MARGIN)
    jobs = {job.image.name: job for job in collect_jobs([root / "photos"])}  # reconstruct's pairing
    folder = FolderDataset(root / "photos", FolderConfig(preprocessing=pre))
    folder_index = {entry.image.name: i for i, entry in enumerate(folder.entries)}
    pix3d = Pix3DDataset(root, "train", "chair", Pix3DConfig(train_count=3, crop=CropConfig(size=S, margin=MARGIN),
                                                             missing_model="keep", render_depth=False))
    assert set(jobs) == set(folder_index) == set(expect) and len(pix3d) == 3
    for j, rec in enumerate(pix3d.records):
        name = rec["img"].split("/")[-1]
        rgb_truth, mask_truth = expect[name]
        # reconstruct: the job's mask source, prepare's decoding (scale 1 here: the crop is about S wide)
        ref = prepare(jobs[name].image, jobs[name].mask, FocalOptions(), pre)
        assert ref.working_scale == 1
        reconstruct_rgb = rgb_array(open_photo(jobs[name].image).upright(ref.working_scale).image)
        folder_rgb, folder_mask, _, _ = folder.load_view(folder_index[name])
        _, pix3d_rgb, pix3d_mask, _ = pix3d.load_view(j)
        for got in (reconstruct_rgb, folder_rgb, pix3d_rgb):
            np.testing.assert_array_equal(got, rgb_truth, err_msg=name)
        for got in (ref.photo_mask(), folder_mask, pix3d_mask):
            np.testing.assert_array_equal(got, mask_truth, err_msg=name)
        # and the network's crops: the adapters' items are the pixels and mask reconstruct crops
        folder_item, pix3d_item = folder[folder_index[name]], pix3d[j]
        for item in (folder_item, pix3d_item):
            crop = (item["image"].permute(1, 2, 0).numpy() * 255.0).round().astype(np.uint8)
            np.testing.assert_array_equal(crop, ref.rgb, err_msg=name)
            np.testing.assert_array_equal(item["mask"][0].numpy(), ref.mask, err_msg=name)
            assert tuple(item["crop_box"].tolist()) == ref.crop_box, name

