"""Back-projection / projection / object frame: exact round trips, naive references, gradchecks."""

import numpy as np
import pytest
import torch

from pc_from_image.geometry import (
    CenterParams,
    Intrinsics,
    backproject,
    backproject_list,
    backproject_object,
    camera_to_object,
    center_camera_position,
    center_from_camera_point,
    object_to_camera,
    pixel_centers,
    project,
    project_object,
    stack_intrinsics,
)

D = torch.float64


def _random_K(gen, b, h, w):
    """(B, 4) intrinsics, each item different, principal point anywhere near the image."""
    f = 20.0 + 80.0 * torch.rand(b, 2, generator=gen, dtype=D)
    c = torch.stack((w * torch.rand(b, generator=gen, dtype=D), h * torch.rand(b, generator=gen, dtype=D)), -1)
    return torch.cat((f, c), -1)


def test_pixel_centers():
    uv = pixel_centers(2, 3, dtype=D)
    assert uv.shape == (2, 3, 2)
    for v in range(2):
        for u in range(3):
            assert uv[v, u].tolist() == [u + 0.5, v + 0.5]


def test_backproject_matches_naive_loops():
    gen = torch.Generator().manual_seed(1)
    b, h, w = 3, 4, 5
    K = _random_K(gen, b, h, w)
    depth = 0.5 + torch.rand(b, h, w, generator=gen, dtype=D)
    mask = torch.rand(b, h, w, generator=gen) > 0.4
    points, valid = backproject(depth, mask, K)
    assert points.shape == (b, h * w, 3) and valid.shape == (b, h * w)
    for i in range(b):
        Kinv = np.linalg.inv(Intrinsics(*K[i].tolist(), w, h).matrix())
        for v in range(h):
            for u in range(w):
                n = v * w + u
                assert bool(valid[i, n]) == bool(mask[i, v, u])
                want = Kinv @ np.array([u + 0.5, v + 0.5, 1.0]) * float(depth[i, v, u])
                if not mask[i, v, u]:
                    want = np.zeros(3)
                np.testing.assert_allclose(points[i, n].numpy(), want, rtol=1e-12, atol=1e-12)
    listed = backproject_list(depth, mask, K)
    assert [len(p) for p in listed] == mask.reshape(b, -1).sum(1).tolist()
    torch.testing.assert_close(listed[1], points[1][valid[1]])


def test_project_backproject_returns_pixel_centres_exactly():
    gen = torch.Generator().manual_seed(2)
    b, h, w = 4, 7, 9
    K = _random_K(gen, b, h, w)
    depth = 0.1 + 10.0 * torch.rand(b, h, w, generator=gen, dtype=D)
    points, valid = backproject(depth, torch.ones(b, h, w, dtype=torch.bool), K)
    uv = project(points, K)
    want = pixel_centers(h, w, dtype=D).reshape(1, -1, 2).expand(b, -1, -1)
    assert valid.all()
    torch.testing.assert_close(uv, want, rtol=0, atol=1e-10)
    torch.testing.assert_close(points[..., 2], depth.reshape(b, -1), rtol=0, atol=0)


def test_masked_out_depth_is_ignored_even_if_nonfinite():
    gen = torch.Generator().manual_seed(3)
    K = _random_K(gen, 1, 3, 3).requires_grad_()
    depth = torch.full((1, 3, 3), float("inf"), dtype=D)
    depth[0, 1, 1] = 2.0
    depth.requires_grad_()
    mask = depth.detach().isfinite()
    points, valid = backproject(depth, mask, K)
    assert valid.sum() == 1 and (points[~valid] == 0).all() and points.isfinite().all()
    points.sum().backward()
    assert depth.grad.isfinite().all() and K.grad.isfinite().all()
    assert (depth.grad[~mask] == 0).all()


def test_gradcheck_backproject_and_project():
    gen = torch.Generator().manual_seed(4)
    b, h, w = 2, 3, 4
    K = _random_K(gen, b, h, w).requires_grad_()
    depth = (0.5 + torch.rand(b, h, w, generator=gen, dtype=D)).requires_grad_()
    mask = torch.rand(b, h, w, generator=gen) > 0.3
    assert torch.autograd.gradcheck(lambda d, k: backproject(d, mask, k)[0], (depth, K))
    points = torch.randn(b, 6, 3, generator=gen, dtype=D)
    points[..., 2] = 1.0 + points[..., 2].abs()
    points.requires_grad_()
    assert torch.autograd.gradcheck(project, (points, K))


