"""Robust group compensation (social/group_comp.py) against independent references."""
import numpy as np
import pytest

from socialtrack_plugins.social.group_comp import group_shift, weighted_median


def test_weighted_median_uniform_matches_numpy_for_odd_rows():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(50, 7))
    np.testing.assert_allclose(weighted_median(v, np.ones_like(v)), np.median(v, axis=1))


def test_weighted_median_integer_weights_equal_repetition():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(20, 5))
    w = rng.integers(0, 4, size=(20, 5)).astype(float)
    w[:, 0] += 1  # no empty row
    out = weighted_median(v, w)
    for i in range(20):
        rep = np.repeat(v[i], w[i].astype(int))
        ref = np.sort(rep)[(len(rep) - 1) // 2]  # lower median
        assert out[i] == pytest.approx(ref)


def test_weighted_median_zero_weight_row_is_nan():
    assert np.isnan(weighted_median(np.ones((1, 3)), np.zeros((1, 3)))[0])


def _scene(innov):
    m = len(innov)
    high_pos = np.stack([np.arange(m) * 50.0, np.zeros(m)], axis=1)
    vel = np.ones((m, 2))
    return high_pos, vel


def test_shared_shift_applied_and_outliers_ignored():
    innov = np.array([[5.0, -2.0]] * 6 + [[80.0, 40.0]])  # one switched neighbour
    hp, hv = _scene(innov)
    gs = group_shift([[10.0, 10.0]], [[1.0, 1.0]], [[20.0, 50.0]], hp, hv, innov, coherence=1.0)
    assert gs.applied[0]
    np.testing.assert_allclose(gs.shift[0], [5.0, -2.0])


def test_incoherent_neighbours_are_left_alone():
    rng = np.random.default_rng(2)
    innov = rng.normal(0, 10, size=(12, 2))
    innov[:, 0] += 1.0  # a small common part under a large independent spread
    hp, hv = _scene(innov)
    gs = group_shift([[10.0, 10.0]], [[1.0, 1.0]], [[20.0, 50.0]], hp, hv, innov, coherence=1.0)
    assert not gs.applied[0]
    np.testing.assert_array_equal(gs.shift[0], [0.0, 0.0])


def test_min_neighbours_and_knn():
    innov = np.array([[3.0, 0.0], [3.0, 0.0]])
    hp, hv = _scene(innov)
    assert not group_shift([[0.0, 0.0]], [[1, 1]], [[20, 50]], hp, hv, innov, min_neighbours=3).applied[0]
    innov = np.array([[3.0, 0.0]] * 3 + [[-9.0, 0.0]] * 4)
    hp, hv = _scene(innov)  # the three +3 voters are the nearest to x = 0
    gs = group_shift([[0.0, 0.0]], [[1, 1]], [[20, 50]], hp, hv, innov, neighbours="knn", k=3)
    np.testing.assert_allclose(gs.shift[0], [3.0, 0.0])


def test_significance_gate_rejects_few_noisy_voters_accepts_many_consistent():
    rng = np.random.default_rng(3)
    innov = np.array([[2.0, 0.0]]) + rng.normal(0, 1.5, size=(3, 2))
    hp, hv = _scene(innov)
    few = group_shift([[0.0, 0.0]], [[1, 1]], [[20, 50]], hp, hv, innov, significance=8.0)
    assert not few.applied[0]
    innov = np.array([[6.0, 0.0]]) + rng.normal(0, 0.5, size=(40, 2))
    hp, hv = _scene(innov)
    many = group_shift([[0.0, 0.0]], [[1, 1]], [[20, 50]], hp, hv, innov, significance=8.0)
    assert many.applied[0]
    assert many.shift[0, 0] == pytest.approx(6.0, abs=0.5)
