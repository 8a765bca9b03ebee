"""Pix3D (Sun et al. 2018): pix3d.json records -> cropped photo, mask, K and GT in the view object frame.

Camera convention, derived from the data set's own renderer (xingyuansun/pix3d demo.py): the
model OBJ is imported into Blender and its world matrix is *set* to Translation(trans_mat) @
rot_mat, which replaces the importer's axis conversion, so a model vertex v lands at
P = rot_mat @ v + trans_mat; the camera sits at the origin with Euler rotation (0, pi, 0),
i.e. it looks along +z with +y up and image-right along -x. Hence

    X_opencv = diag(-1, -1, 1) @ (rot_mat @ v + trans_mat)

(a rotation by pi about z, no mirror), projected with f_px = focal_length * W / 32 (the demo's
sensor_fit 'HORIZONTAL', sensor_width 32) and the principal point at the image centre. Mesh
R-CNN's Pix3D code uses the same frame (it projects x and y with negated signs). Blender's
default sensor fit 'AUTO' would apply the 32 mm to the longer side instead, which differs for
portrait photos; `Pix3DConfig.sensor_fit` chooses.

Photos and masks are decoded by io.images, as `pcfi reconstruct` decodes them (EXIF orientation,
the 16-bit rule, the mask-file rules: lossless grey > 0, JPEG grey > 127, alpha > 127); the one
difference is the record's say: a photo whose img_size is its stored size keeps its stored pixels
(the annotations were made on them), whatever its EXIF orientation.

Split (the paper, section 4): among the records of one category, IN JSON ORDER, the first
`train_count` (3000) are train and the rest (839 for the chair subset) test.
"""

from __future__ import annotations

import json
import math
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from pc_from_image.data.adapters.view_crop import CropConfig, CroppedView, crop_to_mask, view_tensors
from pc_from_image.geometry.camera import CenterParams, Intrinsics
from pc_from_image.geometry.focal import PIX3D_SENSOR_WIDTH_MM, focal_from_mm, pix3d_focal_px
from pc_from_image.io.images import load_upright, mask_from_file, probe_photo, rgb_array

PIX3D_TO_OPENCV = np.diag([-1.0, -1.0, 1.0])
SENSOR_FITS = ("horizontal", "auto")
MISSING_MODEL_RULES = ("error", "skip", "keep")
PIX3D_SPLITS = ("train", "test")
REQUIRED_FIELDS = ("img", "mask", "category", "img_size", "focal_length", "rot_mat", "trans_mat")
_MODEL_CACHE = 8


@dataclass(frozen=True)
class Pix3DConfig:
    """How Pix3D records become items."""

    train_count: int = 3000  # the first train_count records of the category (JSON order) are train
    test_count: int | None = None  # None: every later record is test; N: only the last N records
    sensor_fit: str = "horizontal"  # 32 mm along the width ("horizontal", Pix3D's demo.py) or the longer side ("auto", Blender's default)
    crop: CropConfig = field(default_factory=CropConfig)  # square crop around the mask, resized to S
    n_points: int = 2048  # GT surface samples per item (view object frame)
    render_depth: bool = True  # ray-cast the posed model into the crop for a GT depth map (object units)
    missing_model: str = "error"  # record whose model file is absent: "error", "skip" it, or "keep" it without GT
    rotation_tolerance: float = 1e-3  # max |R R^T - I| accepted for rot_mat
    seed: int = 0  # GT sampling seed (per model: SeedSequence(seed, crc32(model path)))

    def __post_init__(self) -> None:
        if isinstance(self.train_count, bool) or not isinstance(self.train_count, int) or self.train_count < 0:
            raise ValueError(f"train_count must be an integer >= 0, got {self.train_count!r}")
        if self.test_count is not None and (isinstance(self.test_count, bool) or not isinstance(self.test_count, int) or self.test_count < 0):
            raise ValueError(f"test_count must be None or an integer >= 0, got {self.test_count!r}")
        if self.sensor_fit not in SENSOR_FITS:
            raise ValueError(f"sensor_fit must be one of {SENSOR_FITS}, got {self.sensor_fit!r}")
        if self.missing_model not in MISSING_MODEL_RULES:
            raise ValueError(f"missing_model must be one of {MISSING_MODEL_RULES}, got {self.missing_model!r}")
        if self.n_points < 1:
            raise ValueError(f"n_points must be >= 1, got {self.n_points}")
        if not self.rotation_tolerance > 0:
            raise ValueError(f"rotation_tolerance must be > 0, got {self.rotation_tolerance}")


