"""ShapeNetCore v1 / v2 trees: the 13 synsets, the 3D-R2N2 split and mesh loading into our canonical frame.

    v1: <root>/<synset>/<model_id>/model.obj
    v2: <root>/<synset>/<model_id>/models/model_normalized.obj

Axis conventions, from the READMEs shipped with the releases: v1 OBJs are "pre-aligned so that
the up direction is the +Y axis, and the front is the +X axis"; v2 OBJs so that "the up
direction is the +Y axis, and the front is the -Z axis". Our canonical frame is +y up, front +z,
so v1 is turned by -90 degrees about y ((x, y, z) -> (-z, y, x)) and v2 by 180 degrees
((x, y, z) -> (-x, y, -z)); both are proper rotations, never mirrors. Then the mesh is moved and
scaled to its exact minimum bounding ball = the unit sphere at the origin.

3D-R2N2 split (Choy et al. 2016, lib/config.py TRAIN/TEST.DATASET_PORTION = [0, 0.8] / [0.8, 1]
with lib/data_io.py slicing models[int(n * a):int(n * b)]): per synset the model ids are sorted,
the first int(0.8 * n) are train and the rest test; there is no validation split.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pc_from_image.data.adapters.meshes import PartMesh, load_part_mesh, normalise_to_unit_sphere, transform_mesh

SYNSETS = {
    "airplane": "02691156",
    "bench": "02828884",
    "cabinet": "02933112",
    "car": "02958343",
    "chair": "03001627",
    "display": "03211117",
    "lamp": "03636649",
    "loudspeaker": "03691459",
    "rifle": "04090263",
    "sofa": "04256520",
    "table": "04379243",
    "telephone": "04401088",
    "watercraft": "04530566",
}
CATEGORY_NAMES = tuple(SYNSETS)  # the 13 names in the order of data.shapes.CATEGORIES
CATEGORY_OF_SYNSET = {synset: name for name, synset in SYNSETS.items()}
VERSIONS = ("v1", "v2")
MODEL_FILES = {"v1": "model.obj", "v2": "models/model_normalized.obj"}
# canonical = TO_CANONICAL[version] @ shapenet vertex
TO_CANONICAL = {
    "v1": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),  # front +x -> +z
    "v2": np.diag([-1.0, 1.0, -1.0]),  # front -z -> +z
}
R2N2_TRAIN_FRACTION = 0.8


def synset_of(category: str) -> str:
    """ShapeNet synset id (WordNet 3.0 offset) of one of our 13 category names."""
    if category not in SYNSETS:
        raise ValueError(f"unknown category {category!r}; choose from {', '.join(CATEGORY_NAMES)}")
    return SYNSETS[category]


def category_of(synset: str) -> str:
    """Our category name of one of the 13 3D-R2N2 synsets."""
    if synset not in CATEGORY_OF_SYNSET:
        raise ValueError(f"synset {synset!r} is not one of the 13 3D-R2N2 synsets ({', '.join(CATEGORY_OF_SYNSET)})")
    return CATEGORY_OF_SYNSET[synset]


def r2n2_train_count(n: int) -> int:
    """Models of a synset with n models that are train: int(0.8 * n), the float product truncated as R2N2 does."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    return int(int(n) * R2N2_TRAIN_FRACTION)


def r2n2_splits(model_ids: list[str]) -> dict[str, str]:
    """'train' / 'test' for every model id of one synset (sorted ids, first int(0.8 n) train)."""
    ids = sorted(model_ids)
    if len(set(ids)) != len(ids):
        raise ValueError("model ids contain duplicates")
    n_train = r2n2_train_count(len(ids))
    return {mid: ("train" if rank < n_train else "test") for rank, mid in enumerate(ids)}


@functools.lru_cache(maxsize=64)
def model_ids(root: str, synset: str) -> tuple[str, ...]:
    """Sorted model directory names of one synset folder (hidden entries and files skipped).

    Cached per process: the rank of a model in this list is its object index, in the parent
    and in every worker alike.
    """
    folder = Path(root, synset)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: no such synset folder")
    with os.scandir(folder) as it:
        return tuple(sorted(e.name for e in it if e.is_dir() and not e.name.startswith(".")))


@dataclass(frozen=True)
class ShapeNetModel:
    """One model directory: index = rank of model_id among the synset's sorted ids; split by R2N2;
    path = its OBJ for the tree's version; exists = whether that OBJ is there."""

    category: str
    synset: str
    model_id: str
    index: int
    split: str
    path: str
    exists: bool


@dataclass(frozen=True)
class ShapeNetTree:
    """The models of the selected categories of one ShapeNetCore tree."""

    root: Path
    version: str
    categories: tuple[str, ...]
    models: tuple[ShapeNetModel, ...]

    def present(self) -> list[ShapeNetModel]:
        return [m for m in self.models if m.exists]

    def missing(self) -> list[ShapeNetModel]:
        return [m for m in self.models if not m.exists]

    def count(self, category: str) -> int:
        """Model directories of one category (with or without their OBJ)."""
        return sum(1 for m in self.models if m.category == category)


