"""social/mahalanobis.py against analytic cases and an explicit-inverse reference."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.mahalanobis import CHI2_95_4DOF, mahalanobis_bonus, squared_distances


def _spd(rng, n):
    a = rng.normal(size=(n, 4, 4))
    return a @ np.swapaxes(a, 1, 2) + 0.5 * np.eye(4)


def test_diagonal_covariance_gives_the_sum_of_normalised_squares():
    hx = np.array([[10.0, 20.0, 0.5, 100.0]])
    S = np.diag([4.0, 9.0, 0.01, 25.0])[None]
    z = np.array([[12.0, 20.0, 0.5, 100.0], [10.0, 23.0, 0.6, 95.0]])
    d2 = squared_distances(hx, S, z)
    np.testing.assert_allclose(d2, [[1.0, 1.0 + 1.0 + 1.0]], rtol=1e-12)


def test_matches_the_explicit_inverse_on_random_covariances():
    rng = np.random.default_rng(3)
    hx, S, z = rng.normal(size=(7, 4)), _spd(rng, 7), rng.normal(size=(5, 4))
    ref = np.array([[(zj - hi) @ np.linalg.inv(Si) @ (zj - hi) for zj in z] for hi, Si in zip(hx, S)])
    np.testing.assert_allclose(squared_distances(hx, S, z), ref, rtol=1e-10, atol=1e-12)


def test_bonus_is_the_weight_at_zero_distance_and_zero_beyond_chi2():
    hx = np.zeros((1, 4))
    S = np.eye(4)[None]
    z = np.array([[0.0, 0, 0, 0], [np.sqrt(CHI2_95_4DOF) / 2, 0, 0, 0], [4.0, 0, 0, 0]])
    b = mahalanobis_bonus(hx, S, z, 0.25)
    np.testing.assert_allclose(b, [[0.25, 0.25 * 0.75, 0.0]], rtol=1e-12)


def test_empty_inputs_give_empty_matrices():
    assert squared_distances(np.zeros((0, 4)), np.zeros((0, 4, 4)), np.ones((3, 4))).shape == (0, 3)
    assert squared_distances(np.zeros((2, 4)), np.tile(np.eye(4), (2, 1, 1)), np.ones((0, 4))).shape == (2, 0)


@pytest.mark.parametrize("case, match", [
    ("shape", "must be"), ("nan", "finite"), ("not_pd", "positive definite"), ("weight", "weight"),
])
def test_bad_input_is_named(case, match):
    hx, S, z = np.zeros((1, 4)), np.eye(4)[None], np.ones((2, 4))
    if case == "shape":
        S = np.eye(3)[None]
    elif case == "nan":
        z = z.copy()
        z[0, 1] = np.nan
    elif case == "not_pd":
        S = -S
    with pytest.raises(ValueError, match=match):
        mahalanobis_bonus(hx, S, z, 1.5 if case == "weight" else 0.25)
