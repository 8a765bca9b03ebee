"""Synthetic views are framed exactly as preprocessing frames a photo: the square crop around the mask."""

from __future__ import annotations

import numpy as np
import pytest

from pc_from_image.data.config import SynthConfig
from pc_from_image.data.synth import render_object
from pc_from_image.geometry.crop import mask_bbox


@pytest.mark.parametrize("category", ["rifle", "chair", "lamp"])
def test_views_are_square_crops_around_the_silhouette(category):
    cfg = SynthConfig(size=64, objects_per_category=1, gt_points=16384, crop_margin=0.1,
                      camera=SynthConfig().camera.__class__(views=4))
    rec = render_object(category, 0, cfg)
    for v in range(rec.mask.shape[0]):
        x0, y0, x1, y1 = mask_bbox(rec.mask[v])
        longest = max(x1 - x0, y1 - y0)
        # the longer side spans S / (1 + 2 margin) pixels, up to the virtual frame's quantisation
        assert abs(longest - 64 / 1.2) <= 2.0, (v, longest)
        # centred: equal free space on both sides of the longer axis, within a pixel or two
        if x1 - x0 >= y1 - y0:
            assert abs(x0 - (64 - x1)) <= 2
        else:
            assert abs(y0 - (64 - y1)) <= 2


def test_cropped_depth_back_projects_onto_the_gt_surface():
    from scipy.spatial import cKDTree

    cfg = SynthConfig(size=48, objects_per_category=1, gt_points=16384, crop_margin=0.1,
                      camera=SynthConfig().camera.__class__(views=2))
    rec = render_object("table", 1, cfg)
    tree = cKDTree(rec.points.astype(np.float64))
    for v in range(2):
        fx, fy, cx, cy = rec.K[v]
        vs, us = np.nonzero(rec.mask[v])
        z = rec.depth[v][vs, us].astype(np.float64)
        x_cam = np.stack([(us + 0.5 - cx) / fx * z, (vs + 0.5 - cy) / fy * z, z], axis=1)
        x_canon = (x_cam - rec.c[v]) @ rec.R[v]  # R is orthonormal: inverse of X_cam = R X + c
        d, _ = tree.query(x_canon)
        # GT samples are 16k points on the surface: the visible points sit within sampling spacing
        assert np.median(d) < 0.03
