"""The batched cubature rule (paper Eq. 4-6) against analytic results and filterpy's CubatureKalmanFilter."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion import (
    VACKF,
    cubature_measurement_update,
    cubature_points,
    cubature_time_update,
    cubature_transform,
    linear_measurement_update,
    robust_cholesky,
)


def _random_gaussians(rng, n_batch, n, scale=1.0):
    A = rng.normal(size=(n_batch, n, n))
    P = A @ np.swapaxes(A, 1, 2) * scale + 0.1 * np.eye(n)
    m = rng.normal(size=(n_batch, n)) * 10
    return m, P


def test_points_reproduce_mean_and_covariance():
    rng = np.random.default_rng(0)
    m, P = _random_gaussians(rng, 7, 5)
    X = cubature_points(m, P)
    assert X.shape == (7, 10, 5)
    mm, PP = cubature_transform(X)
    np.testing.assert_allclose(mm, m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(PP, P, rtol=1e-12, atol=1e-12)
    # single Gaussian in, single out; order = filterpy's (x + sqrt(n) L e_i, then x - ...)
    x1 = cubature_points(m[0], P[0])
    L = np.linalg.cholesky(P[0])
    np.testing.assert_allclose(x1[0], m[0] + np.sqrt(5) * L[:, 0])
    np.testing.assert_allclose(x1[5 + 2], m[0] - np.sqrt(5) * L[:, 2])


def test_time_update_is_exact_for_linear_f():
    rng = np.random.default_rng(1)
    m, P = _random_gaussians(rng, 4, 6)
    F = rng.normal(size=(6, 6))
    Q = np.diag(rng.uniform(0.1, 1, 6))
    mp, Pp = cubature_time_update(lambda X: X @ F.T, m, P, Q)
    np.testing.assert_allclose(mp, m @ F.T, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(Pp, F @ P @ F.T + Q, rtol=1e-10, atol=1e-10)


def test_centred_covariance_survives_large_means():
    """Eq. 4's E[XX^T] - xx^T form loses ~all digits here; the centred form does not."""
    m = np.array([1.0e6, 2.0e6, 0.5])
    P = np.diag([4.0, 4.0, 1e-8])
    _, Pp = cubature_time_update(lambda X: X, m, P)
    np.testing.assert_allclose(np.diag(Pp), np.diag(P), rtol=1e-9)


