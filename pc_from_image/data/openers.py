"""The openers of the built-in ``--data`` kinds (data/sources.py ``_BUILT_IN`` names them; contracts there).

    synth   rendered: data.dataset.SynthDataset itself; ground_truth: synth_ground_truth; photos: synth_photos
    pix3d   ground_truth: pix3d_ground_truth; photos: pix3d_photos
    folder  photos: folder_photos

``options`` is the command's config (EvalConfig for ground_truth, FinetuneConfig for photos); each
opener reads the fields of its kind. Imported only when a data set is opened: the readers (and
torch) load here, never when ``--data`` is parsed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.data.sources import ViewSource
from pc_from_image.preprocess.prepare import Preprocessing

PIX3D_CATEGORY = "chair"  # the paper evaluates (and fine-tunes on) the chair subset of Pix3D (§4)
SYNTH_SPLITS = ("train", "val", "test")
PIX3D_SPLITS = ("train", "test")


def normalise(image01: torch.Tensor, pre: Preprocessing) -> torch.Tensor:
    """(3, S, S) image in [0, 1] -> normalised with the preprocessing's mean / std."""
    mean = torch.tensor(pre.mean, dtype=torch.float32).reshape(3, 1, 1)
    std = torch.tensor(pre.std, dtype=torch.float32).reshape(3, 1, 1)
    return (image01 - mean) / std


# --- ground_truth: a split with 3D ground truth (pcfi evaluate) ------------------------------------


def synth_ground_truth(root: Path, split: str, input_size: int, options: Any) -> ViewSource:
    """One split of a rendered data set; options.gt_points 0 = every stored GT point, options.categories
    () = all. input_size is unused: TrainingSamples resizes the views to each network's size."""
    from pc_from_image.data.dataset import SynthDataset
    from pc_from_image.data.format import read_manifest

    root = Path(root)
    gt_points, categories = int(options.gt_points), tuple(options.categories)
    if split not in SYNTH_SPLITS:
        raise ValueError(f"{root}: split must be one of {SYNTH_SPLITS}, got {split!r}")
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such data set folder; give a folder written by `pcfi synth` / `pcfi render` (or pix3d:ROOT)")
    manifest = read_manifest(root)
    stored = int(manifest["gt_points"])
    if gt_points > stored:
        raise ValueError(f"{root}: gt_points {gt_points} is more than the {stored} GT points stored per object")
    ds = SynthDataset(root, split, categories=list(categories) or None, preload=False, n_points=gt_points or stored)
    if len(ds) == 0:
        raise ValueError(f"{root}: split {split!r} holds no views (splits: {manifest['counts']['per_split']})")
    names, cats = [], []
    for i in range(len(ds)):
        o, v = ds.locate(i)
        names.append(f"{ds.objects[o]['id']}/view{v:02d}")
        cats.append(ds.objects[o]["category"])
    info = {
        "kind": "synth",
        "root": str(root),
        "split": split,
        "manifest_seed": manifest.get("seed"),
        "status": manifest.get("status"),
        "size": int(manifest["size"]),
        "views_per_object": ds.views,
        "objects": len(ds.objects),
        "views": len(ds),
        "gt_points_stored": stored,
        "objects_per_category": {c: sum(1 for e in ds.objects if e["category"] == c) for c in ds.category_names if c in set(cats)},
    }
    return ViewSource(ds, names, cats, list(ds.category_names), info)


def pix3d_ground_truth(root: Path, split: str, input_size: int, options: Any) -> ViewSource:
    """The chair records of one Pix3D split, cropped to input_size; options.gt_points 0 = 16384 sampled,
    options.pix3d_train_count the train / test boundary, options.categories () or ("chair",)."""
    from pc_from_image.data.adapters.pix3d import Pix3DConfig, Pix3DDataset
    from pc_from_image.data.adapters.view_crop import CropConfig

    root = Path(root)
    categories, gt_points, train_count = tuple(options.categories), int(options.gt_points), options.pix3d_train_count
    if categories and categories != (PIX3D_CATEGORY,):
        raise ValueError(f"{root}: Pix3D is evaluated on its {PIX3D_CATEGORY!r} subset only, got categories {list(categories)}")
    if split not in PIX3D_SPLITS:
        raise ValueError(f"{root}: Pix3D has the splits {PIX3D_SPLITS} (paper: first 3000 chairs train, the rest test), got {split!r}")
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such Pix3D folder; give the folder holding pix3d.json")
    cfg = Pix3DConfig(train_count=train_count, crop=CropConfig(size=int(input_size)), n_points=gt_points or 16384)
    ds = Pix3DDataset(root, split, PIX3D_CATEGORY, cfg)  # its errors name pix3d.json / the missing files
    if len(ds) == 0:
        raise ValueError(f"{root}: Pix3D split {split!r} holds no {PIX3D_CATEGORY} records (the first {train_count} are train)")
    names = [str(rec["img"]) for rec in ds.records]
    info = {
        "kind": "pix3d",
        "root": str(root),
        "split": split,
        "category": PIX3D_CATEGORY,
        "train_count": cfg.train_count,
        "views": len(ds),
        "gt_points_sampled": cfg.n_points,
        "gt_seed": cfg.seed,
    }
    return ViewSource(ds, names, [PIX3D_CATEGORY] * len(ds), [PIX3D_CATEGORY], info, input_size=int(input_size))