def pix3d_intrinsics(focal_mm: float, width: int, height: int, sensor_fit: str = "horizontal") -> Intrinsics:
    """K of a Pix3D photo: f_px = focal_mm * W / 32 ("horizontal") or * max(W, H) / 32 ("auto");
    principal point at the image centre (W/2, H/2); square pixels."""
    if sensor_fit == "horizontal":
        f = pix3d_focal_px(focal_mm, width)
    elif sensor_fit == "auto":
        f = focal_from_mm(focal_mm, PIX3D_SENSOR_WIDTH_MM, max(int(width), int(height))).focal_px
    else:
        raise ValueError(f"sensor_fit must be one of {SENSOR_FITS}, got {sensor_fit!r}")
    return Intrinsics.from_focal(f, int(width), int(height))


def check_rotation(rot_mat, tolerance: float = 1e-3) -> np.ndarray:
    """rot_mat as a (3, 3) float64 proper rotation; ValueError if it is not one within tolerance."""
    R = np.asarray(rot_mat, dtype=np.float64)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"rot_mat must be a finite 3 x 3 matrix, got {rot_mat!r}")
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > tolerance or np.linalg.det(R) <= 0:
        raise ValueError(f"rot_mat is not a rotation (|R R^T - I| = {err:.2e}, det = {np.linalg.det(R):.4f})")
    return R


def pix3d_to_camera(points: np.ndarray, rot_mat: np.ndarray, trans_mat: np.ndarray) -> np.ndarray:
    """Model-frame points (N, 3) -> OpenCV camera frame (N, 3): diag(-1, -1, 1) (rot_mat p + trans_mat)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {p.shape}")
    R = np.asarray(rot_mat, dtype=np.float64).reshape(3, 3)
    t = np.asarray(trans_mat, dtype=np.float64).reshape(3)
    return (p @ R.T + t) @ PIX3D_TO_OPENCV.T


def pix3d_view_pose(rot_mat: np.ndarray, trans_mat: np.ndarray, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the normalised model (v_n = (v - centre) / radius) in the view object frame.

    Returns R_view (3, 3) and c (3,) with X_cam / radius = R_view @ v_n + c, i.e. the SynthDataset
    convention: object-frame points R_view @ v_n, camera-frame centre c in object units.
    """
    if not radius > 0:
        raise ValueError(f"radius must be > 0, got {radius}")
    R = np.asarray(rot_mat, dtype=np.float64).reshape(3, 3)
    t = np.asarray(trans_mat, dtype=np.float64).reshape(3)
    R_view = PIX3D_TO_OPENCV @ R
    c = PIX3D_TO_OPENCV @ (R @ np.asarray(centre, dtype=np.float64) + t) / radius
    return R_view, c


def pix3d_camera_position(rot_mat: np.ndarray, trans_mat: np.ndarray) -> np.ndarray:
    """Camera centre in the model frame, -rot_mat^T trans_mat: (3,) (what `cam_position` should hold)."""
    R = np.asarray(rot_mat, dtype=np.float64).reshape(3, 3)
    return -R.T @ np.asarray(trans_mat, dtype=np.float64).reshape(3)


def read_pix3d_json(root: str | Path) -> list[dict]:
    """root/pix3d.json as a list of records (dicts), validated for the fields the adapter uses."""
    path = Path(root, "pix3d.json")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: not found; is {root} the Pix3D folder?")
    try:
        records = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(records, list):
        raise ValueError(f"{path}: expected a JSON list of records, got {type(records).__name__}")
    for i, rec in enumerate(records):
        if not isinstance(rec, dict):
            raise ValueError(f"{path}: record {i} is not an object")
        absent = [k for k in REQUIRED_FIELDS if k not in rec]
        if absent:
            raise ValueError(f"{path}: record {i} ({rec.get('img', '?')}) lacks {', '.join(absent)}")
    return records