def test_gradcheck_backproject_object():
    gen = torch.Generator().manual_seed(5)
    b, h, w = 2, 3, 4
    K = _random_K(gen, b, h, w).requires_grad_()
    depth_rel = (torch.rand(b, h, w, generator=gen, dtype=D) - 0.5).requires_grad_()
    mask = torch.rand(b, h, w, generator=gen) > 0.3
    uv_c = torch.rand(b, 2, generator=gen, dtype=D) * torch.tensor([w, h], dtype=D)
    center = torch.cat((uv_c, 3 + torch.rand(b, 1, generator=gen, dtype=D)), -1).requires_grad_()
    assert torch.autograd.gradcheck(lambda d, c, k: backproject_object(d, mask, k, c)[0], (depth_rel, center, K))
    pts = torch.randn(b, 5, 3, generator=gen, dtype=D, requires_grad=True)
    assert torch.autograd.gradcheck(lambda p, c, k: object_to_camera(p, c, k, 1.7), (pts, center, K))
    assert torch.autograd.gradcheck(lambda p, c, k: camera_to_object(p, c, k, 1.7), (pts, center, K))
    c_cam = torch.randn(b, 3, generator=gen, dtype=D) * 0.2 + torch.tensor([0.0, 0.0, 4.0], dtype=D)
    c_cam.requires_grad_()
    assert torch.autograd.gradcheck(lambda c, k: center_from_camera_point(c, k, 2.0), (c_cam, K))


def _sphere_scene(gen, b, h, w):
    """Per batch item: K, a sphere (centre c in metres, radius r) seen from the camera.

    Returns K (B, 4), c (B, 3), r (B,), hit mask (B, H, W), metric z-depth (B, H, W) and the
    expected object-frame points (B, H*W, 3), computed by ray-sphere intersection *in the
    object frame* (camera origin at -c / r), independently of backproject_object.
    """
    f = 40.0 + 20 * torch.rand(b, 2, generator=gen, dtype=D)
    pp = torch.tensor([[w / 2, h / 2]], dtype=D) + torch.randn(b, 2, generator=gen, dtype=D)
    K = torch.cat((f, pp), -1)
    r = 0.5 + torch.rand(b, generator=gen, dtype=D)
    lateral = 0.1 * torch.randn(b, 2, generator=gen, dtype=D)
    offset = torch.cat((lateral, 3.0 + torch.rand(b, 1, generator=gen, dtype=D)), -1)
    c = offset * r[:, None]
    uv = pixel_centers(h, w, dtype=D).reshape(-1, 2).numpy()
    mask = np.zeros((b, h * w), bool)
    depth = np.full((b, h * w), np.inf)
    expected = np.zeros((b, h * w, 3))
    for i in range(b):
        fx, fy, cx, cy = K[i].tolist()
        o = -c[i].numpy() / float(r[i])  # camera origin in the object frame
        for n, (x, y) in enumerate(uv):
            d = np.array([(x - cx) / fx, (y - cy) / fy, 1.0])  # camera and object axes coincide
            # |o + t d| = 1, nearest root.
            qa, qb, qc = d @ d, 2 * o @ d, o @ o - 1.0
            disc = qb * qb - 4 * qa * qc
            if disc <= 0:
                continue
            t = (-qb - np.sqrt(disc)) / (2 * qa)
            mask[i, n] = True
            expected[i, n] = o + t * d
            depth[i, n] = t * float(r[i])  # d_z = 1: t is the z-depth in object units
    mask, depth = torch.from_numpy(mask).reshape(b, h, w), torch.from_numpy(depth).reshape(b, h, w)
    return K, c, r, mask, depth, torch.from_numpy(expected)


