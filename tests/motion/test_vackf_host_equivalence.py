"""adaptive=False VACKF == the host linear Kalman filters (first 8 states) for every method, to 1e-8 relative.

References: boxmot 25 KalmanFilterXYAH / KalmanFilterXYWH (incl. dt, NSA confidence and KalmanNoiseConfig) and
ultralytics' KalmanFilterXYAH / KalmanFilterXYWH (the official ByteTrack / BoT-SORT formulas).
Both evaluation paths of the time update (closed form and the literal 18-point set) are checked.
"""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.motion import VACKF

boxmot_kf = pytest.importorskip("boxmot.motion.kalman_filters")
from boxmot.motion.kalman_filters.noise import KalmanNoiseConfig  # noqa: E402
from boxmot.motion.kalman_filters.xyah import KalmanFilterXYAH  # noqa: E402
from boxmot.motion.kalman_filters.xywh import KalmanFilterXYWH  # noqa: E402

RTOL = 1e-8
HOSTS = {"xyah": KalmanFilterXYAH, "xywh": KalmanFilterXYWH}


def _close(ours, ref, what):
    ref = np.asarray(ref, dtype=float)
    ours = np.asarray(ours, dtype=float)
    assert ours.shape == ref.shape, what
    # relative to each entry, with an absolute floor of RTOL * the largest entry (structural zeros)
    atol = RTOL * max(np.abs(ref).max(), 1e-300)
    np.testing.assert_allclose(ours, ref, rtol=RTOL, atol=atol, err_msg=what)


def _box(rng, face):
    a_or_w = rng.uniform(0.3, 0.8) if face == "xyah" else rng.uniform(10, 120)
    return np.array([rng.uniform(50, 1800), rng.uniform(50, 1000), a_or_w, rng.uniform(20, 300)])




NOISE_CONFIGS = {
    "default": None,
    "scaled": KalmanNoiseConfig(
        process_position_scale=1.7,
        process_velocity_scale=0.6,
        measurement_noise_scale=2.5,
        initial_position_scale=0.8,
        initial_velocity_scale=3.0,
    ),
    "seconds": KalmanNoiseConfig(time_unit="seconds", process_velocity_scale=1.3, initial_velocity_scale=0.7),
}


@pytest.mark.parametrize("closed_form", [True, False], ids=["closed", "points"])
@pytest.mark.parametrize("noise", list(NOISE_CONFIGS))
@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_random_sequences_match_boxmot(face, noise, closed_form):
    cfg = NOISE_CONFIGS[noise]
    seconds = noise == "seconds"
    host = HOSTS[face](noise_config=cfg)
    kf = VACKF(face, adaptive=False, noise_config=cfg)
    kf._closed_form = closed_form
    rng = np.random.default_rng(hash((face, noise)) % 2**32)
    n = 6
    truth = np.array([_box(rng, face) for _ in range(n)])
    vel = np.c_[rng.normal(0, 4, (n, 2)), np.zeros((n, 2))]
    ms, Ps, hm, hP = [], [], [], []
    for z in truth:
        m, P = kf.initiate(z)
        bm, bP = host.initiate(z)
        _close(m[:8], bm, "initiate mean")
        _close(P[:8, :8], bP, "initiate cov")
        assert np.all(P[8, :8] == 0)
        ms.append(m), Ps.append(P), hm.append(bm), hP.append(bP)
    ms, Ps, hm, hP = map(np.array, (ms, Ps, hm, hP))
    for step in range(40):
        dt = (1 / 30 if seconds else None) if step % 3 else (0.05 if seconds else float(rng.uniform(0.5, 3)))
        if step % 5 == 0:  # single-track predict
            for i in range(n):
                m, P = kf.predict(ms[i], Ps[i], dt=dt)
                bm, bP = host.predict(hm[i], hP[i], dt=dt)
                _close(m[:8], bm, f"predict mean step {step}")
                _close(P[:8, :8], bP, f"predict cov step {step}")
                ms[i], Ps[i], hm[i], hP[i] = m, P, bm, bP
        else:
            ms, Ps = kf.multi_predict(ms, Ps, dt=dt)
            hm, hP = host.multi_predict(hm, hP, dt=dt)
            _close(ms[:, :8], hm, f"multi_predict mean step {step}")
            _close(Ps[:, :8, :8], hP, f"multi_predict cov step {step}")
        truth = truth + vel * (1 if dt is None else dt)
        for i in range(n):
            if rng.uniform() < 0.25:
                continue  # missed detection
            z = truth[i] + rng.normal(size=4) * np.array([3, 3, 0.01 if face == "xyah" else 2, 2])
            conf = float(rng.uniform(0, 0.95)) if step % 2 else 0.0
            zp, S = kf.project(ms[i], Ps[i], confidence=conf)
            bzp, bS = host.project(hm[i], hP[i], confidence=conf)
            _close(zp, bzp, "project mean")
            _close(S, bS, "project cov")
            meas = np.array([z, truth[(i + 1) % n], z + 5])
            for only_position in (False, True):
                for metric in ("maha", "gaussian"):
                    _close(
                        kf.gating_distance(ms[i], Ps[i], meas, only_position, metric),
                        host.gating_distance(hm[i], hP[i], meas, only_position, metric),
                        f"gating {only_position} {metric}",
                    )
            m, P = kf.update(ms[i], Ps[i], z, confidence=conf)
            bm, bP = host.update(hm[i], hP[i], z, confidence=conf)
            _close(m[:8], bm, f"update mean step {step}")
            _close(P[:8, :8], bP, f"update cov step {step}")
            ms[i], Ps[i], hm[i], hP[i] = m, P, bm, bP
    # the acceleration stays inert and decoupled in the constant-velocity special case
    assert np.abs(ms[:, 8]).max() < 1e-12
    np.testing.assert_allclose(Ps[:, 8, :8], 0, atol=1e-12 * np.abs(Ps).max())


