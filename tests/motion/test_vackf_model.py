"""VACKF's motion model (Eq. 3), batched API, numerics and input validation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion import VACKF, camera_motion, linear_measurement_update


def _state(acc=0.0, v=(3.0, 4.0)):
    return np.array([100.0, 50.0, 0.5, 80.0, v[0], v[1], 0.01, 0.2, acc])


def test_eq3_dead_zone_and_decay():
    kf = VACKF("xyah")
    small = kf.transition(_state(acc=0.1))  # |a| <= 0.1 -> 0 (constant velocity)
    assert small[8] == 0.0
    np.testing.assert_allclose(small[:8], _state()[:8] + np.r_[_state()[4:8], 0, 0, 0, 0])
    big = kf.transition(_state(acc=0.5))
    assert big[8] == pytest.approx(0.5 * math.exp(-0.1))
    neg = kf.transition(_state(acc=-0.5))
    assert neg[8] == pytest.approx(-0.5 * math.exp(-0.1))
    assert kf.transition(_state(acc=0.5), dt=3.0)[8] == pytest.approx(0.5 * math.exp(-0.3))
    # configurable threshold and rate
    kf2 = VACKF("xyah", config=SocialTrackConfig(accel_threshold=0.6, accel_decay_rate=0.5))
    assert kf2.transition(_state(acc=0.5))[8] == 0.0
    assert kf2.transition(_state(acc=0.7))[8] == pytest.approx(0.7 * math.exp(-0.5))


def test_acceleration_changes_speed_keeps_heading_and_leaves_sizes():
    kf = VACKF("xyah")
    x = _state(acc=0.5)
    y = kf.transition(x)
    lam = 0.1
    phi1 = (1 - math.exp(-lam)) / lam
    phi2 = (1 - phi1) / lam
    u = np.array([0.6, 0.8])
    np.testing.assert_allclose(y[4:6], x[4:6] + 0.5 * phi1 * u)
    np.testing.assert_allclose(y[0:2], x[0:2] + x[4:6] + 0.5 * phi2 * u)
    assert y[4] * x[5] - y[5] * x[4] == pytest.approx(0.0, abs=1e-12)  # same heading
    assert np.linalg.norm(y[4:6]) == pytest.approx(5.0 + 0.5 * phi1)
    np.testing.assert_allclose(y[2:4], x[2:4] + x[6:8])  # sizes: constant velocity only
    np.testing.assert_allclose(y[6:8], x[6:8])
    # zero velocity: no direction, acceleration does nothing to the centre
    z = kf.transition(_state(acc=0.5, v=(0.0, 0.0)))
    np.testing.assert_allclose(z[:2], [100.0, 50.0])
    assert np.isfinite(z).all()
    # decay rate 0: textbook constant acceleration
    kf0 = VACKF("xyah", config=SocialTrackConfig(accel_decay_rate=0.0))
    y0 = kf0.transition(x, dt=2.0)
    np.testing.assert_allclose(y0[0:2], x[0:2] + 2 * x[4:6] + 0.5 * 0.5 * 4 * u)


@pytest.mark.parametrize("face", ["xyah", "xywh"])
@pytest.mark.parametrize("dt", [None, 0.5, 2.0])
def test_closed_form_equals_the_literal_point_set(face, dt):
    rng = np.random.default_rng(7)
    kf = VACKF(face)
    n = 40
    M = np.c_[rng.uniform(100, 900, (n, 2)), rng.uniform(0.3, 40, (n, 1)), rng.uniform(20, 100, (n, 1)),
              rng.normal(0, 3, (n, 4)), rng.normal(0, 0.3, (n, 1))]
    M[0, 4:6] = 0.0
    M[1, 8] = 0.05  # inside the dead zone
    A = rng.normal(size=(n, 9, 9))
    C = A @ np.swapaxes(A, 1, 2) * 0.3 + 0.01 * np.eye(9)
    m1, P1 = kf._predict_closed(M, C, dt)
    m2, P2 = kf._predict_points(M, C, dt)
    np.maximum(m2[:, 2:4], 1e-4, out=m2[:, 2:4])
    np.testing.assert_allclose(m1, m2, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(P1, P2, rtol=1e-9, atol=1e-10 * np.abs(P2).max())
    # the acceleration really couples into position / velocity (nonlinear model, not the CV special case)
    lin = VACKF(face, adaptive=False)._predict_closed(M, C, dt)[1]
    assert np.abs(P1[:, :8, :8] - lin[:, :8, :8]).max() > 1e-3


def test_multi_predict_equals_predict_and_dt_none_is_one_frame_model():
    kf = VACKF("xywh")
    rng = np.random.default_rng(8)
    ms, Ps = map(np.array, zip(*(kf.initiate(np.array([100.0 * i, 50, 20 + i, 40 + i])) for i in range(1, 5))))
    ms[:, 4:6] = rng.normal(0, 2, (4, 2))
    ms[:, 8] = [0.0, 0.3, -0.4, 0.05]
    M, C = kf.multi_predict(ms, Ps)
    for i in range(4):
        m, P = kf.predict(ms[i], Ps[i])
        np.testing.assert_allclose(M[i], m, rtol=1e-13)
        np.testing.assert_allclose(C[i], P, rtol=1e-13)
    e0 = kf.multi_predict(np.zeros((0, 9)), np.zeros((0, 9, 9)))
    assert e0[0].shape == (0, 9) and e0[1].shape == (0, 9, 9)


@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_update_position_is_a_linear_update_of_the_centre(face):
    kf = VACKF(face)
    rng = np.random.default_rng(9)
    z = np.array([[300, 200, 0.5 if face == "xyah" else 30, 70.0], [800, 100, 0.4 if face == "xyah" else 50, 120.0]])
    ms, Ps = map(np.array, zip(*(kf.initiate(zz) for zz in z)))
    ms, Ps = kf.multi_predict(ms, Ps)
    c = z[:, :2] + rng.normal(0, 3, (2, 2))
    scale = np.array([2.0, 3.0])
    mu, Pu = kf.update_position(ms, Ps, c, noise_scale=scale)
    sx = ms[:, 3] if face == "xyah" else ms[:, 2]
    R = np.zeros((2, 2, 2))
    R[:, 0, 0] = (scale * sx / 20) ** 2
    R[:, 1, 1] = (scale * ms[:, 3] / 20) ** 2
    H = np.eye(2, 9)
    mr, Pr = linear_measurement_update(ms, Ps, c, H, R)
    np.testing.assert_allclose(mu, mr, rtol=1e-10)
    np.testing.assert_allclose(Pu, Pr, rtol=1e-10, atol=1e-12)
    m1, _ = kf.update_position(ms, Ps, c, noise_scale=2.0)
    assert np.all(np.abs(m1[:, :2] - c) < np.abs(ms[:, :2] - c) + 1e-9)


def test_camera_motion_matches_kron_rotation_and_keeps_acceleration_for_rotations():
    rng = np.random.default_rng(10)
    kf = VACKF("xywh")
    ms, Ps = map(np.array, zip(*(kf.initiate(np.array([100.0 * i, 50, 20, 40])) for i in range(1, 4))))
    ms[:, 4:6] = rng.normal(0, 2, (3, 2))
    ms[:, 8] = [0.2, -0.3, 0.0]
    Ps[:, 8, :4] = Ps[:, :4, 8] = 0.01
    th = 0.05
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    W = np.c_[R, [4.0, -2.0]]
    M, C = camera_motion(ms, Ps, W)
    K = np.kron(np.eye(4), R)
    np.testing.assert_allclose(M[:, :8], ms[:, :8] @ K.T + np.r_[4.0, -2.0, np.zeros(6)], rtol=1e-12)
    np.testing.assert_allclose(C[:, :8, :8], K @ Ps[:, :8, :8] @ K.T, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(M[:, 8], ms[:, 8], rtol=1e-12)  # a rotation keeps the speed change
    np.testing.assert_allclose(C[:, 8, 8], Ps[:, 8, 8], rtol=1e-12)
    # a zoom by 1.1 scales the speed and therefore the acceleration
    M2, _ = camera_motion(ms, Ps, np.c_[1.1 * np.eye(2), [0.0, 0.0]])
    np.testing.assert_allclose(M2[:, 8], 1.1 * ms[:, 8], rtol=1e-12)
    # ultralytics' variant: |R| on the size blocks
    M3, _ = camera_motion(ms, Ps, W, sizes="abs")
    np.testing.assert_allclose(M3[:, 2:4], ms[:, 2:4] @ np.abs(R).T, rtol=1e-12)
    with pytest.raises(ValueError, match="2x3"):
        camera_motion(ms, Ps, np.eye(3))


def test_long_run_with_90_percent_missing_stays_finite_and_positive_definite():
    """100,000 sequential steps (a prediction every step, a detection on a random 10 % of them).

    Two boxes (12 px and 200 px high) share the missing-detection pattern and run as one batch of 2 (each is
    a full 100k-step sequence; the batch only shares the Python overhead). The targets speed up, slow
    down, stop and turn; detections carry noise and 1 % gross outliers. Every 100 steps all covariances must
    pass a Cholesky, be exactly symmetric and finite.
    """
    kf = VACKF("xyah")
    rng = np.random.default_rng(12)
    steps = 100_000
    h = np.array([12.0, 200.0])
    pos = np.array([[300.0, 300.0], [900.0, 500.0]])
    ms, Ps = map(np.array, zip(*(kf.initiate(np.r_[p, 0.5, hh]) for p, hh in zip(pos, h))))
    observed = rng.uniform(size=steps) < 0.1
    t = np.arange(steps)
    speed = 4.0 * np.clip(np.sin(t / 700.0), 0, None)[:, None] * np.array([1.0, 3.0])  # go, slow down, stop
    heading = t / 300.0
    noise = rng.normal(size=(steps, 2, 2)) * (h[None, :, None] / 20)
    noise[rng.uniform(size=(steps, 2)) < 0.01] *= 20  # outliers
    n_updates = 0
    for k in range(steps):
        ms, Ps = kf.multi_predict(ms, Ps)
        pos = np.mod(pos + speed[k][:, None] * np.array([np.cos(heading[k]), np.sin(heading[k])]), 2000.0)
        if observed[k]:
            z = np.c_[pos + noise[k], np.full(2, 0.5), h]
            ms, Ps = kf.multi_update(ms, Ps, z)
            n_updates += 1
        if k % 100 == 0:
            assert np.isfinite(ms).all() and np.isfinite(Ps).all(), k
            np.linalg.cholesky(Ps)  # raises if any is not positive definite
            assert np.array_equal(Ps, np.swapaxes(Ps, 1, 2)), k
    np.linalg.cholesky(Ps)
    assert np.isfinite(ms).all()
    assert 9_000 < n_updates < 11_000


def test_bad_inputs_raise_value_error_naming_the_problem():
    kf = VACKF("xywh")
    m, P = kf.initiate(np.array([10.0, 10.0, 5.0, 8.0]))
    with pytest.raises(ValueError, match="shape"):
        kf.initiate(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.initiate(np.array([1.0, np.nan, 3.0, 4.0]))
    with pytest.raises(ValueError, match="width w and height h"):
        kf.initiate(np.array([1.0, 2.0, 0.0, 4.0]))
    with pytest.raises(ValueError, match="width w and height h"):
        kf.update(m, P, np.array([1.0, 2.0, 3.0, -4.0]))
    with pytest.raises(ValueError, match=r"aspect ratio a and height h"):
        VACKF("xyah").initiate(np.array([1.0, 2.0, -0.5, 4.0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.update(m, P, np.array([1.0, np.inf, 3.0, 4.0]))
    with pytest.raises(ValueError, match=r"mean must have shape \(9,\)"):
        kf.predict(m[:8], P[:8, :8])
    with pytest.raises(ValueError, match=r"covariance must have shape"):
        kf.update(m, P[:8, :8], np.array([1.0, 2.0, 3.0, 4.0]))
    bad = P.copy()
    bad[3, 3] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.predict(m, bad)
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.update(m, bad, np.array([1.0, 2.0, 3.0, 4.0]))
    with pytest.raises(ValueError, match=r"means must have shape \(N, 9\)"):
        kf.multi_predict(m, P)
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.multi_predict(np.array([m, m * np.nan]), np.array([P, P]))
    with pytest.raises(ValueError, match=r"measurements must have shape \(2, 4\)"):
        kf.multi_update(np.array([m, m]), np.array([P, P]), np.zeros((3, 4)))
    with pytest.raises(ValueError, match="width w and height h must be > 0"):
        kf.multi_update(np.array([m, m]), np.array([P, P]), np.array([[1, 2, 3, 4], [1, 2, 0, 4.0]]))
    with pytest.raises(ValueError, match="dt"):
        kf.predict(m, P, dt=0.0)
    with pytest.raises(ValueError, match="dt"):
        kf.predict(m, P, dt=True)
    with pytest.raises(ValueError, match="confidence"):
        kf.update(m, P, np.array([1.0, 2.0, 3.0, 4.0]), confidence=1.5)
    with pytest.raises(ValueError, match="centres"):
        kf.update_position(np.array([m]), np.array([P]), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="noise_scale"):
        kf.update_position(np.array([m]), np.array([P]), np.zeros((1, 2)), noise_scale=-1.0)
    with pytest.raises(ValueError, match="metric"):
        kf.gating_distance(m, P, np.zeros((1, 4)), metric="cosine")
    with pytest.raises(ValueError, match="measurement must be"):
        VACKF("xyxy")
    neg_h = m.copy()
    neg_h[3] = -1.0
    with pytest.raises(ValueError, match="height h must be > 0"):
        kf.predict(neg_h, P)


def test_initiate_noise_and_api_attributes():
    kf = VACKF("xyah")
    assert (kf.ndim, kf.dim_x, kf.measurement) == (4, 9, "xyah")
    m, P = kf.initiate(np.array([10.0, 20.0, 0.5, 64.0]))
    np.testing.assert_array_equal(m, [10, 20, 0.5, 64, 0, 0, 0, 0, 0])
    assert P[8, 8] == pytest.approx((64 / 640) ** 2)  # one step of acceleration process noise
    assert np.count_nonzero(P - np.diag(np.diag(P))) == 0


@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_update_equals_cubature_measurement_update_from_predicted_points(face):
    """Eq. 5-6 with points redrawn from the predicted (mean, cov) == VACKF.update's exact linear update."""
    from socialtrack_plugins.motion import cubature_measurement_update

    kf = VACKF(face)
    z0 = np.array([300.0, 200.0, 0.5 if face == "xyah" else 40.0, 90.0])
    m, P = kf.initiate(z0)
    m[4:6], m[8] = [3.0, -2.0], 0.4
    for _ in range(3):
        m, P = kf.predict(m, P)
    z = z0 + [9.0, -6.0, 0.01, 1.0]
    _, S = kf.project(m, P, confidence=0.3)
    R = S - P[:4, :4]
    mc, Pc = cubature_measurement_update(lambda X: X[..., :4], m, P, z, R)
    mu, Pu = kf.update(m, P, z, confidence=0.3)
    np.testing.assert_allclose(mu, mc, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(Pu, Pc, rtol=1e-9, atol=1e-12 * np.abs(P).max())


def test_methods_never_modify_their_inputs():
    kf = VACKF("xywh")
    ms, Ps = map(np.array, zip(*(kf.initiate(np.array([100.0 * i, 50, 20, 40])) for i in range(1, 4))))
    ms[:, 4:6], ms[:, 8] = 2.0, 0.5
    ms.setflags(write=False)
    Ps.setflags(write=False)
    zs = np.array([[101.0, 51, 20, 40], [202, 49, 21, 41], [299, 50, 19, 39]])
    zs.setflags(write=False)
    kf.multi_predict(ms, Ps)
    kf.multi_predict(ms, Ps, dt=2.0)
    kf.multi_update(ms, Ps, zs)
    kf.update_position(ms, Ps, zs[:, :2])
    kf.predict(ms[0], Ps[0])
    kf.update(ms[0], Ps[0], zs[0])
    kf.project(ms[0], Ps[0])
    kf.gating_distance(ms[0], Ps[0], zs)
    camera_motion(ms, Ps, np.array([[1.0, 0.01, 2.0], [-0.01, 1.0, 3.0]]))


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("adaptive", [True, False])
def test_multi_predict_own_equals_multi_predict_and_checks_all_but_pd(measurement, adaptive):
    from socialtrack_plugins.motion import VACKF

    kf = VACKF(measurement=measurement, adaptive=adaptive)
    rng = np.random.default_rng(3)
    states = []
    for _ in range(12):
        z = np.array([rng.uniform(0, 1000), rng.uniform(0, 600), 0.5 if measurement == "xyah" else 40.0, 90.0])
        m, P = kf.initiate(z)
        m[4:6] = rng.normal(0, 3, 2)
        m[8] = rng.normal(0, 0.5)
        states.append((m, P))
    means, covs = np.stack([s[0] for s in states]), np.stack([s[1] for s in states])
    for _ in range(5):  # a few steps, so that the covariances fill in
        a, b = kf.multi_predict(means, covs)
        c, d = kf.multi_predict_own(means, covs)
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
        means, covs = a, b
    for dt in (None, 2.0):
        np.testing.assert_array_equal(kf.multi_predict(means, covs, dt=dt)[1], kf.multi_predict_own(means, covs, dt=dt)[1])
    e0, e1 = kf.multi_predict_own(np.zeros((0, 9)), np.zeros((0, 9, 9)))
    assert e0.shape == (0, 9) and e1.shape == (0, 9, 9)
    bad = means.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.multi_predict_own(bad, covs)
    bad = means.copy()
    bad[2, 3] = -1.0
    with pytest.raises(ValueError, match="must be > 0"):
        kf.multi_predict_own(bad, covs)
    with pytest.raises(ValueError, match="shape"):
        kf.multi_predict_own(means[:, :8], covs)
    with pytest.raises(ValueError, match="shape"):
        kf.multi_predict_own(means, covs[:-1])
    not_pd = covs.copy()
    not_pd[0, 0, 0] = -1.0  # the public method refuses it; the own-state path leaves it to update
    with pytest.raises(ValueError, match="positive definite|variance"):
        kf.multi_predict(means, not_pd)
    kf.multi_predict_own(means, not_pd)


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_update_position_own_equals_update_position_and_checks_all_but_pd(measurement):
    from socialtrack_plugins.motion import VACKF

    kf = VACKF(measurement=measurement, adaptive=True)
    rng = np.random.default_rng(8)
    states = [kf.initiate(np.array([rng.uniform(0, 900), rng.uniform(0, 500),
                                    0.45 if measurement == "xyah" else 35.0, rng.uniform(40, 200)]))
              for _ in range(9)]
    means, covs = kf.multi_predict(np.stack([s[0] for s in states]), np.stack([s[1] for s in states]))
    centres = means[:, :2] + rng.normal(0, 4, (9, 2))
    scales = rng.uniform(1, 5, 9)
    for ns in (2.0, scales):
        a, b = kf.update_position(means, covs, centres, ns)
        c, d = kf.update_position_own(means, covs, centres, ns)
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)
    e0, e1 = kf.update_position_own(np.zeros((0, 9)), np.zeros((0, 9, 9)), np.zeros((0, 2)))
    assert e0.shape == (0, 9) and e1.shape == (0, 9, 9)
    bad = means.copy()
    bad[1, 5] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        kf.update_position_own(bad, covs, centres)
    with pytest.raises(ValueError, match="centres"):
        kf.update_position_own(means, covs, centres[:-1])
    with pytest.raises(ValueError, match="noise_scale"):
        kf.update_position_own(means, covs, centres, -1.0)
    not_pd = covs.copy()
    not_pd[4, 2, 2] = -5.0
    with pytest.raises(ValueError, match="positive definite|variance"):
        kf.update_position(means, not_pd, centres)
    kf.update_position_own(means, not_pd, centres)  # left to the checks of update and the public methods


def test_normalise_warp_and_is_identity_read_as_numpy_does():
    from socialtrack_plugins.motion.cmc import is_identity, normalise_warp

    eye = np.eye(3)
    for last, ok in (([0, 0, 1], True), ([5e-9, -5e-9, 1 + 9e-6], True), ([2e-8, 0, 1], False),
                     ([0, 0, 1 + 2e-5], False), ([np.nan, 0, 1], False)):
        W = eye.copy()
        W[2] = last
        assert ok == bool(np.allclose(W[2], [0, 0, 1]))
        if ok:
            assert normalise_warp(W).shape == (2, 3)
        else:
            with pytest.raises(ValueError, match="projective"):
                normalise_warp(W)
    for W, same in ((np.eye(2, 3), True), (-0.0 + np.eye(2, 3), True), (np.eye(2, 3) + 1e-300, False)):
        assert is_identity(W) is same is bool(np.array_equal(W, np.eye(2, 3)))