def test_backproject_object_reproduces_sphere_surface():
    gen = torch.Generator().manual_seed(6)
    b, h, w = 3, 24, 20
    K, c, r, mask, depth, expected = _sphere_scene(gen, b, h, w)
    assert mask.sum() > 100
    center = center_from_camera_point(c, K, r)
    # The centre's pixel is the projection of c; z_c is in object units.
    torch.testing.assert_close(center[:, :2], project(c[:, None], K)[:, 0], rtol=0, atol=1e-12)
    torch.testing.assert_close(center[:, 2], c[:, 2] / r, rtol=0, atol=0)
    scalar = CenterParams.from_camera_point(c[1].numpy(), Intrinsics(*K[1].tolist(), w, h), float(r[1]))
    np.testing.assert_allclose(scalar.as_vector(), center[1].numpy(), rtol=1e-14)
    depth_rel = torch.where(mask, depth / r[:, None, None] - center[:, 2, None, None], torch.nan)
    points, valid = backproject_object(depth_rel, mask, K, center)
    torch.testing.assert_close(points, expected, rtol=0, atol=1e-12)
    assert torch.allclose(points[valid].norm(dim=-1), torch.ones(()).to(D), atol=1e-12)
    assert (points[~valid] == 0).all()
    # Back to metric camera coordinates: the ground-truth depth, and rays through pixel centres.
    cam = object_to_camera(points, center, K, r)
    torch.testing.assert_close(cam[..., 2][valid], depth.reshape(b, -1)[valid], rtol=0, atol=1e-12)
    uv = project(cam, K)
    want = pixel_centers(h, w, dtype=D).reshape(1, -1, 2).expand(b, -1, -1)
    torch.testing.assert_close(uv[valid], want[valid], rtol=0, atol=1e-10)
    torch.testing.assert_close(project_object(points, center, K)[valid], want[valid], rtol=0, atol=1e-10)
    # Same cloud via the camera frame.
    cam_pts, _ = backproject(torch.where(mask, depth, 0.0), mask, K)
    via_camera = camera_to_object(cam_pts, center, K, r)
    torch.testing.assert_close(via_camera[valid], expected[valid], rtol=0, atol=1e-12)


def test_centre_parametrisation_round_trips():
    gen = torch.Generator().manual_seed(7)
    K = _random_K(gen, 5, 30, 40)
    center = torch.cat((40 * torch.rand(5, 2, generator=gen, dtype=D), 1 + torch.rand(5, 1, generator=gen, dtype=D)), 1)
    c = center_camera_position(center, K)
    torch.testing.assert_close(center_from_camera_point(c, K), center, rtol=0, atol=1e-12)
    torch.testing.assert_close(object_to_camera(torch.zeros(5, 1, 3, dtype=D), center, K)[:, 0], c)
    pts = torch.randn(5, 8, 3, generator=gen, dtype=D)
    torch.testing.assert_close(camera_to_object(object_to_camera(pts, center, K, 2.5), center, K, 2.5), pts)
    radius = 1 + torch.rand(5, generator=gen, dtype=D)
    torch.testing.assert_close(camera_to_object(object_to_camera(pts, center, K, radius), center, K, radius), pts)


def test_project_clamps_depth():
    K = torch.tensor([[10.0, 10.0, 5.0, 5.0]], dtype=D)
    uv = project(torch.tensor([[[1.0, 1.0, 0.0], [1.0, -1.0, -2.0], [1.0, 1.0, 2.0]]], dtype=D), K, eps=1e-3)
    assert uv.isfinite().all()
    torch.testing.assert_close(uv[0, 0], torch.tensor([1e4 + 5, 1e4 + 5], dtype=D))
    torch.testing.assert_close(uv[0, 1], torch.tensor([1e4 + 5, -1e4 + 5], dtype=D))
    torch.testing.assert_close(uv[0, 2], torch.tensor([10.0, 10.0], dtype=D))


def test_stack_intrinsics():
    Ks = [Intrinsics(1.0, 2.0, 3.0, 4.0, 8, 8), Intrinsics(5.0, 6.0, 7.0, 8.0, 8, 8)]
    assert stack_intrinsics(Ks, dtype=D).tolist() == [[1, 2, 3, 4], [5, 6, 7, 8]]


def test_bad_shapes_raise():
    K = torch.ones(2, 4)
    d = torch.ones(2, 3, 3)
    m = torch.ones(2, 3, 3, dtype=torch.bool)
    with pytest.raises(ValueError, match="K must"):
        backproject(d, m, torch.ones(2, 3))
    with pytest.raises(ValueError, match="batch"):
        backproject(d, m, torch.ones(3, 4))
    with pytest.raises(ValueError, match="mask"):
        backproject(d, m.float(), K)
    with pytest.raises(ValueError, match="depth"):
        backproject(torch.ones(3, 3), m, K)
    with pytest.raises(ValueError, match="center"):
        backproject_object(d, m, K, torch.ones(2, 2))
    with pytest.raises(ValueError, match="points"):
        project(torch.ones(2, 5, 2), K)
    with pytest.raises(ValueError, match="in front"):
        center_from_camera_point(torch.tensor([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]), K)
    with pytest.raises(ValueError, match="radius"):
        object_to_camera(torch.ones(2, 5, 3), torch.ones(2, 3), K, torch.ones(3))
