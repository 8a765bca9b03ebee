"""Object files, manifest and object-level splits."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pc_from_image.data.config import SplitConfig, SynthConfig
from pc_from_image.data.format import (
    FORMAT_VERSION,
    ObjectRecord,
    assign_splits,
    encode_object,
    hash_unit,
    object_id,
    object_relpath,
    read_manifest,
    read_object,
    remove_stale_temps,
    write_manifest,
    write_object,
)


def fake_record(views: int = 3, size: int = 13, n: int = 64, seed: int = 0) -> ObjectRecord:
    """Random record; S = 13 is deliberately not a multiple of 8 (mask bit packing)."""
    rng = np.random.default_rng(seed)
    mask = rng.uniform(size=(views, size, size)) < 0.4
    depth = np.where(mask, rng.uniform(2, 4, mask.shape), 0).astype(np.float32)
    q, _ = np.linalg.qr(rng.normal(size=(views, 3, 3)))
    return ObjectRecord(
        object_id=object_id("chair", 7),
        category="chair",
        index=7,
        seed=seed,
        rgb=rng.integers(0, 256, (views, size, size, 3), dtype=np.uint8),
        depth=depth,
        mask=mask,
        K=rng.uniform(10, 20, (views, 4)),
        R=q,
        c=rng.normal(size=(views, 3)),
        view_params=rng.uniform(size=(views, 4)),
        light=rng.normal(size=(views, 3)),
        backgrounds=["plain", "noise", "clutter"][:views] + ["plain"] * max(0, views - 3),
        points=rng.normal(size=(n, 3)).astype(np.float32),
        point_parts=rng.integers(0, 4, n).astype(np.int16),
        part_names=["seat", "back", "leg", "arm"],
        variant={"base": "four_legs", "arms": True, "seat_width": 0.5, "count": np.int64(4)},
    )


def test_round_trip_is_exact(tmp_path):
    rec = fake_record()
    path = tmp_path / object_relpath("chair", 7)
    size = write_object(path, rec)
    assert path.stat().st_size == size
    back = read_object(path)
    for name in ("rgb", "depth", "mask", "K", "R", "c", "view_params", "light", "points", "point_parts"):
        a, b = getattr(rec, name), getattr(back, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert (back.object_id, back.category, back.index, back.seed) == ("chair-00007", "chair", 7, 0)
    assert back.backgrounds == rec.backgrounds and back.part_names == rec.part_names
    assert back.variant == {"base": "four_legs", "arms": True, "seat_width": 0.5, "count": 4}


def test_file_is_a_plain_npz_without_pickles(tmp_path):
    path = tmp_path / "x.npz"
    write_object(path, fake_record())
    with np.load(path, allow_pickle=False) as z:
        assert {"rgb", "depth", "mask_bits", "K", "R", "c", "points", "meta"} <= set(z.files)
        assert json.loads(str(z["meta"]))["format_version"] == FORMAT_VERSION


def test_same_record_same_bytes_and_fixed_timestamps():
    a = encode_object(fake_record(seed=1))
    b = encode_object(fake_record(seed=1))
    assert a == b
    assert encode_object(fake_record(seed=2)) != a
    with zipfile.ZipFile(io.BytesIO(a)) as zf:
        assert {zi.date_time for zi in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_validation_rejects_wrong_layouts(tmp_path):
    rec = fake_record()
    rec.depth = rec.depth.astype(np.float16)
    with pytest.raises(ValueError, match="depth must be"):
        write_object(tmp_path / "bad.npz", rec)
    rec = fake_record()
    rec.backgrounds = ["plain"]
    with pytest.raises(ValueError, match="backgrounds"):
        encode_object(rec)
    assert not list(tmp_path.iterdir())  # nothing written, not even a temp file


def test_interrupted_write_leaves_no_file(tmp_path, monkeypatch):
    path = tmp_path / "objects" / "chair" / "chair-00007.npz"

    def half_then_crash(self, data):
        with open(self, "wb") as f:
            f.write(data[: len(data) // 2])
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "write_bytes", half_then_crash)
    with pytest.raises(KeyboardInterrupt):
        write_object(path, fake_record())
    monkeypatch.undo()
    assert not path.exists()
    assert not list(path.parent.iterdir())  # the temp file is cleaned up too


def test_remove_stale_temps_only_touches_temps(tmp_path):
    folder = tmp_path / "objects" / "chair"
    folder.mkdir(parents=True)
    (folder / ".chair-00001.npz.abc123.tmp.npz").write_bytes(b"half")
    keep = folder / "chair-00002.npz"
    keep.write_bytes(b"x")
    assert remove_stale_temps(tmp_path) == 1
    assert [p.name for p in folder.iterdir()] == ["chair-00002.npz"]


def test_read_object_rejects_other_format_versions(tmp_path):
    path = tmp_path / "x.npz"
    write_object(path, fake_record())
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    meta = json.loads(str(np.load(io.BytesIO(members["meta.npy"]))))
    meta["format_version"] = FORMAT_VERSION + 1
    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps(meta)))
    members["meta.npy"] = buf.getvalue()
    with zipfile.ZipFile(path, "w") as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    with pytest.raises(ValueError, match="re-render"):
        read_object(path)


def test_hash_split_is_by_object_stable_and_near_the_fractions():
    cfg = SplitConfig(train=0.7, val=0.2)
    objs = [(cat, i) for cat in ("chair", "table") for i in range(1500)]
    splits = assign_splits(objs, seed=3, cfg=cfg)
    assert len(splits) == 3000 and set(splits.values()) == {"train", "val", "test"}
    frac = {s: sum(v == s for v in splits.values()) / 3000 for s in ("train", "val", "test")}
    assert abs(frac["train"] - 0.7) < 0.03 and abs(frac["val"] - 0.2) < 0.03 and abs(frac["test"] - 0.1) < 0.03
    # a smaller data set is a prefix: every object keeps its split when more are added
    small = assign_splits(objs[:100], seed=3, cfg=cfg)
    assert all(splits[k] == v for k, v in small.items())
    # the split follows the object's hash, and the seed changes it
    for oid, s in list(splits.items())[:50]:
        u = hash_unit(3, oid)
        assert s == ("train" if u < 0.7 else "val" if u < 0.9 else "test")
    other = assign_splits(objs, seed=4, cfg=cfg)
    assert sum(other[k] != v for k, v in splits.items()) > 300


def test_sorted_split_counts_are_exact_per_category():
    cfg = SplitConfig(train=0.8, val=0.1, rule="sorted")
    objs = [(cat, i) for cat in ("chair", "lamp") for i in range(20)]
    splits = assign_splits(objs, seed=0, cfg=cfg)
    for cat in ("chair", "lamp"):
        got = [splits[object_id(cat, i)] for i in range(20)]
        assert got == ["train"] * 16 + ["val"] * 2 + ["test"] * 2


def test_split_config_validation():
    with pytest.raises(ValueError, match="fractions"):
        SplitConfig(train=0.9, val=0.2)
    with pytest.raises(ValueError, match="rule"):
        SplitConfig(rule="random")
    assert SplitConfig(train=0.8, val=0.1).test == pytest.approx(0.1)


def test_manifest_round_trip_and_checks(tmp_path):
    cfg = SynthConfig(seed=5, size=32, objects_per_category=2, categories=("chair",))
    write_manifest(tmp_path, {"format": "pcfi-synth", "format_version": FORMAT_VERSION, "config": cfg.to_dict(), "splits": {}})
    m = read_manifest(tmp_path)
    assert SynthConfig.from_dict(m["config"]) == cfg
    write_manifest(tmp_path, {"format": "pcfi-synth", "format_version": 99})
    with pytest.raises(ValueError, match="v99"):
        read_manifest(tmp_path)
    with pytest.raises(FileNotFoundError, match="manifest"):
        read_manifest(tmp_path / "nowhere")


def test_config_from_dict_rejects_unknown_fields():
    d = SynthConfig().to_dict()
    d["camera"]["zoom"] = 2
    with pytest.raises(ValueError, match="zoom"):
        SynthConfig.from_dict(d)
    with pytest.raises(ValueError, match="gt_points"):
        SynthConfig(gt_points=1000)