def split_records(records: list[dict], category: str, train_count: int, test_count: int | None = None) -> dict[str, list[int]]:
    """JSON indices of the train and test records of one category.

    train: the first train_count records of the category in JSON order; test: all later ones, or
    (test_count given) only the last test_count. ValueError if the category has fewer records
    than train_count (+ test_count).
    """
    idx = [i for i, r in enumerate(records) if r.get("category") == category]
    n = len(idx)
    if n < train_count:
        raise ValueError(f"pix3d.json has {n} {category!r} records, fewer than train_count = {train_count}")
    train = idx[:train_count]
    rest = idx[train_count:]
    if test_count is not None:
        if test_count > len(rest):
            raise ValueError(
                f"pix3d.json has {n} {category!r} records: {train_count} train leave {len(rest)}, fewer than test_count = {test_count}"
            )
        rest = rest[len(rest) - test_count:]
    return {"train": train, "test": rest}


@dataclass
class _Model:
    """A posed-independent model: mesh normalised to its unit ball, the ball (model units), GT samples."""

    mesh: object
    centre: np.ndarray
    radius: float
    samples: np.ndarray  # (n_points, 3) float32, normalised model frame
    renderer: object = None


class Pix3DDataset(Dataset):
    """Items of one Pix3D category and split.

    Item: image (3, S, S) float32, mask (1, S, S) bool, K (4,) float32 of the crop, crop_box (3,),
    and the GT (has_gt): points (n_points, 3) float32 in the VIEW object frame (camera axes, origin
    at the model's bounding-ball centre, unit = its radius), R (3, 3) model -> view rotation, center
    (3,) camera-frame centre in object units, center_uvz (3,), depth (1, S, S) camera z in object
    units (0 off the model; zeros unless render_depth); plus category (int64 index into
    category_names, -1 if not one of ours), object (int64 JSON index), view (0), object_id (the img path).
    X_cam (object units) = points + center, as for SynthDataset.
    """

    def __init__(self, root: str | Path, split: str = "train", category: str = "chair", config: Pix3DConfig | None = None) -> None:
        from pc_from_image.data.adapters.shapenet import CATEGORY_NAMES

        if split not in PIX3D_SPLITS:
            raise ValueError(f"split must be one of {PIX3D_SPLITS}, got {split!r}")
        self.root = Path(root)
        self.config = config or Pix3DConfig()
        self.split = split
        self.category = category
        self.category_names = list(CATEGORY_NAMES)
        records = read_pix3d_json(self.root)
        indices = split_records(records, category, self.config.train_count, self.config.test_count)[split]
        self.missing_models = [i for i in indices if not self._model_file(records[i])]
        if self.missing_models and self.config.missing_model == "error":
            names = ", ".join(str(records[i].get("model")) for i in self.missing_models[:10])
            more = f" and {len(self.missing_models) - 10} more" if len(self.missing_models) > 10 else ""
            raise FileNotFoundError(
                f"{len(self.missing_models)} {split} records have no model file under {self.root}: {names}{more} "
                "(Pix3DConfig.missing_model='skip' drops them, 'keep' keeps them without GT)"
            )
        if self.config.missing_model == "skip":
            gone = set(self.missing_models)
            indices = [i for i in indices if i not in gone]
        self.indices = indices
        self.records = [records[i] for i in indices]
        self._models: OrderedDict[str, _Model] = OrderedDict()

    def __len__(self) -> int:
        return len(self.records)

    def __getstate__(self) -> dict:
        # DataLoader workers get the dataset pickled: loaded meshes and embree scenes stay behind.
        state = self.__dict__.copy()
        state["_models"] = OrderedDict()
        return state

    def _model_file(self, rec: dict) -> Path | None:
        model = rec.get("model")
        if not model:
            return None
        path = self.root / model
        return path if path.is_file() else None

    def _model(self, path: Path) -> _Model:
        from pc_from_image.data.adapters.meshes import load_part_mesh, normalise_to_unit_sphere
        from pc_from_image.data.gt import sample_surface_points

        key = str(path)
        if key in self._models:
            self._models.move_to_end(key)
            return self._models[key]
        mesh, centre, radius = normalise_to_unit_sphere(load_part_mesh(path, "none"))
        rel = path.relative_to(self.root).as_posix()
        rng = np.random.default_rng(np.random.SeedSequence([int(self.config.seed), zlib.crc32(rel.encode())]))
        samples, _ = sample_surface_points(mesh.mesh, self.config.n_points, rng)
        model = _Model(mesh.mesh, centre, radius, samples)
        self._models[key] = model
        while len(self._models) > _MODEL_CACHE:
            self._models.popitem(last=False)
        return model

    def load_view(self, i: int) -> tuple[dict, np.ndarray, np.ndarray, Intrinsics]:
        """Record i's (record, full rgb (H, W, 3) uint8, full mask (H, W) bool, full-image K).

        Decoded by io.images (module docstring): upright by the photo's EXIF orientation, unless
        the record's img_size is the stored size, which says the annotations (mask, pose, K) were
        made on the stored pixels. The mask is read in the photo's grid by io.images.mask_from_file.
        """
        rec = self.records[i]
        img_path = self.root / rec["img"]
        info = probe_photo(img_path)
        w, h = (int(v) for v in rec["img_size"])
        if info.stored_size == (w, h):
            info = info.as_stored()
        elif info.size != (w, h):
            raise ValueError(f"{img_path}: image is {info.stored_size[0]}x{info.stored_size[1]} but img_size says {w}x{h}")
        rgb = rgb_array(load_upright(info).image)
        mask = mask_from_file(self.root / rec["mask"], info)
        K = pix3d_intrinsics(float(rec["focal_length"]), w, h, self.config.sensor_fit)
        return rec, rgb, mask, K

    def __getitem__(self, index: int) -> dict:
        from pc_from_image.data.cameras import ViewCamera

        if not -len(self) <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        i = int(index) % len(self)
        rec, rgb, mask, K = self.load_view(i)
        if not mask.any():
            raise ValueError(f"{self.root / rec['mask']}: mask is empty")
        view: CroppedView = crop_to_mask(rgb, mask, K, self.config.crop)
        item = view_tensors(view)
        s = self.config.crop.size
        n = self.config.n_points
        points = np.zeros((n, 3), np.float32)
        R_view = np.eye(3)
        c = np.zeros(3)
        uvz = np.zeros(3)
        depth = np.zeros((s, s), np.float32)
        model_path = self._model_file(rec)
        if model_path is not None:
            model = self._model(model_path)
            R = check_rotation(rec["rot_mat"], self.config.rotation_tolerance)
            R_view, c = pix3d_view_pose(R, rec["trans_mat"], model.centre, model.radius)
            if not c[2] > 1.0:
                raise ValueError(f"{rec['img']}: the model's bounding ball is not in front of the camera (centre z = {c[2]:.3f} radii)")
            points = (model.samples.astype(np.float64) @ R_view.T).astype(np.float32)
            uvz = CenterParams.from_camera_point(c, view.K).as_vector()
            if self.config.render_depth:
                if model.renderer is None:
                    from pc_from_image.data.render import MeshRenderer

                    model.renderer = MeshRenderer(model.mesh)
                nan = math.nan
                depth = model.renderer.cast(ViewCamera(view.K, R_view, c, nan, nan, nan, nan)).depth
        cat = self.category_names.index(self.category) if self.category in self.category_names else -1
        item.update(
            {
                "depth": torch.from_numpy(np.asarray(depth, dtype=np.float32))[None],
                "points": torch.from_numpy(points),
                "R": torch.from_numpy(R_view.astype(np.float32)),
                "center": torch.from_numpy(np.asarray(c, dtype=np.float32)),
                "center_uvz": torch.from_numpy(np.asarray(uvz, dtype=np.float32)),
                "has_gt": torch.tensor(model_path is not None),
                "category": torch.tensor(cat, dtype=torch.int64),
                "object": torch.tensor(self.indices[i], dtype=torch.int64),
                "view": torch.tensor(0, dtype=torch.int64),
                "object_id": str(rec["img"]),
            }
        )
        return item