@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_multi_update_equals_per_track_update_and_host(face):
    host = HOSTS[face]()
    kf = VACKF(face, adaptive=False)
    rng = np.random.default_rng(11)
    zs0 = np.array([_box(rng, face) for _ in range(5)])
    ms, Ps = map(np.array, zip(*(kf.initiate(z) for z in zs0)))
    ms, Ps = kf.multi_predict(ms, Ps)
    zs = zs0 + rng.normal(size=(5, 4)) * [2, 2, 0.01, 1]
    zs[:, 2] = np.abs(zs[:, 2])
    conf = rng.uniform(0, 0.9, 5)
    mu, Pu = kf.multi_update(ms, Ps, zs, confidence=conf)
    for i in range(5):
        m1, P1 = kf.update(ms[i], Ps[i], zs[i], confidence=conf[i])
        bm, bP = host.update(ms[i, :8], Ps[i, :8, :8], zs[i], confidence=conf[i])
        _close(mu[i], m1, "multi_update vs update mean")
        _close(Pu[i], P1, "multi_update vs update cov")
        _close(mu[i, :8], bm, "multi_update vs host")
        _close(Pu[i, :8, :8], bP, "multi_update vs host cov")
    # confidence=None == 0; scalar broadcasts
    a = kf.multi_update(ms, Ps, zs, confidence=None)
    b = kf.multi_update(ms, Ps, zs, confidence=0.0)
    np.testing.assert_array_equal(a[0], b[0])


@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_matches_ultralytics_formulas(face):
    ul = pytest.importorskip("ultralytics.trackers.utils.kalman_filter")
    host = ul.KalmanFilterXYAH() if face == "xyah" else ul.KalmanFilterXYWH()
    kf = VACKF(face, adaptive=False)
    rng = np.random.default_rng(21)
    z0 = _box(rng, face)
    m, P = kf.initiate(z0)
    bm, bP = host.initiate(z0)
    for step in range(60):
        if step % 2:
            M, C = kf.multi_predict(m[None], P[None])
            m, P = M[0], C[0]
            BM, BC = host.multi_predict(bm[None], bP[None])
            bm, bP = BM[0], BC[0]
        else:
            m, P = kf.predict(m, P)
            bm, bP = host.predict(bm, bP)
        _close(m[:8], bm, "ultralytics predict")
        _close(P[:8, :8], bP, "ultralytics predict cov")
        z = z0 + [2.0 * step, -1.0 * step, 0, 0.2 * step] + rng.normal(size=4) * [1, 1, 0.005, 0.5]
        _close(kf.project(m, P, confidence=None)[1], host.project(bm, bP)[1], "ultralytics project")
        _close(kf.gating_distance(m, P, z[None]), host.gating_distance(bm, bP, z[None]), "ultralytics gating")
        m, P = kf.update(m, P, z, confidence=None)
        bm, bP = host.update(bm, bP, z)
        _close(m[:8], bm, "ultralytics update")
        _close(P[:8, :8], bP, "ultralytics update cov")


def test_seconds_mode_requires_dt_like_boxmot():
    cfg = KalmanNoiseConfig(time_unit="seconds")
    kf = VACKF("xyah", noise_config=cfg)
    m, P = kf.initiate(np.array([10.0, 10.0, 0.5, 50.0]))
    with pytest.raises(ValueError, match="requires dt"):
        kf.predict(m, P)
    with pytest.raises(ValueError):
        HOSTS["xyah"](noise_config=cfg).predict(m[:8], P[:8, :8])
    # Eq. 3 constants are converted to seconds with the fixed reference interval
    assert kf.accel_threshold == pytest.approx(0.1 * 30**2)
    assert kf.accel_decay_rate == pytest.approx(0.1 * 30)


def test_hashable_by_identity():
    a, b = VACKF("xyah"), VACKF("xyah")
    groups = {a: 1, b: 2}
    assert len(groups) == 2 and groups[a] == 1 and a != b
