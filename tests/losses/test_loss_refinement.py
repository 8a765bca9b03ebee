import math

import pytest
import torch

from pc_from_image.losses.refinement import (
    outside_image_distance,
    partial_to_full_loss,
    projection_loss,
    sample_bilinear,
    silhouette_distance,
    silhouette_penalty,
)


def test_partial_to_full_matches_loop():
    torch.manual_seed(0)
    partial = torch.randn(3, 20, 3, dtype=torch.float64)
    full = torch.randn(3, 7, 3, dtype=torch.float64)
    valid = torch.rand(3, 20) > 0.5
    valid[2] = False  # a cloud without valid points is skipped
    per_cloud = []
    for b in range(2):
        ds = [min(float(((partial[b, i] - full[b, j]) ** 2).sum()) for j in range(7)) for i in range(20) if valid[b, i]]
        per_cloud.append(sum(ds) / len(ds))
    assert math.isclose(partial_to_full_loss(partial, valid, full).item(), sum(per_cloud) / 2, rel_tol=1e-12)


def test_partial_to_full_gradient_matches_min_formulation():
    torch.manual_seed(1)
    partial = torch.randn(2, 30, 3, dtype=torch.float64, requires_grad=True)
    full = torch.randn(2, 9, 3, dtype=torch.float64, requires_grad=True)
    valid = torch.ones(2, 30, dtype=torch.bool)
    partial_to_full_loss(partial, valid, full).backward()
    g_p, g_f = partial.grad.clone(), full.grad.clone()
    partial.grad = full.grad = None
    ref = ((partial[:, :, None] - full[:, None]) ** 2).sum(-1).min(dim=2).values.mean(dim=1).mean()
    ref.backward()
    assert torch.allclose(g_p, partial.grad) and torch.allclose(g_f, full.grad)


def test_silhouette_distance_brute_force():
    mask = torch.zeros(2, 6, 7, dtype=torch.bool)
    mask[0, 1:3, 2:4] = True
    mask[0, 5, 6] = True
    got = silhouette_distance(mask)
    ys, xs = torch.nonzero(mask[0], as_tuple=True)
    for v in range(6):
        for u in range(7):
            want = min(math.hypot(u - x, v - y) for x, y in zip(xs.tolist(), ys.tolist()))
            assert math.isclose(got[0, v, u].item(), want, rel_tol=1e-6, abs_tol=1e-6)
    assert bool((got[1] == 0).all())  # empty silhouette: no constraint


def _bilinear_loop(field, x, y):
    """Reference: value at continuous (x, y), pixel (u, v) holding field[v, u] at (u + 0.5, v + 0.5)."""
    h, w = field.shape
    px = min(max(x - 0.5, 0.0), w - 1.0)
    py = min(max(y - 0.5, 0.0), h - 1.0)
    x0, y0 = min(int(math.floor(px)), w - 2), min(int(math.floor(py)), h - 2)
    ax, ay = px - x0, py - y0
    return (
        field[y0, x0] * (1 - ax) * (1 - ay)
        + field[y0, x0 + 1] * ax * (1 - ay)
        + field[y0 + 1, x0] * (1 - ax) * ay
        + field[y0 + 1, x0 + 1] * ax * ay
    )


def test_sample_bilinear_matches_loop():
    torch.manual_seed(3)
    field = torch.rand(2, 5, 8, dtype=torch.float64)
    uv = torch.rand(2, 40, 2, dtype=torch.float64) * torch.tensor([10.0, 7.0], dtype=torch.float64) - 1.0
    got = sample_bilinear(field, uv)
    for b in range(2):
        for n in range(40):
            want = _bilinear_loop(field[b], uv[b, n, 0].item(), uv[b, n, 1].item())
            assert math.isclose(got[b, n].item(), float(want), rel_tol=1e-9, abs_tol=1e-12)
    # at a pixel centre it is the pixel value
    centre = torch.tensor([[[3.5, 2.5]]], dtype=torch.float64)
    assert math.isclose(sample_bilinear(field[:1], centre).item(), field[0, 2, 3].item(), rel_tol=1e-12)


