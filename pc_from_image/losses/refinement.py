"""3D-2D refinement losses of the joint stage (paper §3.3, eqs. 2 and 3).

L_d (eq. 2): every valid partial point to its nearest full-cloud point, squared Euclidean,
one-sided. The paper sums over partial points; we average over each cloud's valid points
(then over the batch) so the weight does not depend on the crop size or the mask area.

L_p (eq. 3): full-cloud points projected with K into the crop; a point outside the silhouette
is penalised by its squared distance to the nearest silhouette pixel. The distance field is a
Euclidean distance transform of the mask's complement (scipy, no gradient: it depends on the
input mask only), sampled bilinearly at the projected point (differentiable w.r.t. the point).
Points beyond the image border take the border value plus their distance to the image
rectangle (an upper bound of the true distance, continuous across the border, and still
pulling inward). Distances are in units of half the crop side (2 / S per pixel), so that one
unit is about one object radius; the mean is over the N points (those inside contribute 0).

Coverage (ours, not in the paper): L_p is one-sided, so a cloud that shrinks inside the
silhouette pays nothing. ``coverage_loss`` is the reverse direction: every silhouette pixel
centre to its nearest projected (front) point, squared, in the same units, averaged over the
silhouette. Together the two are a 2D Chamfer between the silhouette and the cloud's projection.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy import ndimage
from torch.nn import functional as F

from pc_from_image.geometry.projection import object_to_camera, project
from pc_from_image.metrics.chamfer import nearest_sq_dists

_FRONT_EPS = 1e-3


def partial_to_full_loss(partial: torch.Tensor, valid: torch.Tensor, full: torch.Tensor) -> torch.Tensor:
    """L_d: mean over valid partial points of min_j |p_i - f_j|^2, averaged over clouds.

    partial: (B, P, 3), valid: (B, P) bool, full: (B, N, 3) -> scalar. Gradient reaches both
    clouds (``metrics.chamfer.nearest_sq_dists``: index without gradient, exact squared distance
    with it). Clouds without valid points are skipped; 0 if none has any.
    """
    if partial.dim() != 3 or partial.shape[2] != 3 or valid.shape != partial.shape[:2] or valid.dtype != torch.bool:
        raise ValueError(f"partial must be (B, P, 3) and valid (B, P) bool, got {tuple(partial.shape)}, {tuple(valid.shape)} {valid.dtype}")
    if full.dim() != 3 or full.shape[2] != 3 or full.shape[0] != partial.shape[0] or full.shape[1] == 0:
        raise ValueError(f"full must be (B={partial.shape[0]}, N > 0, 3), got {tuple(full.shape)}")
    d2 = nearest_sq_dists(partial, full, valid_a=valid)
    count = valid.sum(dim=1)
    has = count > 0
    if not bool(has.any()):
        return (partial * 0.0).sum() + (full * 0.0).sum()
    return (d2.sum(dim=1)[has] / count[has]).mean()


def silhouette_distance(mask: torch.Tensor) -> torch.Tensor:
    """Distance (pixels) from every pixel centre to the nearest silhouette pixel centre; 0 inside.

    mask: (B, H, W) bool -> (B, H, W) float32 on mask's device, no gradient. An empty mask gives
    all zeros (no silhouette, no constraint).
    """
    if mask.dim() != 3:
        raise ValueError(f"mask must be (B, H, W), got {tuple(mask.shape)}")
    m = (mask > 0.5 if mask.dtype != torch.bool else mask).detach().cpu().numpy()
    out = np.zeros(m.shape, dtype=np.float32)
    for i in range(m.shape[0]):
        if m[i].any():
            out[i] = ndimage.distance_transform_edt(~m[i])
    return torch.from_numpy(out).to(mask.device)


def sample_bilinear(field: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Bilinear value of a per-pixel field at continuous pixel coordinates.

    field: (B, H, W), pixel (u, v) holding the value at (u + 0.5, v + 0.5); uv: (B, N, 2).
    Returns (B, N); coordinates beyond the outermost pixel centres take the edge values.
    Differentiable w.r.t. uv (and field).
    """
    if field.dim() != 3 or uv.dim() != 3 or uv.shape[2] != 2 or uv.shape[0] != field.shape[0]:
        raise ValueError(f"field must be (B, H, W) and uv (B, N, 2), got {tuple(field.shape)}, {tuple(uv.shape)}")
    h, w = field.shape[1:]
    size = torch.tensor([w, h], dtype=uv.dtype, device=uv.device)
    grid = (2.0 * uv / size - 1.0)[:, None]  # align_corners=False: -1 / +1 are the outer pixel edges
    out = F.grid_sample(field[:, None].to(uv.dtype), grid, mode="bilinear", padding_mode="border", align_corners=False)
    return out[:, 0, 0]


