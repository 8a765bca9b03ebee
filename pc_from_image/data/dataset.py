"""torch Dataset over a rendered data set (one item per view; docs/data.md).

Item (S = image side, N = n_points):
    image (3, S, S) float32 in [0, 1]     mask (1, S, S) bool     depth (1, S, S) float32 camera z
    K (4,) float32 [fx, fy, cx, cy]       R (3, 3) float32        center (3,) float32 camera-frame centre c
    center_uvz (3,) float32 (u_c, v_c, z_c) of the centre, as geometry.projection parametrises it
    points (N, 3) float32 GT surface samples in the VIEW object frame, R @ X_canon (first N samples:
        they are stored in random order, so the prefix is a uniform subsample, the same every epoch)
    category (int64 index into .category_names), object (int64 index into .objects), view (int64),
    object_id (str)
X_cam = points + center for GT points; depth back-projected with K gives X_cam of the visible surface.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset, Subset

from pc_from_image.data.config import SPLITS
from pc_from_image.data.format import ObjectRecord, read_manifest, read_object
from pc_from_image.geometry.projection import center_from_camera_point
from pc_from_image.io.atomic import atomic_path

_ARRAYS = ("rgb", "depth", "mask", "K", "R", "c", "points")
_LAZY_CACHE_OBJECTS = 4


class SynthDataset(Dataset):
    """Views of the objects of one split.

    root: data set folder (manifest.json). split: "train", "val" or "test". categories: names to
    keep (None = all in the data set). preload: True = decode every object into memory now;
    "memmap" = decode once into root/cache/ and memory-map (shared by DataLoader workers, little
    RAM); False = decode objects on access (small LRU cache). n_points: GT points per item.
    """

    def __init__(
        self,
        root: str | Path,
        split: str,
        categories: list[str] | tuple[str, ...] | None = None,
        preload: bool | str = True,
        n_points: int = 2048,
    ) -> None:
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        if preload not in (True, False, "memmap"):
            raise ValueError(f"preload must be True, False or 'memmap', got {preload!r}")
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        self.split = split
        self.category_names: list[str] = list(self.manifest["category_names"])
        present = set(self.manifest["categories"])
        if categories is not None:
            unknown = [c for c in categories if c not in present]
            if unknown:
                raise ValueError(f"categories {unknown} are not in {self.root} (it holds {sorted(present)})")
        gt = int(self.manifest["gt_points"])
        if not 1 <= n_points <= gt:
            raise ValueError(f"n_points must be in 1..{gt} (GT samples stored per object), got {n_points}")
        self.n_points = n_points
        keep = set(categories) if categories is not None else present
        self.objects: list[dict] = [e for e in self.manifest["objects"] if e["split"] == split and e["category"] in keep]
        self.views = int(self.manifest["views_per_object"])
        self.size = int(self.manifest["size"])
        self.object_categories = np.array([self.category_names.index(e["category"]) for e in self.objects], dtype=np.int64)
        self.preload = preload
        self._arrays: dict[str, np.ndarray] | None = None
        self._lazy: OrderedDict[int, dict[str, np.ndarray]] = OrderedDict()
        if preload is True:
            self._arrays = self._decode_all()
        elif preload == "memmap":
            self._arrays = self._memmap()

    def __len__(self) -> int:
        return len(self.objects) * self.views

    # --- storage -------------------------------------------------------------------------------

    def _object_arrays(self, rec: ObjectRecord) -> dict[str, np.ndarray]:
        if rec.views != self.views or rec.rgb.shape[1] != self.size:
            raise ValueError(f"{rec.object_id}: {rec.views} views of {rec.rgb.shape[1]} px, manifest says {self.views} of {self.size}")
        return {
            "rgb": rec.rgb,
            "depth": rec.depth,
            "mask": rec.mask,
            "K": rec.K,
            "R": rec.R,
            "c": rec.c,
            "points": np.ascontiguousarray(rec.points[: self.n_points]),
        }

    def _read(self, o: int) -> dict[str, np.ndarray]:
        return self._object_arrays(read_object(self.root / self.objects[o]["file"]))

    def _decode_all(self) -> dict[str, np.ndarray]:
        v, s, n = self.views, self.size, self.n_points
        o = len(self.objects)
        out = {
            "rgb": np.empty((o, v, s, s, 3), np.uint8),
            "depth": np.empty((o, v, s, s), np.float32),
            "mask": np.empty((o, v, s, s), bool),
            "K": np.empty((o, v, 4)),
            "R": np.empty((o, v, 3, 3)),
            "c": np.empty((o, v, 3)),
            "points": np.empty((o, n, 3), np.float32),
        }
        for i in range(o):
            for name, arr in self._read(i).items():
                out[name][i] = arr
        return out

    def _memmap(self) -> dict[str, np.ndarray]:
        key = json.dumps([self.split, [e["id"] for e in self.objects], [e["bytes"] for e in self.objects], self.n_points])
        folder = self.root / "cache" / f"{self.split}-{hashlib.sha256(key.encode()).hexdigest()[:16]}"
        if not all((folder / f"{name}.npy").is_file() for name in _ARRAYS):
            folder.mkdir(parents=True, exist_ok=True)
            for name, arr in self._decode_all().items():
                with atomic_path(folder / f"{name}.npy") as tmp:
                    np.save(tmp, arr)
        return {name: np.load(folder / f"{name}.npy", mmap_mode="r") for name in _ARRAYS}

    def _object(self, o: int) -> dict[str, np.ndarray]:
        if self._arrays is not None:
            return {name: arr[o] for name, arr in self._arrays.items()}
        if o in self._lazy:
            self._lazy.move_to_end(o)
            return self._lazy[o]
        arrays = self._read(o)
        self._lazy[o] = arrays
        while len(self._lazy) > _LAZY_CACHE_OBJECTS:
            self._lazy.popitem(last=False)
        return arrays

    # --- items ---------------------------------------------------------------------------------

    def locate(self, index: int) -> tuple[int, int]:
        """(object, view) of a dataset index."""
        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        return divmod(index % len(self), self.views)

    def __getitem__(self, index: int) -> dict:
        o, v = self.locate(int(index))
        a = self._object(o)
        R = np.array(a["R"][v], dtype=np.float64)
        K = np.array(a["K"][v], dtype=np.float64)
        c = np.array(a["c"][v], dtype=np.float64)
        points = np.asarray(a["points"], dtype=np.float64) @ R.T
        rgb = torch.from_numpy(np.array(a["rgb"][v]))
        return {
            "image": rgb.permute(2, 0, 1).to(torch.float32).div_(255.0),
            "mask": torch.from_numpy(np.array(a["mask"][v]))[None],
            "depth": torch.from_numpy(np.array(a["depth"][v], dtype=np.float32))[None],
            "K": torch.from_numpy(K.astype(np.float32)),
            "R": torch.from_numpy(R.astype(np.float32)),
            "center": torch.from_numpy(c.astype(np.float32)),
            "center_uvz": center_from_camera_point(torch.from_numpy(c)[None], torch.from_numpy(K)[None])[0].to(torch.float32),
            "points": torch.from_numpy(points.astype(np.float32)),
            "category": torch.tensor(int(self.object_categories[o]), dtype=torch.int64),
            "object": torch.tensor(o, dtype=torch.int64),
            "view": torch.tensor(v, dtype=torch.int64),
            "object_id": self.objects[o]["id"],
        }

    def item_categories(self) -> np.ndarray:
        """Category index of every item: (len(self),) int64."""
        return np.repeat(self.object_categories, self.views)

    def subset(self, categories: list[str] | tuple[str, ...]) -> Subset:
        """The items whose category is in `categories` (a torch Subset of this dataset)."""
        unknown = [c for c in categories if c not in self.category_names]
        if unknown:
            raise ValueError(f"unknown categories {unknown}; choose from {self.category_names}")
        wanted = np.array([self.category_names.index(c) for c in categories], dtype=np.int64)
        indices = np.flatnonzero(np.isin(self.item_categories(), wanted))
        return Subset(self, indices.tolist())
