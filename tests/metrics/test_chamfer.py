"""Nearest-neighbour distances and Chamfer against brute-force double loops; masks; gradients."""

import math

import numpy as np
import pytest
import torch

from pc_from_image.metrics.chamfer import (
    _indices_dense,
    _indices_kdtree,
    chamfer_distance,
    nearest_indices,
    nearest_sq_dists,
)


def _brute_nn(a, b, valid_b=None):
    """a: (N, 3), b: (M, 3) numpy -> (N,) squared distances by a double loop."""
    out = []
    for x in a:
        best = math.inf
        for j, y in enumerate(b):
            if valid_b is not None and not valid_b[j]:
                continue
            best = min(best, sum((x[c] - y[c]) ** 2 for c in range(3)))
        out.append(best)
    return np.array(out)


def _brute_chamfer(a, b, squared, va=None, vb=None):
    a_ = a if va is None else a[va]
    b_ = b if vb is None else b[vb]
    d_ab, d_ba = _brute_nn(a_, b_), _brute_nn(b_, a_)
    if not squared:
        d_ab, d_ba = np.sqrt(d_ab), np.sqrt(d_ba)
    return d_ab.mean() + d_ba.mean()


@pytest.fixture
def clouds():
    rng = np.random.default_rng(0)
    return rng.normal(size=(2, 23, 3)), rng.normal(size=(2, 31, 3))


def test_nearest_sq_dists_equals_double_loop(clouds):
    a, b = clouds
    d = nearest_sq_dists(torch.tensor(a), torch.tensor(b))
    assert d.shape == (2, 23)
    for i in range(2):
        np.testing.assert_allclose(d[i].numpy(), _brute_nn(a[i], b[i]), rtol=1e-12, atol=1e-15)


def test_dense_and_kdtree_paths_agree(clouds):
    a, b = (torch.tensor(x, dtype=torch.float32) for x in clouds)
    vb = torch.ones(2, 31, dtype=torch.bool)
    vb[0, ::3] = False
    np.testing.assert_array_equal(_indices_dense(a, b, None, vb).numpy(), _indices_kdtree(a, b, None, vb).numpy())


@pytest.mark.parametrize("squared", [True, False])
def test_chamfer_equals_double_loop(clouds, squared):
    a, b = clouds
    cd = chamfer_distance(torch.tensor(a), torch.tensor(b), squared=squared)
    assert cd.shape == (2,)
    for i in range(2):
        assert cd[i].item() == pytest.approx(_brute_chamfer(a[i], b[i], squared), rel=1e-12)


@pytest.mark.parametrize("squared", [True, False])
def test_chamfer_with_masks_equals_chamfer_of_the_valid_subsets(clouds, squared):
    a, b = clouds
    rng = np.random.default_rng(1)
    va, vb = rng.random((2, 23)) < 0.6, rng.random((2, 31)) < 0.5
    va[:, 0] = vb[:, 0] = True
    a_t = torch.tensor(a)
    a_t[torch.tensor(~va)] = float("nan")  # padding content must not matter
    cd = chamfer_distance(a_t, torch.tensor(b), squared, torch.tensor(va), torch.tensor(vb))
    for i in range(2):
        want = _brute_chamfer(a[i], b[i], squared, va[i], vb[i])
        assert cd[i].item() == pytest.approx(want, rel=1e-12)


def test_masked_padding_gets_no_gradient_and_no_nan():
    a = torch.randn(1, 6, 3, dtype=torch.float64)
    a[0, 4:] = float("nan")
    a.requires_grad_(True)
    b = torch.randn(1, 5, 3, dtype=torch.float64)
    va = torch.tensor([[True] * 4 + [False] * 2])
    chamfer_distance(a, b, True, va, None).sum().backward()
    assert torch.isfinite(a.grad).all() and torch.all(a.grad[0, 4:] == 0)


def test_identical_clouds_give_zero_and_finite_l1_gradient():
    a = torch.randn(1, 10, 3, dtype=torch.float64, requires_grad=True)
    for squared in (True, False):
        cd = chamfer_distance(a, a.detach().clone(), squared=squared)
        assert cd.item() == 0.0
        (g,) = torch.autograd.grad(cd.sum(), a)
        assert torch.isfinite(g).all()


def test_known_value():
    a = torch.tensor([[[0.0, 0, 0], [1.0, 0, 0]]])
    b = torch.tensor([[[0.0, 0, 0], [0.0, 2.0, 0], [0.0, 0.0, 0.5]]])
    # a->b: 0, 1 ; b->a: 0, 4, 0.25
    assert chamfer_distance(a, b).item() == pytest.approx(0.5 + 4.25 / 3)
    assert chamfer_distance(a, b, squared=False).item() == pytest.approx(0.5 + 2.5 / 3)


@pytest.mark.parametrize("squared", [True, False])
def test_gradcheck_chamfer(squared):
    torch.manual_seed(0)
    a = torch.randn(2, 5, 3, dtype=torch.float64, requires_grad=True)
    b = torch.randn(2, 7, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x, y: chamfer_distance(x, y, squared=squared), (a, b), eps=1e-6, atol=1e-8)


def test_gradcheck_nearest_sq_dists_with_mask():
    torch.manual_seed(1)
    a = torch.randn(1, 4, 3, dtype=torch.float64, requires_grad=True)
    b = torch.randn(1, 6, 3, dtype=torch.float64, requires_grad=True)
    vb = torch.tensor([[True, False, True, True, False, True]])
    assert torch.autograd.gradcheck(lambda x, y: nearest_sq_dists(x, y, None, vb), (a, b), eps=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    "a, b, va, vb",
    [
        (torch.rand(4, 3), torch.rand(1, 4, 3), None, None),
        (torch.rand(1, 4, 2), torch.rand(1, 4, 3), None, None),
        (torch.rand(2, 4, 3), torch.rand(1, 4, 3), None, None),
        (torch.rand(1, 4, 3), torch.rand(1, 0, 3), None, None),
        (torch.rand(1, 0, 3), torch.rand(1, 4, 3), None, None),
        (torch.rand(1, 4, 3), torch.rand(1, 4, 3), None, torch.zeros(1, 4, dtype=torch.bool)),
        (torch.rand(1, 4, 3), torch.rand(1, 4, 3), torch.zeros(1, 4, dtype=torch.bool), None),
        (torch.rand(1, 4, 3), torch.rand(1, 4, 3), torch.ones(1, 3, dtype=torch.bool), None),
        (torch.ones(1, 4, 3, dtype=torch.int64), torch.rand(1, 4, 3), None, None),
    ],
)
def test_bad_inputs_raise(a, b, va, vb):
    with pytest.raises(ValueError):
        chamfer_distance(a, b, True, va, vb)


def test_nan_in_valid_points_raises():
    a = torch.rand(1, 4, 3)
    a[0, 1, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        nearest_indices(a, torch.rand(1, 4, 3))