def test_measurement_update_redraws_points_and_equals_linear_update():
    rng = np.random.default_rng(2)
    m, P = _random_gaussians(rng, 5, 6)
    H = rng.normal(size=(3, 6))
    R = np.diag([0.5, 1.0, 2.0])
    z = rng.normal(size=(5, 3))
    m1, P1 = cubature_measurement_update(lambda X: X @ H.T, m, P, z, R)
    m2, P2 = linear_measurement_update(m, P, z, H, R)
    # textbook Kalman update
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    m3 = m + np.einsum("nij,nj->ni", K, z - m @ H.T)
    P3 = P - K @ S @ np.swapaxes(K, 1, 2)
    for a, b in ((m1, m3), (m2, m3)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    for a, b in ((P1, P3), (P2, P3)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_robust_cholesky_repairs_only_bad_matrices_and_never_nans():
    rng = np.random.default_rng(3)
    _, P = _random_gaussians(rng, 3, 4)
    good = P.copy()
    P[1] = np.outer([1, 2, 3, 4], [1, 2, 3, 4])  # rank 1
    P[2] = np.diag([1.0, -1e-9, 2.0, 3.0])  # slightly indefinite
    L = robust_cholesky(P)
    assert np.isfinite(L).all()
    np.testing.assert_array_equal(L[0], np.linalg.cholesky(good[0]))
    for k in (1, 2):
        LL = L[k] @ L[k].T
        assert np.linalg.eigvalsh(LL).min() > 0
        np.testing.assert_allclose(LL, P[k].clip(min=0) if k == 2 else P[k], atol=1e-6 * np.abs(P[k]).max())
    # asymmetric round-off is symmetrised
    A = good[0] + 1e-13 * rng.normal(size=(4, 4))
    np.testing.assert_allclose(robust_cholesky(A) @ robust_cholesky(A).T, 0.5 * (A + A.T), rtol=1e-12)
    zero = robust_cholesky(np.zeros((3, 3)))
    assert np.isfinite(zero).all()
    with pytest.raises(ValueError, match="NaN or inf"):
        robust_cholesky(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="shape"):
        robust_cholesky(np.zeros((3, 4)))


def _polar_f(x, dt=1.0):
    """A nonlinear model: x, y, speed, heading, turn rate (coordinated turn)."""
    x = np.asarray(x, dtype=float)
    out = x.copy()
    out[..., 0] = x[..., 0] + dt * x[..., 2] * np.cos(x[..., 3])
    out[..., 1] = x[..., 1] + dt * x[..., 2] * np.sin(x[..., 3])
    out[..., 3] = x[..., 3] + dt * x[..., 4]
    return out


def test_time_update_matches_filterpy_ckf_on_nonlinear_model():
    kalman = pytest.importorskip("filterpy.kalman")
    rng = np.random.default_rng(4)
    m, P = _random_gaussians(rng, 6, 5, scale=0.05)
    m[:, 2] = np.abs(m[:, 2]) + 1
    Q = np.diag([0.1, 0.1, 0.01, 0.001, 1e-4])
    ours_m, ours_P = cubature_time_update(_polar_f, m, P, Q)
    for i in range(6):
        ckf = kalman.CubatureKalmanFilter(dim_x=5, dim_z=2, dt=1.0, hx=lambda x: x[:2], fx=_polar_f)
        ckf.x = m[i].reshape(-1, 1).copy()  # filterpy keeps x as a column after predict (host-anatomy §7)
        ckf.P = P[i].copy()
        ckf.Q = Q
        ckf.predict()
        np.testing.assert_allclose(ours_m[i], np.ravel(ckf.x), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(ours_P[i], ckf.P, rtol=1e-8, atol=1e-9)
    # the linear part is not all there is: the nonlinear mean differs from f(mean)
    assert np.abs(ours_m - _polar_f(m)).max() > 1e-3


def test_time_update_matches_filterpy_on_vackf_pointwise_model():
    """filterpy as the oracle for the cubature rule applied to VACKF's own f (``transition`` without a fixed
    heading: each point's own)."""
    kalman = pytest.importorskip("filterpy.kalman")
    kf = VACKF("xyah")
    rng = np.random.default_rng(5)
    m = np.array([300.0, 200.0, 0.5, 60.0, 2.0, -1.0, 0.0, 0.1, 0.4])
    A = rng.normal(size=(9, 9)) * 0.2
    P = A @ A.T + np.diag([4, 4, 1e-4, 4, 1, 1, 1e-8, 0.1, 0.05])
    f = lambda X: kf.transition(X)  # noqa: E731
    ours_m, ours_P = cubature_time_update(f, m, P)
    ckf = kalman.CubatureKalmanFilter(dim_x=9, dim_z=4, dt=1.0, hx=lambda x: x[:4], fx=lambda x, dt: kf.transition(x))
    ckf.x = m.reshape(-1, 1).copy()
    ckf.P = P.copy()
    ckf.Q = np.zeros((9, 9))
    ckf.predict()
    np.testing.assert_allclose(ours_m, np.ravel(ckf.x), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ours_P, ckf.P, rtol=1e-7, atol=1e-8)
    # and the model really is nonlinear here
    assert np.abs(ours_m - kf.transition(m)).max() > 1e-3


def test_filterpy_update_omits_hqh_but_ours_does_not():
    """filterpy reuses the propagated points in update (S misses H Q H^T); ours redraws (host-anatomy §7)."""
    kalman = pytest.importorskip("filterpy.kalman")
    F = np.array([[1.0, 1.0], [0.0, 1.0]])
    Q = np.diag([4.0, 1.0])
    R = np.array([[1.0]])
    m0, P0 = np.array([0.0, 1.0]), np.diag([10.0, 2.0])
    ckf = kalman.CubatureKalmanFilter(dim_x=2, dim_z=1, dt=1.0, hx=lambda x: x[:1], fx=lambda x, dt: F @ x)
    ckf.x, ckf.P, ckf.Q, ckf.R = m0.reshape(-1, 1).copy(), P0.copy(), Q, R
    ckf.predict()
    ckf.update(np.array([[2.0]]))
    mp, Pp = cubature_time_update(lambda X: X @ F.T, m0, P0, Q)
    mu, Pu = cubature_measurement_update(lambda X: X[..., :1], mp, Pp, np.array([2.0]), R)
    exact_S = (F @ P0 @ F.T + Q)[0, 0] + 1.0
    assert abs(ckf.S[0, 0] - exact_S) > 1.0  # filterpy's S is short by (H Q H^T) = 4
    np.testing.assert_allclose(ckf.S[0, 0], exact_S - Q[0, 0], rtol=1e-12)
    K = Pp[:, 0] / exact_S
    np.testing.assert_allclose(mu, mp + K * (2.0 - mp[0]), rtol=1e-12)
    np.testing.assert_allclose(Pu, Pp - np.outer(K, K) * exact_S, rtol=1e-12, atol=1e-12)