def test_outside_image_distance():
    uv = torch.tensor([[[5.0, 5.0], [-3.0, 2.0], [13.0, -4.0], [4.0, 11.0]]])
    assert torch.allclose(outside_image_distance(uv, 10, 10), torch.tensor([[0.0, 3.0, 5.0, 1.0]]))


def test_gradcheck_silhouette_penalty():
    torch.manual_seed(4)
    mask = torch.zeros(1, 9, 9, dtype=torch.bool)
    mask[0, 3:6, 2:5] = True
    dist = silhouette_distance(mask).double()
    # Points away from pixel-centre lines (where bilinear has kinks), some outside the image.
    uv = torch.tensor([[[1.23, 7.31], [8.17, 4.62], [-2.27, 3.13], [11.41, 12.36], [4.33, 4.21]]], dtype=torch.float64)
    uv.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda q: silhouette_penalty(q, dist), (uv,), eps=1e-6, atol=1e-7)
    assert torch.autograd.gradcheck(lambda q: sample_bilinear(dist, q), (uv,), eps=1e-6, atol=1e-7)


def _project_loop(point, K, center):
    """Pixel (u, v) of one object-frame point, or None at or behind the camera: the reference of
    object_to_camera + project, written out."""
    fx, fy, cx, cy = K
    u_c, v_c, z_c = center
    c = [(u_c - cx) / fx * z_c, (v_c - cy) / fy * z_c, z_c]
    x, y, z = (point[i] + c[i] for i in range(3))
    if z <= 1e-3:
        return None
    return fx * x / z + cx, fy * y / z + cy


def test_projection_loss_matches_loop():
    torch.manual_seed(5)
    s = 16
    mask = torch.zeros(2, 1, s, s)
    mask[0, 0, 4:12, 5:11] = 1
    mask[1, 0, 2:9, 3:14] = 1
    K = torch.tensor([[20.0, 22.0, 8.0, 8.5], [18.0, 18.0, 7.5, 8.0]], dtype=torch.float64)
    center = torch.tensor([[8.2, 7.9, 3.0], [7.0, 8.4, 2.5]], dtype=torch.float64)
    points = torch.randn(2, 30, 3, dtype=torch.float64) * 0.8
    points[1, 0] = torch.tensor([0.0, 0.0, -5.0], dtype=torch.float64)  # behind the camera: left out
    got = projection_loss(points, center, K, mask)
    dist = silhouette_distance(mask[:, 0]).double()
    total, n_out, n_off_image = 0.0, 0, 0
    for b in range(2):
        for n in range(30):
            uv = _project_loop(points[b, n].tolist(), K[b].tolist(), center[b].tolist())
            if uv is None:
                continue
            u, v = uv
            out = math.hypot(max(-u, 0, u - s), max(-v, 0, v - s))
            d = float(_bilinear_loop(dist[b], u, v)) + out
            total += (2.0 / s * d) ** 2
            n_out += d > 0
            n_off_image += out > 0
    assert n_out >= 10 and n_off_image >= 2  # the case exercises both the field and the border term
    assert math.isclose(got.item(), total / 60, rel_tol=1e-9)


def test_projection_loss_zero_inside_and_pulls_outside_points_in():
    s = 16
    mask = torch.zeros(1, 1, s, s)
    mask[0, 0, 4:12, 4:12] = 1
    K = torch.tensor([[16.0, 16.0, 8.0, 8.0]])
    center = torch.tensor([[8.0, 8.0, 2.0]])
    inside = torch.tensor([[[0.1, -0.2, 0.0], [0.0, 0.0, 0.5]]])
    assert projection_loss(inside, center, K, mask).item() == 0.0
    outside = torch.tensor([[[1.2, 0.0, 0.0]]], requires_grad=True)  # projects to u = 17.6, beyond the border
    loss = projection_loss(outside, center, K, mask)
    loss.backward()
    assert loss.item() > 0 and outside.grad[0, 0, 0].item() > 0  # descent moves x towards the silhouette
    with pytest.raises(ValueError, match="dist must have the mask's shape"):
        projection_loss(inside, center, K, mask, dist=torch.zeros(1, 8, 8))


