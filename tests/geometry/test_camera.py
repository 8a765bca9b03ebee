"""Intrinsics: construction, validation, and rays kept exactly through crop / pad / resize chains."""

import numpy as np
import pytest

from pc_from_image.geometry import CenterParams, Intrinsics


def _ray_naive(K: Intrinsics, x: float, y: float) -> np.ndarray:
    """Ray direction (z = 1) of continuous pixel coordinate (x, y) via the inverse 3x3 matrix."""
    d = np.linalg.inv(K.matrix()) @ np.array([x, y, 1.0])
    return d / d[2]


def test_from_focal_centres_principal_point():
    K = Intrinsics.from_focal(500.0, 640, 480)
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (500.0, 500.0, 320.0, 240.0, 640, 480)
    np.testing.assert_array_equal(K.as_vector(), [500.0, 500.0, 320.0, 240.0])
    # The image centre (continuous (W/2, H/2)) is on the optical axis.
    np.testing.assert_allclose(_ray_naive(K, 320.0, 240.0), [0.0, 0.0, 1.0], atol=1e-15)


def test_fov_matches_geometry():
    K = Intrinsics.from_focal(100.0, 200, 50)
    # Half the width at focal 100 is 100: the half-angle is 45 degrees.
    assert K.fov_x_deg() == pytest.approx(90.0, abs=1e-12)


@pytest.mark.parametrize("args", [(0.0, 1.0, 0, 0, 10, 10), (1.0, -2.0, 0, 0, 10, 10), (1.0, 1.0, 0, 0, 0, 10)])
def test_invalid_intrinsics_raise(args):
    with pytest.raises(ValueError):
        Intrinsics(*args)


def _random_chain(rng, K):
    """Random crop / pad / resize ops; also tracks the affine map dst -> src continuous coords."""
    ax, bx, ay, by = 1.0, 0.0, 1.0, 0.0  # X_src = ax * X_dst + bx
    for _ in range(rng.integers(1, 7)):
        op = rng.integers(3)
        if op == 0:
            x0, y0 = int(rng.integers(-20, 20)), int(rng.integers(-20, 20))
            w, h = int(rng.integers(5, 80)), int(rng.integers(5, 80))
            K = K.crop(x0, y0, w, h)
            bx, by = bx + ax * x0, by + ay * y0
        elif op == 1:
            left, top, right, bottom = (int(v) for v in rng.integers(0, 15, size=4))
            K = K.pad(left, top, right, bottom)
            bx, by = bx - ax * left, by - ay * top
        else:
            w, h = int(rng.integers(3, 200)), int(rng.integers(3, 200))
            sx, sy = K.width / w, K.height / h
            K = K.resize(w, h)
            ax, ay = ax * sx, ay * sy
    return K, (ax, bx, ay, by)


def test_random_chains_keep_every_pixel_ray():
    rng = np.random.default_rng(0)
    for _ in range(200):
        size = (int(v) for v in rng.integers(10, 100, size=2))
        K0 = Intrinsics(*rng.uniform(50, 500, 2), *rng.uniform(0, 100, 2), *size)
        K1, (ax, bx, ay, by) = _random_chain(rng, K0)
        u, v = np.meshgrid(np.arange(K1.width) + 0.5, np.arange(K1.height) + 0.5)
        xs, ys = ax * u + bx, ay * v + by
        ray_new = np.stack(((u - K1.cx) / K1.fx, (v - K1.cy) / K1.fy), -1)
        ray_old = np.stack(((xs - K0.cx) / K0.fx, (ys - K0.cy) / K0.fy), -1)
        np.testing.assert_allclose(ray_new, ray_old, rtol=1e-9, atol=1e-11)
    # One spot check against the inverse-matrix reference.
    np.testing.assert_allclose(_ray_naive(K1, 0.5, 0.5)[:2], ray_new[0, 0], rtol=1e-9, atol=1e-11)


def test_crop_pad_are_inverse_shifts():
    K = Intrinsics(300.0, 310.0, 40.5, 30.25, 80, 60)
    back = K.crop(10, 7, 50, 40).pad(10, 7, 20, 13)
    assert back == K


def test_center_params_from_camera_point_matches_matrix():
    K = Intrinsics(120.0, 110.0, 33.0, 20.5, 64, 48)
    c = np.array([0.3, -0.2, 2.5])  # metres
    cp = CenterParams.from_camera_point(c, K, radius=0.5)
    uvw = K.matrix() @ c
    np.testing.assert_allclose([cp.u_c, cp.v_c], uvw[:2] / uvw[2], rtol=1e-14)
    assert cp.z_c == pytest.approx(5.0)
    np.testing.assert_allclose(cp.camera_position(K), c / 0.5, rtol=1e-14)
    np.testing.assert_array_equal(cp.as_vector(), [cp.u_c, cp.v_c, cp.z_c])


def test_center_params_follow_crop_chains():
    rng = np.random.default_rng(3)
    for _ in range(50):
        K0 = Intrinsics(*rng.uniform(50, 500, 2), *rng.uniform(0, 100, 2), 64, 48)
        K1, (ax, bx, ay, by) = _random_chain(rng, K0)
        cp = CenterParams(*rng.uniform(-10, 70, 2), float(rng.uniform(1.5, 5)))
        moved = cp.to_image(K0, K1)
        # Same camera-frame centre, and its pixel moved by the chain's own coordinate map.
        np.testing.assert_allclose(moved.camera_position(K1), cp.camera_position(K0), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose([ax * moved.u_c + bx, ay * moved.v_c + by], [cp.u_c, cp.v_c], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("args", [(0.0, 0.0, 0.0), (0.0, 0.0, -1.0), (float("nan"), 0.0, 1.0)])
def test_invalid_center_params_raise(args):
    with pytest.raises(ValueError):
        CenterParams(*args)
    with pytest.raises(ValueError, match="in front"):
        CenterParams.from_camera_point(np.array([0.0, 0.0, -1.0]), Intrinsics.from_focal(1.0, 2, 2))