def outside_image_distance(uv: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Euclidean distance (pixels) from uv (B, N, 2) to the image rectangle [0, W] x [0, H]; 0 inside."""
    du = F.relu(-uv[..., 0]) + F.relu(uv[..., 0] - width)
    dv = F.relu(-uv[..., 1]) + F.relu(uv[..., 1] - height)
    r2 = du.pow(2) + dv.pow(2)
    # sqrt has an infinite derivative at 0; inside the image the distance is exactly 0 anyway.
    return torch.where(r2 > 0, torch.sqrt(r2.clamp(min=1e-30)), torch.zeros_like(r2))


def silhouette_penalty(uv: torch.Tensor, dist: torch.Tensor) -> torch.Tensor:
    """Distance (pixels) of projected points to the silhouette: uv (B, N, 2), dist (B, H, W) -> (B, N)."""
    h, w = dist.shape[1:]
    return sample_bilinear(dist, uv) + outside_image_distance(uv, h, w)


def _silhouette_bhw(mask: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) or (B, H, W) silhouette -> (B, H, W)."""
    if mask.dim() == 4:
        if mask.shape[1] != 1:
            raise ValueError(f"mask must be (B, 1, H, W) or (B, H, W), got {tuple(mask.shape)}")
        return mask[:, 0]
    return mask


def projection_loss(
    points: torch.Tensor,
    center: torch.Tensor,
    K: torch.Tensor,
    mask: torch.Tensor,
    dist: torch.Tensor | None = None,
) -> torch.Tensor:
    """L_p for object-frame points.

    points: (B, N, 3) object frame; center: (B, 3) (u_c, v_c, z_c); K: (B, 4) crop intrinsics;
    mask: (B, 1, H, W) or (B, H, W) silhouette; dist: optional precomputed
    ``silhouette_distance(mask)`` (B, H, W). Returns the scalar mean over points and batch of
    (2 / max(H, W) * distance)^2. Points at or behind the camera (z <= 1e-3) are left out.
    """
    mask = _silhouette_bhw(mask)
    if dist is None:
        dist = silhouette_distance(mask)
    if dist.shape != mask.shape:
        raise ValueError(f"dist must have the mask's shape {tuple(mask.shape)}, got {tuple(dist.shape)}")
    cam = object_to_camera(points, center, K)
    uv = project(cam, K)
    scale = 2.0 / max(mask.shape[1:])
    pen = (scale * silhouette_penalty(uv, dist.to(points.dtype))).pow(2)
    front = cam[..., 2] > _FRONT_EPS
    pen = torch.where(front, pen, torch.zeros_like(pen))
    return pen.mean()


def coverage_loss(points: torch.Tensor, center: torch.Tensor, K: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean over silhouette pixels of (2 / max(H, W) * distance to the nearest projected point)^2.

    points: (B, N, 3) object frame; center: (B, 3); K: (B, 4) crop intrinsics; mask: (B, 1, H, W)
    or (B, H, W). Pixel (u, v) has its centre at (u + 0.5, v + 0.5). Points at or behind the camera
    are left out; an image with an empty mask or no point in front is skipped (0 if all are).
    Differentiable w.r.t. points and center (nearest index without gradient).
    """
    mask = _silhouette_bhw(mask)
    if mask.dim() != 3 or mask.shape[0] != points.shape[0]:
        raise ValueError(f"mask must be (B={points.shape[0]}, H, W), got {tuple(mask.shape)}")
    on = mask > 0.5 if mask.dtype != torch.bool else mask
    cam = object_to_camera(points, center, K)
    uv = project(cam, K)
    front = cam[..., 2] > _FRONT_EPS
    counts = on.flatten(1).sum(1)
    n_pix = int(counts.max()) if counts.numel() else 0
    if n_pix == 0:
        return (points * 0.0).sum()
    pix = torch.zeros(points.shape[0], n_pix, 3, dtype=points.dtype, device=points.device)
    valid_pix = torch.zeros(points.shape[0], n_pix, dtype=torch.bool, device=points.device)
    for b in range(points.shape[0]):
        vu = torch.nonzero(on[b]).to(points.dtype)  # (P, 2) rows (v, u)
        pix[b, : len(vu), 0] = vu[:, 1] + 0.5
        pix[b, : len(vu), 1] = vu[:, 0] + 0.5
        valid_pix[b, : len(vu)] = True
    keep = (counts > 0) & front.any(1)
    if not bool(keep.any()):
        return (points * 0.0).sum()
    flat_uv = torch.cat([uv, torch.zeros_like(uv[..., :1])], dim=-1)
    d2 = nearest_sq_dists(pix[keep], flat_uv[keep], valid_a=valid_pix[keep], valid_b=front[keep])
    scale2 = (2.0 / max(mask.shape[1:])) ** 2
    return (scale2 * d2.sum(1) / counts[keep].to(d2.dtype)).mean()
