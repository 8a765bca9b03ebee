"""SynthDataset: documented shapes and dtypes, view-frame GT, splits, preload modes, subsets."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import trimesh
from torch.utils.data import DataLoader

from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.dataset import SynthDataset
from pc_from_image.data.format import read_object
from pc_from_image.data.synth import synthesize
from pc_from_image.geometry.projection import backproject

NAMES = ("box", "ball", "rod")


def toy_shape(category: str, index: int, seed: int):
    rng = np.random.default_rng([seed, NAMES.index(category), index])
    if category == "box":
        mesh = trimesh.creation.box(extents=rng.uniform(0.5, 1.0, 3))
    elif category == "ball":
        mesh = trimesh.creation.icosphere(2, radius=rng.uniform(0.5, 1.0))
    else:
        mesh = trimesh.creation.cylinder(radius=0.2, height=rng.uniform(1.0, 2.0))
    mesh.apply_scale(1.0 / np.linalg.norm(mesh.vertices, axis=1).max())
    ids = (np.arange(len(mesh.faces)) % 2).astype(np.int64)
    return SimpleNamespace(mesh=mesh, part_ids=ids, part_names=("a", "b"), variant={"i": index})


CFG = SynthConfig(
    seed=1,
    size=16,
    objects_per_category=4,
    categories=("box", "ball"),
    split=SplitConfig(train=0.5, val=0.25, rule="sorted"),  # 2 / 1 / 1 objects per category
    camera=dataclasses.replace(SynthConfig().camera, views=3),
)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    summary = synthesize(root, CFG, shape_fn=toy_shape, category_names=NAMES)
    assert summary.written == 8 and not summary.failed
    return root


def test_item_shapes_and_dtypes(root):
    ds = SynthDataset(root, "train", n_points=512)
    assert len(ds) == 4 * 3  # 2 objects per category x 2 categories x 3 views
    item = ds[5]
    expect = {
        "image": ((3, 16, 16), torch.float32),
        "mask": ((1, 16, 16), torch.bool),
        "depth": ((1, 16, 16), torch.float32),
        "K": ((4,), torch.float32),
        "R": ((3, 3), torch.float32),
        "center": ((3,), torch.float32),
        "center_uvz": ((3,), torch.float32),
        "points": ((512, 3), torch.float32),
        "category": ((), torch.int64),
        "object": ((), torch.int64),
        "view": ((), torch.int64),
    }
    for key, (shape, dtype) in expect.items():
        assert tuple(item[key].shape) == shape and item[key].dtype == dtype, key
    assert 0.0 <= item["image"].min() and item["image"].max() <= 1.0
    assert isinstance(item["object_id"], str)
    assert ds.category_names[int(item["category"])] == item["object_id"].split("-")[0]
    assert int(item["view"]) == 5 % 3 and int(item["object"]) == 5 // 3


def test_item_matches_the_object_file_and_view_frame_gt(root):
    ds = SynthDataset(root, "train", n_points=300)
    for index in (0, 4, 11):
        item = ds[index]
        o, v = ds.locate(index)
        rec = read_object(root / ds.objects[o]["file"])
        np.testing.assert_array_equal(item["image"].numpy(), rec.rgb[v].transpose(2, 0, 1) / np.float32(255.0))
        np.testing.assert_array_equal(item["mask"][0].numpy(), rec.mask[v])
        np.testing.assert_array_equal(item["depth"][0].numpy(), rec.depth[v])
        # GT points in the VIEW object frame: R @ X_canon of the first n stored samples
        expect = rec.points[:300].astype(np.float64) @ rec.R[v].T
        np.testing.assert_allclose(item["points"].numpy(), expect, atol=1e-6)
        np.testing.assert_allclose(item["center"].numpy(), rec.c[v], atol=1e-6)
        # the visible surface (depth back-projected with K) sits among the view-frame GT points
        pts, valid = backproject(item["depth"].double(), item["mask"], item["K"][None].double())
        visible = pts[0][valid[0]] - item["center"].double()
        gt = torch.from_numpy(rec.points.astype(np.float64) @ rec.R[v].T)
        nearest = torch.cdist(visible, gt).min(dim=1).values
        assert nearest.max() < 0.1  # 16384 samples on a unit object are ~0.02 apart
        # center_uvz is the projection of the centre and its depth
        k = item["K"].double()
        c = item["center"].double()
        np.testing.assert_allclose(item["center_uvz"].numpy(),
                                   [k[0] * c[0] / c[2] + k[2], k[1] * c[1] / c[2] + k[3], c[2]], rtol=1e-6)


def test_splits_are_disjoint_by_object_and_cover_the_set(root):
    ids = {s: {e["id"] for e in SynthDataset(root, s, preload=False).objects} for s in ("train", "val", "test")}
    assert not (ids["train"] & ids["val"]) and not (ids["train"] & ids["test"]) and not (ids["val"] & ids["test"])
    assert len(ids["train"] | ids["val"] | ids["test"]) == 8
    assert [len(ids[s]) for s in ("train", "val", "test")] == [4, 2, 2]


def test_preload_modes_agree(root):
    a = SynthDataset(root, "val", preload=True)
    b = SynthDataset(root, "val", preload=False)
    c = SynthDataset(root, "val", preload="memmap")
    c2 = SynthDataset(root, "val", preload="memmap")  # second time: reuses the cache files
    assert len(a) == len(b) == len(c) == len(c2) == 6
    for i in range(len(a)):
        x, y, z, w = a[i], b[i], c[i], c2[i]
        for key in x:
            if key == "object_id":
                assert x[key] == y[key] == z[key] == w[key]
            else:
                assert torch.equal(x[key], y[key]) and torch.equal(x[key], z[key]) and torch.equal(x[key], w[key]), key
    assert len(list((root / "cache").iterdir())) == 1


def test_subset_and_category_filter(root):
    ds = SynthDataset(root, "train")
    sub = ds.subset(["ball"])
    assert len(sub) == 2 * 3
    assert all(ds.category_names[int(sub[i]["category"])] == "ball" for i in range(len(sub)))
    only = SynthDataset(root, "train", categories=["box"])
    assert len(only) == 6 and {e["category"] for e in only.objects} == {"box"}
    with pytest.raises(ValueError, match="unknown categories"):
        ds.subset(["boat"])
    with pytest.raises(ValueError, match="rod"):
        SynthDataset(root, "train", categories=["rod"])  # a known name that this data set does not hold


def test_dataloader_batches(root):
    batch = next(iter(DataLoader(SynthDataset(root, "train", n_points=64), batch_size=4, shuffle=False)))
    assert batch["image"].shape == (4, 3, 16, 16) and batch["points"].shape == (4, 64, 3) and len(batch["object_id"]) == 4


def test_argument_validation(root):
    with pytest.raises(ValueError, match="split"):
        SynthDataset(root, "training")
    with pytest.raises(ValueError, match="n_points"):
        SynthDataset(root, "train", n_points=100000)
    with pytest.raises(ValueError, match="preload"):
        SynthDataset(root, "train", preload="disk")
    with pytest.raises(IndexError):
        SynthDataset(root, "test")[6]
