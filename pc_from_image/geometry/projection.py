"""Batched, differentiable pinhole back-projection and projection (docs/geometry.md).

Conventions: OpenCV camera frame (x right, y down, z forward); pixel (u, v) has its centre
at continuous coordinates (u + 0.5, v + 0.5); K is a (B, 4) tensor [fx, fy, cx, cy] in
pixels of the image the depth map belongs to.

Object frame: view-centred (camera axes), origin at the object's bounding-sphere centre,
unit = bounding-sphere radius. The centre is parametrised per image by
`center = (u_c, v_c, z_c)`: its continuous pixel coordinates and its depth in object units.
Its camera-frame position (object units) is C = ((u_c - cx) / fx * z_c, (v_c - cy) / fy * z_c, z_c),
and an object-frame point is P_obj = P_cam / radius - C.
"""

from __future__ import annotations

from typing import Sequence

import torch

DEFAULT_PROJECT_EPS = 1e-6


def _check_K(K: torch.Tensor, batch: int | None = None) -> None:
    if not isinstance(K, torch.Tensor) or K.dim() != 2 or K.shape[1] != 4:
        shape = tuple(K.shape) if isinstance(K, torch.Tensor) else type(K)
        raise ValueError(f"K must be a (B, 4) tensor [fx, fy, cx, cy], got {shape}")
    if batch is not None and K.shape[0] != batch:
        raise ValueError(f"K has batch {K.shape[0]}, expected {batch}")


def _check_center(center: torch.Tensor, batch: int) -> None:
    if not isinstance(center, torch.Tensor) or center.dim() != 2 or center.shape != (batch, 3):
        shape = tuple(center.shape) if isinstance(center, torch.Tensor) else type(center)
        raise ValueError(f"center must be a ({batch}, 3) tensor (u_c, v_c, z_c), got {shape}")


def _check_depth_mask(depth: torch.Tensor, mask: torch.Tensor) -> None:
    if not isinstance(depth, torch.Tensor) or depth.dim() != 3:
        shape = tuple(depth.shape) if isinstance(depth, torch.Tensor) else type(depth)
        raise ValueError(f"depth must be a (B, H, W) tensor, got {shape}")
    if not isinstance(mask, torch.Tensor) or mask.shape != depth.shape or mask.dtype != torch.bool:
        desc = (tuple(mask.shape), mask.dtype) if isinstance(mask, torch.Tensor) else type(mask)
        raise ValueError(f"mask must be a bool tensor of the depth's shape {tuple(depth.shape)}, got {desc}")


def _check_points(points: torch.Tensor, batch: int | None = None) -> None:
    if not isinstance(points, torch.Tensor) or points.dim() != 3 or points.shape[2] != 3:
        shape = tuple(points.shape) if isinstance(points, torch.Tensor) else type(points)
        raise ValueError(f"points must be a (B, N, 3) tensor, got {shape}")
    if batch is not None and points.shape[0] != batch:
        raise ValueError(f"points have batch {points.shape[0]}, expected {batch}")


