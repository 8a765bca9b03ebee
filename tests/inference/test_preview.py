"""io.preview: z-buffered splats against a per-pixel loop, view rotations, sheets and files."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pc_from_image.io.preview import BACKGROUND, disk_offsets, render_views, save_preview, splat, view_rotation


def _splat_reference(pixels, depth, colors, size, radius):
    """Every point, every disk offset, a depth test per pixel (strictly nearer wins: first point on ties)."""
    img = np.full((size, size, 3), BACKGROUND, np.uint8)
    zbuf = np.full((size, size), np.inf)
    for i, ((x, y), d) in enumerate(zip(pixels, depth)):
        bx, by = int(np.floor(x)), int(np.floor(y))
        for dy in range(-radius, radius + 1):
            for dx in range(-radius, radius + 1):
                if dx * dx + dy * dy > radius * radius:
                    continue
                px, py = bx + dx, by + dy
                if 0 <= px < size and 0 <= py < size and d < zbuf[py, px]:
                    zbuf[py, px] = d
                    img[py, px] = colors[i]
    return img


@pytest.mark.parametrize("radius", [0, 1, 3])
def test_splat_matches_per_pixel_loop(radius):
    rng = np.random.default_rng(radius)
    n, size = 300, 40
    pixels = rng.uniform(-3, size + 3, size=(n, 2))
    depth = rng.integers(0, 20, size=n).astype(float)  # many ties
    colors = rng.integers(0, 255, size=(n, 3), dtype=np.uint8)
    img, winner = splat(pixels, depth, colors, size, radius)
    np.testing.assert_array_equal(img, _splat_reference(pixels, depth, colors, size, radius))
    assert ((winner >= 0) == (img != BACKGROUND).any(-1) | (winner >= 0)).all()


def test_disk_offsets():
    assert disk_offsets(0).tolist() == [[0, 0]]
    assert len(disk_offsets(1)) == 5 and len(disk_offsets(2)) == 13


def test_view_rotations_follow_the_table():
    for view in ("front", "side", "top", 30.0, 200.0):
        R = view_rotation(view)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    x, y, z = np.eye(3)
    np.testing.assert_allclose(view_rotation("side") @ z, [1, 0, 0], atol=1e-12)  # far side appears on the right
    np.testing.assert_allclose(view_rotation("side") @ x, [0, 0, -1], atol=1e-12)  # +x is towards that camera
    np.testing.assert_allclose(view_rotation("top") @ z, [0, -1, 0], atol=1e-12)  # far = top of the image
    np.testing.assert_allclose(view_rotation("top") @ -y, [0, 0, -1], atol=1e-12)  # up (-y) is towards it
    np.testing.assert_allclose(view_rotation(90.0), view_rotation("side"), atol=1e-12)
    with pytest.raises(ValueError, match="view must be one of"):
        view_rotation("back")


def test_front_view_puts_a_point_where_expected():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    green = np.tile([[0, 255, 0]], (4, 1)).astype(np.uint8)
    sheet = render_views(pts, colors=green, turntable=1, size=64, radius=1, columns=1)
    panel = sheet[2:66, 2:66]
    ys, xs = np.nonzero((panel == [0, 255, 0]).all(-1) | ((panel[..., 0] == 0) & (panel[..., 2] == 0) & (panel[..., 1] > 100)))
    # centre (0, 0.5, 0): bbox centre; extent sqrt(1 + 0.25); scale 0.45 * 64 / extent; +x right, +y down.
    scale = 0.45 * 64 / np.sqrt(1.25)
    assert xs.max() == int(np.floor(32 + scale)) + 1 and xs.min() == int(np.floor(32 - scale)) - 1
    assert ys.max() == int(np.floor(32 + 0.5 * scale)) + 1 and ys.min() == int(np.floor(32 - 0.5 * scale)) - 1


def test_sheets_and_files(tmp_path):
    pts = np.random.default_rng(0).normal(size=(500, 3))
    three = render_views(pts, size=64)
    assert three.shape == (68, 3 * 64 + 4 * 2, 3)
    inset = np.zeros((32, 32, 3), np.uint8)
    assert render_views(pts, size=64, inset=inset).shape[1] == 4 * 64 + 5 * 2
    turn = render_views(pts, turntable=8, size=64)
    assert turn.shape == (2 * 64 + 3 * 2, 6 * 64 + 7 * 2, 3)
    path = save_preview(tmp_path / "v.png", pts, size=64)
    np.testing.assert_array_equal(np.asarray(Image.open(path)), three)
    with pytest.raises(ValueError, match="should end in .png"):
        save_preview(tmp_path / "v.jpg", pts)
    with pytest.raises(ValueError, match="no finite point"):
        render_views(np.full((3, 3), np.nan))
    colored = render_views(pts, colors=np.tile([[0, 255, 0]], (500, 1)).astype(np.uint8), size=64)
    drawn = colored[(colored != BACKGROUND).any(-1) & (colored != 200).any(-1)]
    assert (drawn[:, 0] <= drawn[:, 1]).all()  # green points (shaded), grey labels at most
