"""Named normalisation protocols applied to a (prediction, ground truth) pair before measuring.

- ``object``: the object frame of this project (docs/geometry.md): the ground-truth cloud's exact
  minimum enclosing ball (Welzl, pc_from_image.geometry.bounding_sphere) is moved to the origin and
  scaled to radius 1, and the *same* similarity transform is applied to the prediction, so a
  prediction's offset or scale error stays visible. A GT cloud sampled from a mesh already normalised to
  its unit bounding sphere is changed only by the sampling's slack (its ball is slightly smaller than
  the mesh's). Distance unit: the GT bounding-sphere radius. IoU grid: [-1, 1]^3.
- ``pix3d``: as Pix3D's evaluation (Sun et al. 2018; xingyuansun/pix3d eval/eval.py,
  load_pts_from_list): *each* cloud independently is translated so its axis-aligned bounding-box
  centre is at the origin and scaled so the longest bounding-box side is 1. Translation and scale
  errors of the prediction are therefore not measured. Distance unit: the longest bbox side.
  IoU grid: [-0.5, 0.5]^3.
- ``none``: the clouds as given (already in the object frame). IoU grid: [-1, 1]^3.

Rotation is never changed (clouds are view-centred).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_from_image.geometry.bounding_sphere import minimum_ball
from pc_from_image.metrics.validation import as_cloud


@dataclass(frozen=True)
class Protocol:
    """A normalisation protocol and the IoU grid that goes with it."""

    name: str  # protocol name, as accepted by normalize_pair
    grid_lo: float  # lower bound of the IoU voxel grid on every axis, in normalised units
    grid_hi: float  # upper bound of the IoU voxel grid on every axis, in normalised units
    unit: str  # what a distance of 1 means after normalisation


PROTOCOLS: dict[str, Protocol] = {
    "object": Protocol("object", -1.0, 1.0, "ground-truth bounding-sphere radius"),
    "pix3d": Protocol("pix3d", -0.5, 0.5, "longest bounding-box side (each cloud its own)"),
    "none": Protocol("none", -1.0, 1.0, "input units (clouds used as given)"),
}


def get_protocol(name: str) -> Protocol:
    """name -> Protocol; ValueError listing the valid names otherwise."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown normalisation protocol {name!r}; valid: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name]


def bbox_normalize(points) -> np.ndarray:
    """points: (N, 3) -> (N, 3) with bbox centre at 0 and longest bbox side 1 (Pix3D)."""
    pts = as_cloud("points", points)
    lo, hi = pts.min(0), pts.max(0)
    side = float((hi - lo).max())
    if side <= 0:
        raise ValueError("all points coincide: the bounding box has no extent, cannot normalise")
    return (pts - (lo + hi) / 2) / side


def sphere_transform(gt) -> tuple[np.ndarray, float]:
    """gt: (M, 3) -> (centre (3,), radius) of its exact minimum enclosing ball; ValueError if radius 0."""
    centre, radius = minimum_ball(as_cloud("gt", gt))
    if not radius > 0:
        raise ValueError("all ground-truth points coincide: the bounding sphere has radius 0")
    return np.asarray(centre, dtype=np.float64), float(radius)


def normalize_pair(pred, gt, protocol: str = "object") -> tuple[np.ndarray, np.ndarray]:
    """pred: (N, 3), gt: (M, 3), protocol name -> (pred', gt') float64 in the protocol's frame."""
    proto = get_protocol(protocol)
    p, g = as_cloud("pred", pred), as_cloud("gt", gt)
    if proto.name == "object":
        centre, radius = sphere_transform(g)
        return (p - centre) / radius, (g - centre) / radius
    if proto.name == "pix3d":
        return bbox_normalize(p), bbox_normalize(g)
    return p.copy(), g.copy()