def pixel_centers(height: int, width: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """Continuous coordinates of every pixel centre: (H, W, 2) with [..., 0] = u + 0.5, [..., 1] = v + 0.5."""
    if height <= 0 or width <= 0:
        raise ValueError(f"height and width must be positive, got {height}x{width}")
    u = torch.arange(width, device=device, dtype=dtype) + 0.5
    v = torch.arange(height, device=device, dtype=dtype) + 0.5
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    return torch.stack((uu, vv), dim=-1)


def stack_intrinsics(intrinsics: Sequence, device=None, dtype=torch.float32) -> torch.Tensor:
    """(B, 4) tensor [fx, fy, cx, cy] from a sequence of camera.Intrinsics."""
    if len(intrinsics) == 0:
        raise ValueError("need at least one Intrinsics")
    return torch.tensor([[k.fx, k.fy, k.cx, k.cy] for k in intrinsics], device=device, dtype=dtype)


def _rays(height: int, width: int, K: torch.Tensor) -> torch.Tensor:
    """Ray directions with z = 1 through every pixel centre: (B, H*W, 3)."""
    uv = pixel_centers(height, width, device=K.device, dtype=K.dtype).reshape(1, -1, 2)
    fx, fy, cx, cy = (K[:, i : i + 1] for i in range(4))
    x = (uv[..., 0] - cx) / fx
    y = (uv[..., 1] - cy) / fy
    return torch.stack((x, y, torch.ones_like(x)), dim=-1)


def backproject(depth: torch.Tensor, mask: torch.Tensor, K: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Camera-frame points of the masked pixels.

    depth: (B, H, W) z-depth (not ray length). mask: (B, H, W) bool. K: (B, 4).
    Returns points (B, H*W, 3), row-major pixel order, with X = (u + 0.5 - cx) * Z / fx,
    Y = (v + 0.5 - cy) * Z / fy, Z = depth; rows outside the mask are exactly zero (and carry
    no gradient, even if the depth there is inf or nan); valid (B, H*W) bool = mask flattened.
    """
    _check_depth_mask(depth, mask)
    b, h, w = depth.shape
    _check_K(K, b)
    valid = mask.reshape(b, h * w)
    z = torch.where(valid, depth.reshape(b, h * w), torch.zeros((), dtype=depth.dtype, device=depth.device))
    return _rays(h, w, K.to(depth.dtype)) * z.unsqueeze(-1), valid


def backproject_list(depth: torch.Tensor, mask: torch.Tensor, K: torch.Tensor) -> list[torch.Tensor]:
    """Like backproject, but one (n_i, 3) tensor of the valid points per batch item."""
    points, valid = backproject(depth, mask, K)
    return [points[i][valid[i]] for i in range(points.shape[0])]


def center_camera_position(center: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """Camera-frame position (object units) of the centre (u_c, v_c, z_c): (B, 3) -> (B, 3)."""
    _check_K(K)
    _check_center(center, K.shape[0])
    u_c, v_c, z_c = center.unbind(-1)
    fx, fy, cx, cy = K.to(center.dtype).unbind(-1)
    return torch.stack(((u_c - cx) / fx * z_c, (v_c - cy) / fy * z_c, z_c), dim=-1)


def center_from_camera_point(c: torch.Tensor, K: torch.Tensor, radius: torch.Tensor | float = 1.0) -> torch.Tensor:
    """(u_c, v_c, z_c) of a camera-frame centre c: (B, 3) -> (B, 3); z_c = c_z / radius.

    c must lie in front of the camera (c_z > 0). radius: scalar or (B,) bounding-sphere radius
    in c's units (u_c, v_c do not depend on it).
    """
    _check_K(K)
    _check_center(c, K.shape[0])
    if not bool((c[:, 2] > 0).all()):
        raise ValueError(f"centre must be in front of the camera (z > 0), got z = {c[:, 2].tolist()}")
    fx, fy, cx, cy = K.to(c.dtype).unbind(-1)
    x, y, z = c.unbind(-1)
    return torch.stack((fx * x / z + cx, fy * y / z + cy, z / radius), dim=-1)


def backproject_object(
    depth_rel: torch.Tensor, mask: torch.Tensor, K: torch.Tensor, center: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Object-frame points of the masked pixels from depth relative to the object centre.

    depth_rel: (B, H, W) z-depth minus the centre's depth, in object units. mask: (B, H, W) bool.
    K: (B, 4). center: (B, 3) (u_c, v_c, z_c).
    Returns points (B, H*W, 3) = backproject(z_c + depth_rel) - C(center), zero outside the
    mask, and valid (B, H*W) bool.
    """
    _check_depth_mask(depth_rel, mask)
    b, h, w = depth_rel.shape
    _check_K(K, b)
    _check_center(center, b)
    valid = mask.reshape(b, h * w)
    zero = torch.zeros((), dtype=depth_rel.dtype, device=depth_rel.device)
    d = torch.where(valid, depth_rel.reshape(b, h * w), zero)
    z = center[:, 2:3].to(depth_rel.dtype) + d
    cam = _rays(h, w, K.to(depth_rel.dtype)) * z.unsqueeze(-1)
    obj = cam - center_camera_position(center.to(depth_rel.dtype), K).unsqueeze(1)
    return torch.where(valid.unsqueeze(-1), obj, zero), valid


def _radius(radius: torch.Tensor | float, ref: torch.Tensor) -> torch.Tensor | float:
    """Scalar stays scalar; a (B,) tensor broadcasts over (B, N, 3)."""
    if isinstance(radius, torch.Tensor) and radius.dim() > 0:
        if radius.shape != (ref.shape[0],):
            raise ValueError(f"radius must be a scalar or ({ref.shape[0]},), got {tuple(radius.shape)}")
        return radius.to(ref.dtype).reshape(-1, 1, 1)
    return radius


def object_to_camera(
    points: torch.Tensor, center: torch.Tensor, K: torch.Tensor, radius: torch.Tensor | float = 1.0
) -> torch.Tensor:
    """Object-frame points (B, N, 3) -> camera frame (B, N, 3) in the units of radius.

    P_cam = radius * (P_obj + C(center)); radius 1 keeps object units.
    """
    _check_points(points, K.shape[0] if isinstance(K, torch.Tensor) else None)
    c = center_camera_position(center.to(points.dtype), K)
    return _radius(radius, points) * (points + c.unsqueeze(1))


def camera_to_object(
    points: torch.Tensor, center: torch.Tensor, K: torch.Tensor, radius: torch.Tensor | float = 1.0
) -> torch.Tensor:
    """Camera-frame points (B, N, 3), in the units of radius -> object frame (B, N, 3).

    P_obj = P_cam / radius - C(center).
    """
    _check_points(points, K.shape[0] if isinstance(K, torch.Tensor) else None)
    c = center_camera_position(center.to(points.dtype), K)
    return points / _radius(radius, points) - c.unsqueeze(1)


def project(points: torch.Tensor, K: torch.Tensor, eps: float = DEFAULT_PROJECT_EPS) -> torch.Tensor:
    """Continuous pixel coordinates of camera-frame points: (B, N, 3) -> uv (B, N, 2).

    u = fx * X / Z + cx, v = fy * Y / Z + cy (the centre of pixel (i, j) projects to (i + 0.5, j + 0.5)).
    Z is clamped to >= eps so the result stays finite: points at or behind the camera
    project as if at depth eps (far outside any image, no gradient w.r.t. their Z); mask them
    with `points[..., 2] > eps` where that matters.
    """
    _check_K(K)
    _check_points(points, K.shape[0])
    if not eps > 0:
        raise ValueError(f"eps must be > 0, got {eps}")
    fx, fy, cx, cy = (K.to(points.dtype)[:, i : i + 1] for i in range(4))
    z = points[..., 2].clamp(min=eps)
    return torch.stack((fx * points[..., 0] / z + cx, fy * points[..., 1] / z + cy), dim=-1)


def project_object(
    points: torch.Tensor, center: torch.Tensor, K: torch.Tensor, eps: float = DEFAULT_PROJECT_EPS
) -> torch.Tensor:
    """Continuous pixel coordinates of object-frame points: (B, N, 3) -> (B, N, 2)."""
    return project(object_to_camera(points, center, K), K, eps=eps)
