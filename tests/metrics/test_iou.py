"""GAL voxel IoU on hand-countable configurations."""

import numpy as np
import pytest

from pc_from_image.metrics.iou import voxel_iou, voxel_occupancy

V = 2.0 / 32  # voxel side on [-1, 1]


def _centre(i, j, k):
    return np.array([-1 + (i + 0.5) * V, -1 + (j + 0.5) * V, -1 + (k + 0.5) * V])


def test_point_at_a_voxel_centre_occupies_one_voxel_fully():
    occ = voxel_occupancy(_centre(3, 10, 20)[None])
    assert np.count_nonzero(occ) == 1 and occ[3, 10, 20] == pytest.approx(1.0)


def test_point_at_a_voxel_corner_occupies_eight_voxels_by_one_eighth():
    corner = _centre(3, 10, 20) + V / 2  # shared by voxels 3..4, 10..11, 20..21
    occ = voxel_occupancy(corner[None])
    assert np.count_nonzero(occ) == 8
    np.testing.assert_allclose(occ[3:5, 10:12, 20:22], 0.125)


def test_point_on_a_face_occupies_two_voxels_and_occupancy_is_the_max():
    p = _centre(5, 5, 5) + [V / 2, 0, 0]
    q = _centre(5, 5, 5) + [V / 4, 0, 0]
    occ = voxel_occupancy(np.stack([p, q]))
    assert np.count_nonzero(occ) == 2
    assert occ[5, 5, 5] == pytest.approx(0.75) and occ[6, 5, 5] == pytest.approx(0.5)


def test_identical_disjoint_and_hand_counted_partial_overlap():
    a = np.stack([_centre(1, 1, 1), _centre(2, 1, 1), _centre(3, 1, 1)])
    assert voxel_iou(a, a.copy()) == 1.0
    assert voxel_iou(a, np.stack([_centre(20, 20, 20)])) == 0.0
    # pred: 3 centred points -> voxels x=1,2,3; gt: one centred point at x=3 and one corner point
    # touching x=3..4, y=1..2, z=1..2 -> gt voxels {3}, plus 8 corner voxels (one is voxel 3 itself).
    gt = np.stack([_centre(3, 1, 1), _centre(3, 1, 1) + V / 2])
    inter = 1  # voxel (3, 1, 1)
    union = 3 + 8 - 1
    assert voxel_iou(a, gt) == pytest.approx(inter / union)


def test_points_outside_only_count_their_inside_part():
    p = np.array([[-1.0, -1.0, -1.0]])  # the grid's corner: only voxel (0, 0, 0) is inside
    occ = voxel_occupancy(p)
    assert np.count_nonzero(occ) == 1 and occ[0, 0, 0] == pytest.approx(0.125)
    assert np.count_nonzero(voxel_occupancy(np.array([[5.0, 0, 0]]))) == 0


def test_bounds_and_resolution():
    # pix3d grid [-0.5, 0.5] with 4 voxels of side 0.25: the origin is a corner of 8 voxels.
    occ = voxel_occupancy(np.zeros((1, 3)), -0.5, 0.5, 4)
    assert occ.shape == (4, 4, 4) and np.count_nonzero(occ[1:3, 1:3, 1:3]) == 8


def test_brute_force_occupancy_on_random_points():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.6, 0.6, size=(15, 3))
    r, lo, hi = 6, -0.5, 0.5
    v = (hi - lo) / r
    want = np.zeros((r, r, r))
    for p in pts:
        for i in range(r):
            for j in range(r):
                for k in range(r):
                    vox_lo = lo + np.array([i, j, k]) * v
                    ov = np.clip(np.minimum(p + v / 2, vox_lo + v) - np.maximum(p - v / 2, vox_lo), 0, None)
                    want[i, j, k] = max(want[i, j, k], np.prod(ov) / v**3)
    np.testing.assert_allclose(voxel_occupancy(pts, lo, hi, r), want, atol=1e-12)


def test_bad_inputs_raise():
    with pytest.raises(ValueError):
        voxel_occupancy(np.zeros((0, 3)))
    with pytest.raises(ValueError):
        voxel_occupancy(np.zeros((2, 3)), 1.0, -1.0)
    with pytest.raises(ValueError):
        voxel_occupancy(np.full((2, 3), np.nan))
    with pytest.raises(ValueError, match="overlaps"):
        voxel_iou(np.full((1, 3), 9.0), np.full((1, 3), 9.0))