def test_gradcheck_projection_loss_wrt_points_and_center():
    torch.manual_seed(6)
    s = 12
    mask = torch.zeros(1, 1, s, s)
    mask[0, 0, 3:8, 4:9] = 1
    K = torch.tensor([[14.0, 15.0, 6.1, 5.9]], dtype=torch.float64)
    dist = silhouette_distance(mask[:, 0]).double()
    points = (torch.randn(1, 12, 3, dtype=torch.float64) * 0.9).requires_grad_(True)
    center = torch.tensor([[6.3, 5.7, 2.7]], dtype=torch.float64, requires_grad=True)
    assert projection_loss(points, center, K, mask, dist).item() > 0
    assert torch.autograd.gradcheck(lambda p, c: projection_loss(p, c, K, mask, dist), (points, center), eps=1e-6, atol=1e-7)


def test_scaling_the_scene_about_the_camera_leaves_lp_and_shrinks_ld():
    """Why fine-tuning detaches the centre: scale s about the camera maps z_c -> s z_c and object
    points P -> s P; the projection (L_p) does not change and L_d scales by s^2, so with a
    trainable z_c the self-supervised terms alone are minimised by shrinking the scene."""
    torch.manual_seed(7)
    s_img = 16
    mask = torch.zeros(1, 1, s_img, s_img)
    mask[0, 0, 3:12, 5:11] = 1
    K = torch.tensor([[18.0, 18.0, 8.0, 8.0]], dtype=torch.float64)
    center = torch.tensor([[8.3, 7.6, 3.0]], dtype=torch.float64)
    full = torch.randn(1, 40, 3, dtype=torch.float64) * 0.7
    partial = torch.randn(1, 25, 3, dtype=torch.float64) * 0.7
    valid = torch.ones(1, 25, dtype=torch.bool)
    lp, ld = projection_loss(full, center, K, mask), partial_to_full_loss(partial, valid, full)
    assert lp.item() > 0 and ld.item() > 0
    for scale in (0.5, 0.2):
        shrunk = center.clone()
        shrunk[:, 2] *= scale
        assert math.isclose(projection_loss(scale * full, shrunk, K, mask).item(), lp.item(), rel_tol=1e-9)
        assert math.isclose(partial_to_full_loss(scale * partial, valid, scale * full).item(), scale**2 * ld.item(), rel_tol=1e-9)


def test_coverage_loss_matches_loop_and_has_gradients():
    from pc_from_image.losses.refinement import coverage_loss

    torch.manual_seed(8)
    s = 12
    mask = torch.zeros(2, 1, s, s)
    mask[0, 0, 3:9, 4:10] = 1
    mask[1, 0, 1:5, 2:11] = 1
    K = torch.tensor([[14.0, 15.0, 6.1, 5.9], [13.0, 13.0, 6.0, 6.2]], dtype=torch.float64)
    center = torch.tensor([[6.3, 5.7, 2.7], [5.8, 6.1, 3.1]], dtype=torch.float64)
    points = torch.randn(2, 9, 3, dtype=torch.float64) * 0.6
    points[0, 0] = torch.tensor([0.0, 0.0, -5.0], dtype=torch.float64)  # behind the camera: left out
    got = coverage_loss(points, center, K, mask)
    want = []
    for b in range(2):
        proj = [uv for n in range(9) if (uv := _project_loop(points[b, n].tolist(), K[b].tolist(), center[b].tolist())) is not None]
        total, count = 0.0, 0
        for v in range(s):
            for u in range(s):
                if mask[b, 0, v, u] > 0:
                    total += min((u + 0.5 - pu) ** 2 + (v + 0.5 - pv) ** 2 for pu, pv in proj) * (2.0 / s) ** 2
                    count += 1
        want.append(total / count)
    assert math.isclose(got.item(), sum(want) / 2, rel_tol=1e-9)
    # A cloud that shrinks inside the silhouette pays L_p = 0 but coverage > 0, and more as it shrinks.
    shrunk = [coverage_loss(f * points[1:, 1:], center[1:], K[1:], mask[1:]).item() for f in (1.0, 0.3, 0.05)]
    assert shrunk[0] < shrunk[1] < shrunk[2]
    p = points.clone().requires_grad_(True)
    c = center.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda p, c: coverage_loss(p, c, K, mask), (p, c), eps=1e-6, atol=1e-7)
    assert coverage_loss(points, center, K, torch.zeros_like(mask)).item() == 0.0
