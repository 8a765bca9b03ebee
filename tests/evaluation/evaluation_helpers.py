"""Tiny data and random-init checkpoints for the evaluation tests (also used by tests/cli/test_evaluate.py).

Data: the procedural shape set through data.synth.synthesize, 1 object of each of 2 categories,
3 views, 32 x 32, every object in the test split. Checkpoints: a network of a few ten thousand
parameters on 32 x 32 crops predicting 64 points, written by training.checkpoint.save_checkpoint.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from tiny_model import TINY_OVERRIDES

CATEGORIES = ("chair", "table")
VIEWS = 3


def make_eval_data(root: Path, size: int = 32) -> Path:
    """1 chair + 1 table, VIEWS views each, all in the test split."""
    from pc_from_image.data.config import SplitConfig, SynthConfig
    from pc_from_image.data.synth import synthesize

    base = SynthConfig()
    cfg = SynthConfig(
        seed=0,
        size=size,
        objects_per_category=1,
        categories=CATEGORIES,
        camera=dataclasses.replace(base.camera, views=VIEWS),
        split=SplitConfig(train=0.0, val=0.0, rule="sorted"),
    )
    synthesize(root, cfg)
    return root


def make_eval_checkpoint(path: Path, stage: str = "joint", seed: int = 0) -> Path:
    """A random-init checkpoint of the network `pcfi train --stage STAGE` would train (tiny config)."""
    import torch

    from pc_from_image.training.checkpoint import build_model, save_checkpoint
    from pc_from_image.training.config import TrainConfig
    from pc_from_image.training.stages import model_config_for, model_kind

    train_cfg = TrainConfig(stage=stage, data="unused", out="unused", overrides=dict(TINY_OVERRIDES))
    model_cfg = model_config_for(train_cfg)
    torch.manual_seed(seed)
    kind = model_kind(stage)
    model = build_model(kind, model_cfg)
    payload = {
        "model_kind": kind,
        "stage": stage,
        "config": {"model": model_cfg.to_dict(), "train": train_cfg.to_dict()},
        "preprocessing": model_cfg.preprocessing(),
        "model": model.state_dict(),
        "optimizer": {},
        "scaler": None,
        "step": 7,
        "rng": {},
        "metrics": {},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_checkpoint(path, payload)


def make_eval_pix3d(root: Path, records: int = 3, width: int = 96, height: int = 80) -> Path:
    """A Pix3D folder (pix3d.json, img/, mask/, model/) with ``records`` chair records of box models.

    Pose: rot_mat a yaw about +y, trans_mat (0, 0, 3); the mask is the box's exact silhouette (the
    convex hull of its projected corners) under the adapter's convention
    X_opencv = diag(-1, -1, 1) (R v + t), f_px = focal_mm W / 32, principal point at the centre.
    """
    import json
    import math

    import cv2
    import numpy as np
    import trimesh
    from PIL import Image

    recs = []
    for n in range(records):
        model_rel = f"model/chair/BOX_{n}/model.obj"
        box = trimesh.creation.box(extents=(0.5 + 0.1 * n, 0.9, 0.5))
        (root / model_rel).parent.mkdir(parents=True, exist_ok=True)
        box.export(root / model_rel)
        yaw = math.radians(25.0 + 40.0 * n)
        rot = np.array([[math.cos(yaw), 0, math.sin(yaw)], [0, 1, 0], [-math.sin(yaw), 0, math.cos(yaw)]])
        trans = np.array([0.05 * n, 0.0, 3.0])
        focal_mm = 40.0
        f = focal_mm * width / 32.0
        cam = (box.vertices @ rot.T + trans) * np.array([-1.0, -1.0, 1.0])
        uv = np.stack([f * cam[:, 0] / cam[:, 2] + width / 2, f * cam[:, 1] / cam[:, 2] + height / 2], axis=1) - 0.5
        mask = np.zeros((height, width), np.uint8)
        cv2.fillConvexPoly(mask, cv2.convexHull(np.round(uv).astype(np.int32)), 255)
        rgb = np.full((height, width, 3), 40, np.uint8)
        rgb[mask > 0] = (200, 160, 60)
        img_rel, mask_rel = f"img/chair/{n:04d}.png", f"mask/chair/{n:04d}.png"
        for rel, arr in ((img_rel, rgb), (mask_rel, mask)):
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(arr).save(root / rel)
        recs.append({
            "img": img_rel, "mask": mask_rel, "category": "chair", "img_size": [width, height], "model": model_rel,
            "focal_length": focal_mm, "rot_mat": rot.tolist(), "trans_mat": trans.tolist(),
        })
    (root / "pix3d.json").write_text(json.dumps(recs))
    return root