# --- photos: the network's input without labels (pcfi finetune) -------------------------------------


def folder_photos(root: Path, pre: Preprocessing, options: Any) -> Dataset:
    """data.adapters.folder.FolderDataset: photos + masks paired and prepared as `pcfi reconstruct` does;
    options.mask "auto" = GrabCut where a photo has no mask, options.focal_px / focal_mm / sensor_mm / fov_deg."""
    from pc_from_image.data.adapters.folder import FolderConfig, FolderDataset

    folder = FolderConfig(
        preprocessing=pre,
        missing_mask="auto" if options.mask == "auto" else "error",
        focal_px=options.focal_px,
        focal_mm=options.focal_mm,
        sensor_mm=options.sensor_mm,
        fov_deg=options.fov_deg,
    )
    return FolderDataset(root, folder)


def pix3d_photos(root: Path, pre: Preprocessing, options: Any) -> Dataset:
    """Pix3DPhotos of the train records (options.pix3d_train_count of options.pix3d_category)."""
    return Pix3DPhotos(root, pre, options.pix3d_category, options.pix3d_train_count)


def synth_photos(root: Path, pre: Preprocessing, options: Any) -> Dataset:
    """SynthPhotos of the train split of a rendered data set."""
    return SynthPhotos(root, pre)


class Pix3DPhotos(Dataset):
    """The train records of a Pix3D tree as network inputs: photo, mask and K (focal_length, 32 mm sensor),
    cropped as Pix3DDataset crops (the framing `pcfi evaluate` scores on); the models are not read."""

    def __init__(self, root: Path, pre: Preprocessing, category: str, train_count: int) -> None:
        from pc_from_image.data.adapters.pix3d import Pix3DConfig, Pix3DDataset
        from pc_from_image.data.adapters.view_crop import CropConfig

        self.pre = pre
        # missing_model="keep": the models are neither needed nor opened (load_view reads photo + mask).
        self.crop = CropConfig(size=pre.input_size, margin=pre.margin)
        p3d = Pix3DConfig(train_count=train_count, crop=self.crop, missing_model="keep", render_depth=False)
        self.source = Pix3DDataset(root, "train", category, p3d)

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        from pc_from_image.data.adapters.view_crop import crop_to_mask, view_tensors

        rec, rgb, mask, K = self.source.load_view(i)
        if not mask.any():
            raise ValueError(f"{self.source.root / rec['mask']}: mask is empty")
        t = view_tensors(crop_to_mask(rgb, mask, K, self.crop))
        return {"image": normalise(t["image"], self.pre), "mask": t["mask"], "K": t["K"]}


class SynthPhotos(Dataset):
    """The train split of a rendered data set as network inputs: its rendered images, masks and exact
    cameras (the depth and GT samples are decoded with the object file by the reader and dropped)."""

    def __init__(self, root: Path, pre: Preprocessing) -> None:
        from pc_from_image.data.dataset import SynthDataset
        from pc_from_image.data.format import MANIFEST_NAME

        if Path(root).is_dir() and not (Path(root) / MANIFEST_NAME).is_file():
            # A bare DIR is a rendered set; a folder of photos needs its prefix.
            raise FileNotFoundError(f"{root}: no {MANIFEST_NAME}, so not a rendered data set; for photos + masks give --data folder:{root}")
        self.pre = pre
        self.source = SynthDataset(root, "train", preload=False, n_points=1)

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        from pc_from_image.geometry.camera import Intrinsics
        from pc_from_image.geometry.crop import crop_and_resize

        item = self.source[i]
        image, mask, K = item["image"], item["mask"], item["K"]
        s, size = image.shape[-1], self.pre.input_size
        if s != size:
            # The whole render resized to S (it is already the crop around the silhouette), K carried exactly.
            k_old = Intrinsics(*(float(v) for v in K), s, s)
            img, k_new = crop_and_resize(image.permute(1, 2, 0).numpy(), k_old, (0, 0, s), size)
            msk, _ = crop_and_resize(mask[0].numpy(), k_old, (0, 0, s), size, "nearest")
            image = torch.from_numpy(np.ascontiguousarray(img, dtype=np.float32)).permute(2, 0, 1)
            mask = torch.from_numpy(np.ascontiguousarray(msk, dtype=bool))[None]
            K = torch.from_numpy(k_new.as_vector().astype(np.float32))
        return {"image": normalise(image, self.pre), "mask": mask, "K": K}
