"""Tiny configs and analytically rendered ellipsoids for the model tests."""

from __future__ import annotations

import math

import pytest
import torch

from pc_from_image.config import CompletionConfig, DepthNetConfig, ModelConfig, PCNConfig, PSGNConfig


def tiny_config(size: int = 32, k: int = 16, m: int = 32, u: int = 2, norm: str = "batch") -> ModelConfig:
    """A network small enough for unit tests: S = 32, width 1/8, k = 16, N = m u^2."""
    return ModelConfig(
        depth=DepthNetConfig(input_size=size, width=0.125, norm=norm, center_hidden=16),
        completion=CompletionConfig(
            grid_k=k, width=0.125, num_keypoints=m, patch_u=u, num_points=m * u * u, folding_hidden=(32, 32), norm=norm
        ),
        pcn=PCNConfig(width=0.125, max_input_points=128),
        psgn=PSGNConfig(width=0.125, deconv_grid=4, num_points=m * u * u),
    ).validate()


def rotation(axis_angle: tuple[float, float, float]) -> torch.Tensor:
    """(3, 3) float64 rotation matrix (Rodrigues)."""
    v = torch.tensor(axis_angle, dtype=torch.float64)
    theta = float(v.norm())
    if theta == 0:
        return torch.eye(3, dtype=torch.float64)
    k = v / theta
    kx = torch.tensor([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]], dtype=torch.float64)
    return torch.eye(3, dtype=torch.float64) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx


def render_ellipsoid(axes, axis_angle, size: int, focal: float, offset=(0.0, 0.0), z_c: float = 3.3, n_gt: int = 512):
    """Ray-cast an ellipsoid (largest semi-axis 1, so its bounding sphere is the unit sphere).

    Returns a dict with image (3, S, S) (normal shading, roughly zero-mean), mask (1, S, S),
    K (4,), gt_depth_rel (1, S, S), gt_center (3,) = (u_c, v_c, z_c), gt_points (n_gt, 3) object
    frame, all float32. The centre sits at camera position (offset * z_c, z_c).
    """
    a = torch.tensor(axes, dtype=torch.float64)
    a = a / a.max()
    r = rotation(axis_angle)
    c = torch.tensor([offset[0] * z_c, offset[1] * z_c, z_c], dtype=torch.float64)
    cx = cy = size / 2.0
    uu, vv = torch.meshgrid(torch.arange(size, dtype=torch.float64) + 0.5, torch.arange(size, dtype=torch.float64) + 0.5, indexing="xy")
    d = torch.stack([(uu - cx) / focal, (vv - cy) / focal, torch.ones_like(uu)], -1)  # (S, S, 3), z = 1
    # Ellipsoid {x : |diag(1/a) R^T (x - c)| = 1}; ray x = t d.
    q_d = (d @ r) / a
    q_c = (r.T @ c) / a
    qa = (q_d * q_d).sum(-1)
    qb = -2 * (q_d * q_c).sum(-1)
    qc = (q_c * q_c).sum() - 1
    disc = qb * qb - 4 * qa * qc
    hit = disc > 0
    t = (-qb - torch.sqrt(disc.clamp(min=0))) / (2 * qa)
    z = torch.where(hit, t, torch.zeros_like(t))
    x = d * z[..., None] - c
    normal = ((x @ r) / a**2) @ r.T
    normal = normal / normal.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    shade = torch.where(hit[..., None], 0.5 * normal, torch.zeros_like(normal))
    g = torch.Generator().manual_seed(0)
    s = torch.randn(n_gt, 3, generator=g, dtype=torch.float64)
    s = s / s.norm(dim=1, keepdim=True)
    gt = (s * a) @ r.T
    return {
        "image": shade.permute(2, 0, 1).float(),
        "mask": hit[None].float(),
        "K": torch.tensor([focal, focal, cx, cy], dtype=torch.float32),
        "gt_depth_rel": torch.where(hit, z - z_c, torch.zeros_like(z))[None].float(),
        "gt_center": torch.tensor([focal * offset[0] + cx, focal * offset[1] + cy, z_c], dtype=torch.float32),
        "gt_points": gt.float(),
    }


def ellipsoid_batch(size: int = 32, focal: float = 40.0) -> dict[str, torch.Tensor]:
    """Four different ellipsoids as one batch (keys as in ``render_ellipsoid``, stacked)."""
    specs = [
        ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0)),
        ((1.0, 0.35, 0.35), (0.0, 0.0, 0.6), (0.02, -0.01)),
        ((0.4, 1.0, 0.5), (0.5, 0.3, 0.0), (-0.02, 0.02)),
        ((0.8, 0.3, 1.0), (0.2, 0.9, 0.1), (0.0, 0.03)),
    ]
    samples = [render_ellipsoid(ax, aa, size, focal, off) for ax, aa, off in specs]
    return {key: torch.stack([s[key] for s in samples]) for key in samples[0]}


@pytest.fixture
def tiny() -> ModelConfig:
    return tiny_config()


@pytest.fixture
def ellipsoids() -> dict[str, torch.Tensor]:
    return ellipsoid_batch()


@pytest.fixture
def make_config():
    """The ``tiny_config`` factory, for tests that need variants."""
    return tiny_config

