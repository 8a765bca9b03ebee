"""Exact EMD against permutation enumeration and linear_sum_assignment; the approximation's bound."""

import itertools

import numpy as np
import pytest
import torch
from scipy.optimize import linear_sum_assignment

from pc_from_image.metrics.emd import (
    APPROX_MAX_RELATIVE_EXCESS,
    approx_matching,
    emd_approx,
    emd_exact,
    emd_exact_batch,
    exact_matching,
)


def _enumerated_emd(a, b):
    n = len(a)
    best = np.inf
    for perm in itertools.permutations(range(n)):
        cost = sum(sum((a[i][c] - b[perm[i]][c]) ** 2 for c in range(3)) for i in range(n))
        best = min(best, cost / n)
    return best


@pytest.mark.parametrize("n", [1, 2, 5, 7])
def test_exact_equals_permutation_enumeration(n):
    rng = np.random.default_rng(n)
    a, b = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    assert emd_exact(a, b) == pytest.approx(_enumerated_emd(a, b), rel=1e-12, abs=1e-15)


def test_exact_equals_scipy_assignment_on_an_explicit_cost_matrix():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(size=(60, 3)), rng.uniform(size=(60, 3))
    cost = np.array([[np.sum((x - y) ** 2) for y in b] for x in a])
    r, c = linear_sum_assignment(cost)
    assert abs(emd_exact(a, b) - cost[r, c].mean()) < 1e-6
    perm = exact_matching(a, b)
    assert sorted(perm.tolist()) == list(range(60))
    assert abs(np.sum((a - b[perm]) ** 2, axis=1).mean() - cost[r, c].mean()) < 1e-12


def test_exact_is_symmetric_permutation_invariant_and_zero_on_itself():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    assert emd_exact(a, b) == pytest.approx(emd_exact(b, a), rel=1e-12)
    assert emd_exact(a, b[rng.permutation(40)]) == pytest.approx(emd_exact(a, b), rel=1e-12)
    assert emd_exact(a, a[rng.permutation(40)]) == 0.0


def test_translation_gives_the_squared_shift():
    a = np.random.default_rng(5).normal(size=(30, 3))
    assert emd_exact(a, a + [0.3, 0.0, 0.4]) == pytest.approx(0.25)


def test_batch_and_torch_inputs():
    rng = np.random.default_rng(6)
    a, b = rng.normal(size=(3, 20, 3)), rng.normal(size=(3, 20, 3))
    got = emd_exact_batch(torch.tensor(a), torch.tensor(b))
    np.testing.assert_allclose(got, [emd_exact(x, y) for x, y in zip(a, b)])


def test_matches_pot_when_installed():
    ot = pytest.importorskip("ot")
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(80, 3)), rng.normal(size=(80, 3))
    w = np.full(80, 1 / 80)
    assert emd_exact(a, b) == pytest.approx(ot.emd2(w, w, ot.dist(a, b)), rel=1e-9)


@pytest.mark.parametrize("shapes", [((5, 3), (6, 3)), ((5, 2), (5, 2)), ((0, 3), (0, 3)), ((5,), (5,))])
def test_bad_shapes_raise(shapes):
    with pytest.raises(ValueError):
        emd_exact(np.zeros(shapes[0]), np.zeros(shapes[1]))


def test_unequal_sizes_message():
    with pytest.raises(ValueError, match="equal size"):
        emd_exact(np.zeros((5, 3)), np.zeros((6, 3)))
    with pytest.raises(ValueError):
        emd_approx(torch.zeros(1, 5, 3), torch.zeros(1, 6, 3))


def _pairs(n):
    rng = np.random.default_rng(8)
    out = [(rng.uniform(-1, 1, (n, 3)), rng.uniform(-1, 1, (n, 3))) for _ in range(2)]
    for _ in range(2):  # two samplings of one slightly deformed sphere
        u = rng.normal(size=(n, 3))
        v = rng.normal(size=(n, 3))
        out.append((0.8 * u / np.linalg.norm(u, axis=1, keepdims=True),
                    0.8 * np.array([1.0, 0.9, 1.1]) * v / np.linalg.norm(v, axis=1, keepdims=True) + 0.02 * rng.normal(size=(n, 3))))
    return out


def test_approx_is_a_bijection_at_least_exact_and_within_the_stated_bound():
    for a, b in _pairs(512):
        perm = approx_matching(a, b)
        assert np.array_equal(np.sort(perm), np.arange(512))
        exact = emd_exact(a, b)
        approx = emd_approx(torch.tensor(a)[None], torch.tensor(b)[None]).item()
        assert approx == pytest.approx(np.sum((a - b[perm]) ** 2, axis=1).mean(), rel=1e-12)
        assert approx >= exact - 1e-12
        assert (approx - exact) / exact <= APPROX_MAX_RELATIVE_EXCESS


def test_approx_is_much_better_than_an_arbitrary_bijection():
    a, b = _pairs(512)[2]
    exact = emd_exact(a, b)
    identity = np.sum((a - b) ** 2, axis=1).mean()
    assert identity > 10 * exact  # the bound above is not trivially met
    assert emd_approx(torch.tensor(a)[None], torch.tensor(b)[None]).item() < 1.2 * exact


def test_approx_is_exact_when_one_group_holds_everything_and_is_deterministic():
    rng = np.random.default_rng(9)
    a, b = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    assert emd_approx(torch.tensor(a)[None], torch.tensor(b)[None]).item() == pytest.approx(emd_exact(a, b), rel=1e-12)
    a, b = _pairs(300)[0]
    np.testing.assert_array_equal(approx_matching(a, b, seed=3), approx_matching(a, b, seed=3))


def test_approx_gradcheck():
    torch.manual_seed(0)
    a = torch.randn(2, 6, 3, dtype=torch.float64, requires_grad=True)
    b = torch.randn(2, 6, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(emd_approx, (a, b), eps=1e-6, atol=1e-8)