def model_path(root: str | Path, synset: str, model_id: str, version: str) -> Path:
    if version not in VERSIONS:
        raise ValueError(f"version must be one of {VERSIONS}, got {version!r}")
    return Path(root, synset, model_id, MODEL_FILES[version])


def detect_version(root: str | Path, synsets: list[str]) -> str:
    """'v1' or 'v2' from which OBJ layout the model folders hold; ValueError if neither or both."""
    found = {v: 0 for v in VERSIONS}
    for synset in synsets:
        for mid in model_ids(str(root), synset):
            for v in VERSIONS:
                found[v] += model_path(root, synset, mid, v).is_file()
    if found["v1"] and found["v2"]:
        raise ValueError(
            f"{root} mixes ShapeNetCore v1 ({found['v1']} model.obj) and v2 ({found['v2']} "
            "models/model_normalized.obj) layouts; pass the version explicitly"
        )
    for v in VERSIONS:
        if found[v]:
            return v
    raise ValueError(
        f"{root}: no <synset>/<model_id>/model.obj (v1) or <synset>/<model_id>/models/model_normalized.obj (v2) found"
    )


def scan_shapenet(root: str | Path, version: str = "auto", categories: tuple[str, ...] | list[str] | None = None) -> ShapeNetTree:
    """List the models of a ShapeNetCore tree with their indices and R2N2 splits.

    categories: our names (None = every one of the 13 whose synset folder exists). A model folder
    without its OBJ keeps its place in the split (the split is over model ids) but is `exists=False`.
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such ShapeNet folder")
    model_ids.cache_clear()  # a fresh listing per scan; shape functions called later in this process reuse it
    if version not in ("auto", *VERSIONS):
        raise ValueError(f"version must be 'auto', 'v1' or 'v2', got {version!r}")
    if categories:
        cats = [c for c in CATEGORY_NAMES if c in set(categories)]
        unknown = [c for c in categories if c not in SYNSETS]
        if unknown:
            raise ValueError(f"unknown categories {unknown}; choose from {', '.join(CATEGORY_NAMES)}")
        absent = [c for c in cats if not Path(root, SYNSETS[c]).is_dir()]
        if absent:
            raise FileNotFoundError(f"{root}: no synset folder for {', '.join(f'{c} ({SYNSETS[c]})' for c in absent)}")
    else:
        cats = [c for c in CATEGORY_NAMES if Path(root, SYNSETS[c]).is_dir()]
        if not cats:
            raise FileNotFoundError(f"{root}: none of the 13 synset folders ({', '.join(CATEGORY_OF_SYNSET)}) exists")
    synsets = [SYNSETS[c] for c in cats]
    if version == "auto":
        version = detect_version(root, synsets)
    models = []
    for cat, synset in zip(cats, synsets):
        ids = model_ids(str(root), synset)
        splits = r2n2_splits(list(ids))
        for index, mid in enumerate(ids):
            path = model_path(root, synset, mid, version)
            models.append(ShapeNetModel(cat, synset, mid, index, splits[mid], str(path), path.is_file()))
    return ShapeNetTree(root, version, tuple(cats), tuple(models))


def load_shapenet_mesh(
    path: str | Path, version: str, part_split: str = "material", canonicalize: bool = True
) -> tuple[PartMesh, np.ndarray, float]:
    """A ShapeNet OBJ in our canonical frame (+y up, front +z if canonicalize), unit bounding sphere.

    Returns (mesh, centre (3,), radius): canonical = (TO_CANONICAL[version] @ v - centre) / radius
    (without the rotation when canonicalize is False).
    """
    if version not in VERSIONS:
        raise ValueError(f"version must be one of {VERSIONS}, got {version!r}")
    mesh = load_part_mesh(path, part_split)
    if canonicalize:
        mesh = transform_mesh(mesh, TO_CANONICAL[version])
    return normalise_to_unit_sphere(mesh)


@dataclass(frozen=True)
class AdapterShape:
    """What data.synth.render_object needs from a shape function."""

    mesh: object
    part_ids: np.ndarray
    part_names: list[str]
    variant: dict


@dataclass(frozen=True)
class ShapeNetShapes:
    """Shape function for data.synth: (category, index, seed) -> the index-th model of the synset.

    Holds only the tree's root and settings, so it pickles small for worker processes; the index
    is resolved through the cached sorted directory listing (model_ids).
    """

    root: str
    version: str
    part_split: str = "material"
    canonicalize: bool = True

    def __call__(self, category: str, index: int, seed: int) -> AdapterShape:
        synset = synset_of(category)
        ids = model_ids(self.root, synset)
        if not 0 <= index < len(ids):
            raise ValueError(f"{category}: index {index} out of range for {len(ids)} models")
        mid = ids[index]
        path = model_path(self.root, synset, mid, self.version)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: missing")
        mesh, centre, radius = load_shapenet_mesh(path, self.version, self.part_split, self.canonicalize)
        variant = {
            "source": "shapenet",
            "version": self.version,
            "synset": synset,
            "model_id": mid,
            "canonicalized": bool(self.canonicalize),
            "normalisation": {"centre": [float(x) for x in centre], "radius": float(radius)},
        }
        return AdapterShape(mesh.mesh, mesh.part_ids, mesh.part_names, variant)
