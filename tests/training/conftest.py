"""Tiny data sets and network configs for the training tests (a few seconds of CPU in all)."""

from __future__ import annotations

import dataclasses
import errno
import os
import types
from pathlib import Path

import numpy as np
import pytest

from tiny_model import TINY_OVERRIDES

"""A network of a few ten thousand parameters on 32 x 32 crops (N = 64 points)."""


def _box_shape(category: str, index: int, seed: int):
    import trimesh

    rng = np.random.default_rng([seed, index])
    mesh = trimesh.creation.box(extents=rng.uniform(0.4, 1.0, size=3))
    mesh.apply_scale(0.999 / np.linalg.norm(mesh.vertices, axis=1).max())
    return types.SimpleNamespace(mesh=mesh, part_ids=np.zeros(len(mesh.faces), int), part_names=["body"], variant={})


def make_dataset(root: Path, objects: int = 4, views: int = 2, size: int = 32) -> Path:
    """Boxes rendered by the data helper's synthesize(): objects-1 train objects, 1 val object."""
    from pc_from_image.data.config import SplitConfig, SynthConfig
    from pc_from_image.data.synth import synthesize

    base = SynthConfig()
    cfg = SynthConfig(
        seed=0,
        size=size,
        objects_per_category=objects,
        categories=("box",),
        camera=dataclasses.replace(base.camera, views=views),
        split=SplitConfig(train=(objects - 1) / objects, val=1 / objects, rule="sorted"),
    )
    synthesize(root, cfg, shape_fn=_box_shape, category_names=("box",))
    return root


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> Path:
    """3 train objects x 2 views + 1 val object x 2 views, 32 x 32."""
    return make_dataset(tmp_path_factory.mktemp("data") / "boxes")


@pytest.fixture(scope="session")
def tiny_overrides() -> dict:
    """TINY_OVERRIDES (tests copy it, never modify it)."""
    return dict(TINY_OVERRIDES)


@pytest.fixture
def joint_run(tiny_data, tiny_overrides):
    """out -> out/last.pt: one joint step of the tiny network on tiny_data (a checkpoint to export, calibrate, ...)."""
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.loop import train

    def run(out: Path) -> Path:
        train(TrainConfig(stage="joint", data=str(tiny_data), out=str(out), overrides=tiny_overrides, steps=1, batch_size=2,
                          eval_every=0, progress=False))
        return out / "last.pt"

    return run


@pytest.fixture
def config_json_disk_full(monkeypatch):
    """Arms a full disk for run folders' config.json: the write of its temporary file (``.config.json.*``)
    puts down half the bytes, then fails with ENOSPC; every other Path.write_bytes is left alone."""
    real = Path.write_bytes

    def write_bytes(self, data):
        if not self.name.startswith(".config.json."):
            return real(self, data)
        real(self, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
