"""Square crop boxes and crop_and_resize: pixels land where the carried intrinsics say."""

import numpy as np
import pytest

from pc_from_image.geometry import Intrinsics, crop_and_resize, mask_bbox, square_crop_box


def _src_coords(K_old: Intrinsics, K_new: Intrinsics):
    """Source continuous coordinates of every output pixel centre, through the rays of the two K's."""
    u, v = np.meshgrid(np.arange(K_new.width) + 0.5, np.arange(K_new.height) + 0.5)
    xs = K_old.cx + K_old.fx * (u - K_new.cx) / K_new.fx
    ys = K_old.cy + K_old.fy * (v - K_new.cy) / K_new.fy
    return xs, ys


def test_mask_bbox_matches_loops():
    rng = np.random.default_rng(0)
    for _ in range(20):
        m = np.zeros((13, 17), bool)
        m[rng.integers(13, size=5), rng.integers(17, size=5)] = True
        xs = [x for y in range(13) for x in range(17) if m[y, x]]
        ys = [y for y in range(13) for x in range(17) if m[y, x]]
        assert mask_bbox(m) == (min(xs), min(ys), max(xs) + 1, max(ys) + 1)
    with pytest.raises(ValueError, match="empty"):
        mask_bbox(np.zeros((4, 4), bool))


def test_square_crop_box_contains_and_centres():
    rng = np.random.default_rng(1)
    for _ in range(500):
        W, H = (int(v) for v in rng.integers(1, 200, size=2))
        x0, x1 = np.sort(rng.choice(W + 1, 2, replace=False))
        y0, y1 = np.sort(rng.choice(H + 1, 2, replace=False))
        margin = float(rng.uniform(0, 0.5))
        bx, by, size = square_crop_box((x0, y0, x1, y1), W, H, margin)
        longest = max(x1 - x0, y1 - y0)
        assert bx <= x0 and by <= y0 and bx + size >= x1 and by + size >= y1
        assert np.ceil(longest * (1 + 2 * margin) - 1e-9) <= size <= np.ceil(longest * (1 + 2 * margin)) + 1
        assert abs((bx + size / 2) - (x0 + x1) / 2) <= 1 and abs((by + size / 2) - (y0 + y1) / 2) <= 1
    assert square_crop_box((10, 20, 30, 30), 100, 100, 0.25) == (5, 10, 30)
    # May leave the image.
    assert square_crop_box((0, 0, 10, 4), 10, 4, 0.0) == (0, -3, 10)


@pytest.mark.parametrize(
    "bbox, margin, match",
    [((5, 5, 5, 9), 0.1, "non-empty"), ((0, 0, 11, 4), 0.1, "inside"), ((0, 0, 4, 4), -0.1, "margin"),
     ((0, 0, 4, 4), float("nan"), "margin"), ((0, 0, 4), 0.1, "x0, y0, x1, y1")],
)
def test_square_crop_box_bad_inputs(bbox, margin, match):
    with pytest.raises(ValueError, match=match):
        square_crop_box(bbox, 10, 10, margin)


@pytest.mark.parametrize("box, out", [((3, -4, 7, ), 16), ((-5, 2, 21), 8), ((8, 6, 9), 9), ((-2, -3, 25), 40)])
def test_one_hot_pixels_land_where_K_predicts(box, out):
    """Nearest resampling of one-hot images: output is hot exactly where the ray hits the source pixel."""
    h, w = 15, 18
    K = Intrinsics(70.0, 65.0, 9.3, 7.1, w, h)
    for (i, j) in [(0, 0), (7, 9), (14, 17), (3, 12)]:
        img = np.zeros((h, w), np.uint8)
        img[i, j] = 255
        res, K2 = crop_and_resize(img, K, box, out, "nearest")
        xs, ys = _src_coords(K, K2)
        want = (np.floor(xs) == j) & (np.floor(ys) == i)
        np.testing.assert_array_equal(res == 255, want)
        # The bool path gives the same answer.
        mres, _ = crop_and_resize(img > 0, K, box, out)
        assert mres.dtype == bool
        np.testing.assert_array_equal(mres, want)


def test_checkerboard_chain_of_two_crops():
    """Two successive nearest crop_and_resize calls: each step's K predicts which source square a pixel shows."""
    h, w = 40, 50
    yy, xx = np.mgrid[0:h, 0:w]
    board = (((xx // 5) + (yy // 5)) % 2).astype(np.uint8) * 200 + 10  # 10 / 210 squares of 5 px
    cells = (xx // 5) * 100 + (yy // 5)  # a unique label per square
    K = Intrinsics.from_focal(60.0, w, h)
    img = np.stack((board, (cells % 256).astype(np.uint8), (cells // 256).astype(np.uint8)), -1)
    a, K1 = crop_and_resize(img, K, (7, 3, 31), 45, "nearest")
    b, K2 = crop_and_resize(a, K1, (-3, 5, 33), 19, "nearest")
    # Step 2 picks pixel floor(x1) of a; that pixel's centre, through K1 -> K, picks the source pixel.
    x1, y1 = _src_coords(K1, K2)
    in_a = (x1 >= 0) & (x1 < K1.width) & (y1 >= 0) & (y1 < K1.height)
    ia, ja = np.floor(x1).astype(int), np.floor(y1).astype(int)
    fx0 = K.cx + K.fx * (ia + 0.5 - K1.cx) / K1.fx
    fy0 = K.cy + K.fy * (ja + 0.5 - K1.cy) / K1.fy
    ix, iy = np.floor(fx0).astype(int), np.floor(fy0).astype(int)
    assert ((ix[in_a] >= 0) & (ix[in_a] < w) & (iy[in_a] >= 0) & (iy[in_a] < h)).all()
    got = b[..., 1].astype(int) + 256 * b[..., 2].astype(int)
    assert in_a.sum() > 100 and (~in_a).sum() > 0
    np.testing.assert_array_equal(got[in_a], cells[iy[in_a], ix[in_a]])
    np.testing.assert_array_equal(b[..., 0][in_a], board[iy[in_a], ix[in_a]])
    assert (b[~in_a] == 0).all()  # zero padding
    # The composed K alone predicts the square wherever the pixel is not within a source pixel of an edge.
    xs, ys = _src_coords(K, K2)
    far = in_a & (np.abs(xs / 5 - np.round(xs / 5)) > 0.25) & (np.abs(ys / 5 - np.round(ys / 5)) > 0.25)
    direct = (np.floor(xs[far]).astype(int) // 5) * 100 + np.floor(ys[far]).astype(int) // 5
    assert far.sum() > 50
    np.testing.assert_array_equal(got[far], direct)


# OpenCV keeps interpolation weights in float32: 1e-5 here, against an error of ~1 for a half-pixel slip.
@pytest.mark.parametrize(
    "interp, box, out", [("linear", (4, -2, 13), 40), ("area", (2, 3, 24), 8), ("linear", (1, 1, 24), 10)]
)
def test_linear_ramp_is_reproduced(interp, box, out):
    """Bilinear (and integer-factor area) resampling reproduces a linear function of position exactly."""
    h, w = 30, 28
    K = Intrinsics(80.0, 90.0, 13.0, 16.0, w, h)
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    img = np.stack((2.0 * xx - 0.5 * yy + 3.0, 0.25 * xx + yy), -1)
    res, K2 = crop_and_resize(img, K, box, out, interp)
    assert res.dtype == img.dtype and res.shape == (out, out, 2)
    xs, ys = _src_coords(K, K2)
    want = np.stack((2.0 * xs - 0.5 * ys + 3.0, 0.25 * xs + ys), -1)
    # Only where the interpolation footprint lies inside both the window and the image.
    x0, y0, size = box
    scale = size / out
    # Bilinear reads the two nearest pixel centres; area reads the footprint of half a scale each side.
    reach = 0.5 if interp == "linear" else scale / 2
    lo_x, hi_x = max(x0, 0) + reach, min(x0 + size, w) - reach
    lo_y, hi_y = max(y0, 0) + reach, min(y0 + size, h) - reach
    ok = (xs >= lo_x) & (xs <= hi_x) & (ys >= lo_y) & (ys <= hi_y)
    assert ok.sum() >= 20
    np.testing.assert_allclose(res[ok], want[ok], rtol=0, atol=1e-5)


@pytest.mark.parametrize("interp", ["area", "cubic"])
def test_other_kernels_have_no_half_pixel_shift(interp):
    """Non-exact kernels (area at a non-integer factor, cubic) still centre on the K-predicted position."""
    h = w = 60
    K = Intrinsics.from_focal(50.0, w, h)
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    res, K2 = crop_and_resize(xx.astype(np.float64), K, (0, 0, 60), 23 if interp == "area" else 97, interp)
    xs, _ = _src_coords(K, K2)
    inner = slice(4, -4)
    err = res[inner, inner] - xs[inner, inner]
    # A half-pixel convention error would show as a mean offset of 0.5 (source) pixels.
    assert abs(err.mean()) < 1e-3 and np.abs(err).max() < 0.1


def test_identity_and_channels():
    rng = np.random.default_rng(2)
    img = rng.integers(0, 255, (12, 10, 6), dtype=np.uint8)
    K = Intrinsics.from_focal(20.0, 10, 12)
    res, K2 = crop_and_resize(img, K, (-2, 1, 9), 9, "linear")
    assert K2 == Intrinsics(20.0, 20.0, 7.0, 5.0, 9, 9)
    np.testing.assert_array_equal(res[:, 2:], img[1:10, 0:7])
    assert (res[:, :2] == 0).all()
    gray, _ = crop_and_resize(img[..., 0], K, (0, 0, 12), 5)
    assert gray.shape == (5, 5)
    far, _ = crop_and_resize(img, K, (100, 100, 4), 8)
    assert far.shape == (8, 8, 6) and (far == 0).all()


def test_crop_and_resize_bad_inputs():
    K = Intrinsics.from_focal(20.0, 10, 12)
    img = np.zeros((12, 10), np.uint8)
    with pytest.raises(ValueError, match="K is for"):
        crop_and_resize(np.zeros((10, 12)), K, (0, 0, 5), 5)
    with pytest.raises(ValueError, match="interpolation"):
        crop_and_resize(img, K, (0, 0, 5), 5, "bilinear")
    with pytest.raises(ValueError, match="bool"):
        crop_and_resize(img > 0, K, (0, 0, 5), 5, "linear")
    with pytest.raises(ValueError, match="box"):
        crop_and_resize(img, K, (0, 0, 0), 5)
    with pytest.raises(ValueError, match="out_size"):
        crop_and_resize(img, K, (0, 0, 5), 0)
    with pytest.raises(ValueError, match="shape"):
        crop_and_resize(np.zeros((12, 10, 3, 1)), K, (0, 0, 5), 5)
