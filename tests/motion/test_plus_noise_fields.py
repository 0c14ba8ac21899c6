"""The SocialTrack+ noise fields of VACKF. ``velocity_noise_adapt`` (innovation-adaptive velocity noise) against a
reference built here: the filter without it, the normalised innovation squared computed by ``numpy.linalg.solve``,
and the velocity variances grown by ``(min(NIS / 4, cap) - 1)`` times the per-frame velocity process variance.
``measurement_noise_scale`` against the same filter given boxmot's ``measurement_noise_scale`` (an independent path
through ``noise_config``)."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins import kernels
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion.vackf import VACKF

CAP = 16.0


def _pair(measurement: str, adaptive: bool = True):
    base = SocialTrackConfig.preset("plus")
    return (VACKF(measurement, adaptive, config=base),
            VACKF(measurement, adaptive, config=base.replace(velocity_noise_adapt=CAP)))


def _track(kf: VACKF, rng: np.random.Generator):
    z = np.array([rng.uniform(100, 1800), rng.uniform(100, 900), rng.uniform(0.3, 0.6), rng.uniform(30, 300)])
    if kf.measurement == "xywh":
        z[2] *= z[3]
    m, P = kf.initiate(z)
    for _ in range(4):
        m, P = kf.predict(m, P)
        m, P = kf.update(m, P, m[:4] + np.array([1.0, -1.0, 0.0, 0.5]))
    return kf.predict(m, P)


def _reference(off: VACKF, m, P, z):
    """The update without adaptation, then the velocity variances grown as the config field says."""
    mean, cov = off.update(m, P, z)
    S = P[:4, :4] + np.diag(off._meas_var(m[None], 0.0)[0])
    y = z - m[:4]
    nis = float(y @ np.linalg.solve(S, y))
    grow = min(nis / 4.0, CAP) - 1.0
    cov = cov.copy()
    if grow > 0:
        q = off._base_process_var(mean[None])[0] * off._q_disc
        for i in range(4, 8):
            cov[i, i] += grow * q[i]
    return mean, cov, nis


@pytest.mark.parametrize("kernels_on", [True, False])
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("adaptive", [True, False])
def test_update_grows_the_velocity_variance_by_the_innovation(measurement, adaptive, kernels_on, monkeypatch):
    if kernels_on and not kernels.ENABLED:
        pytest.skip("numba not installed")
    monkeypatch.setattr(kernels, "ENABLED", kernels_on and kernels.ENABLED)
    rng = np.random.default_rng(5)
    off, on = _pair(measurement, adaptive)
    seen = {"small": 0, "large": 0, "capped": 0}
    for i in range(60):
        m, P = _track(off, rng)
        h = m[3]
        jump = (0.01, 0.1, 0.3, 1.0)[i % 4] * h  # from well inside the prediction to far outside it
        z = m[:4] + np.array([jump, -0.5 * jump, 0.0, 0.05 * jump])
        if measurement == "xywh":
            z[2] = m[2] + 0.05 * jump
        ref_m, ref_P, nis = _reference(off, m, P, z)
        got_m, got_P = on.update(m, P, z)
        np.testing.assert_allclose(got_m, ref_m, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(got_P, ref_P, rtol=1e-10, atol=1e-9 * np.abs(ref_P).max())
        assert np.array_equal(got_P, got_P.T) and np.all(np.linalg.eigvalsh(got_P) > 0)
        if nis <= 4.0:
            seen["small"] += 1
            assert np.array_equal(got_P, off.update(m, P, z)[1])  # below the chi-square mean: untouched
        else:
            seen["large" if nis < 4 * CAP else "capped"] += 1
            assert np.all(np.diag(got_P)[4:8] >= np.diag(ref_P)[4:8] - 1e-9)
            assert np.diag(got_P)[4] > np.diag(off.update(m, P, z)[1])[4]
            np.testing.assert_array_equal(got_P[:4, :4], off.update(m, P, z)[1][:4, :4])  # positions as without
    assert all(v > 0 for v in seen.values()), seen  # every branch was exercised


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_multi_update_is_the_one_track_update(measurement):
    rng = np.random.default_rng(9)
    _, on = _pair(measurement)
    states = [_track(on, rng) for _ in range(12)]
    M = np.stack([s[0] for s in states])
    P = np.stack([s[1] for s in states])
    Z = M[:, :4] + rng.normal(0, 1, (12, 4)) * (M[:, 3:4] * np.array([0.3, 0.3, 0.0, 0.05]))
    if measurement == "xywh":
        Z[:, 2] = M[:, 2]
    bm, bP = on.multi_update(M, P, Z)
    for k in range(12):
        m1, P1 = on.update(M[k], P[k], Z[k])
        np.testing.assert_allclose(bm[k], m1, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(bP[k], P1, rtol=1e-9, atol=1e-9 * np.abs(P1).max())


def test_a_turn_is_learnt_faster():
    """A track (box height 100 px, so a position measurement std of 5 px) moving right at 15 px / frame turns to
    move down at 15 px / frame: with the adaptation the velocity estimate reaches 3/4 of the new velocity in fewer
    frames, and a track that goes straight on is estimated exactly as without it."""
    off, on = _pair("xyah")
    frames = {}
    for name, kf in (("off", off), ("on", on)):
        m, P = kf.initiate(np.array([500.0, 300.0, 0.4, 100.0]))
        pos = np.array([500.0, 300.0])
        for t in range(40):
            m, P = kf.predict(m, P)
            pos = pos + np.array([15.0, 0.0])
            m, P = kf.update(m, P, np.array([pos[0], pos[1], 0.4, 100.0]))
        for t in range(1, 60):
            m, P = kf.predict(m, P)
            pos = pos + np.array([0.0, 15.0])
            m, P = kf.update(m, P, np.array([pos[0], pos[1], 0.4, 100.0]))
            if m[5] > 11.25 and name not in frames:
                frames[name] = t
    assert frames["on"] < frames["off"], frames
    straight = []
    for kf in (off, on):
        m, P = kf.initiate(np.array([500.0, 300.0, 0.4, 100.0]))
        for t in range(1, 60):
            m, P = kf.predict(m, P)
            m, P = kf.update(m, P, np.array([500.0 + 3.0 * t, 300.0, 0.4, 100.0]))
        straight.append((m, P))
    np.testing.assert_array_equal(straight[0][0], straight[1][0])
    np.testing.assert_array_equal(straight[0][1], straight[1][1])


def test_config_range_and_camera_motion_field():
    with pytest.raises(ValueError, match="velocity_noise_adapt must be in"):
        SocialTrackConfig(velocity_noise_adapt=0.5)
    with pytest.raises(ValueError, match="velocity_noise_adapt_with_cmc must be 0"):
        SocialTrackConfig(velocity_noise_adapt_with_cmc=0.5)
    with pytest.raises(ValueError, match="finite"):
        SocialTrackConfig(velocity_noise_adapt=float("nan"))
    from socialtrack_plugins.adapters._common import camera_aware, kf_mode

    cfg = SocialTrackConfig(velocity_noise_adapt=16.0, velocity_noise_adapt_with_cmc=1.0)
    assert camera_aware(cfg, host_cmc=True).velocity_noise_adapt == 1.0
    assert camera_aware(cfg, host_cmc=False).velocity_noise_adapt == 16.0
    assert kf_mode(SocialTrackConfig(vackf=False, gmcs=False, stmp=False, velocity_noise_adapt=4.0)) == "linear"
    assert kf_mode(SocialTrackConfig(vackf=False, gmcs=False, stmp=False)) == "host"


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("adaptive", [True, False])
def test_measurement_noise_scale_is_boxmots_measurement_noise_scale(measurement, adaptive):
    from types import SimpleNamespace

    rng = np.random.default_rng(2)
    scaled = VACKF(measurement, adaptive, config=SocialTrackConfig(measurement_noise_scale=0.25))
    via_host = VACKF(measurement, adaptive, noise_config=SimpleNamespace(measurement_noise_scale=0.25))
    plain = VACKF(measurement, adaptive)
    for _ in range(10):
        m, P = _track(plain, rng)
        z = m[:4] + rng.normal(0, 2, 4) * [1, 1, 0.01 if measurement == "xyah" else 1, 1]
        for a, b in zip(scaled.update(m, P, z), via_host.update(m, P, z)):
            np.testing.assert_array_equal(a, b)
        S1, S = plain.project(m, P)[1], scaled.project(m, P)[1]
        R = np.diag(S1 - P[:4, :4])
        np.testing.assert_allclose(np.diag(S - P[:4, :4]), 0.25 * R, rtol=1e-12)
        u1, u2 = plain.update_position(m[None], P[None], m[None, :2] + 3.0), scaled.update_position(
            m[None], P[None], m[None, :2] + 3.0)
        assert np.all(np.diag(u2[1][0])[:2] < np.diag(u1[1][0])[:2])  # the pseudo-measurement's R scales too
    with pytest.raises(ValueError, match="measurement_noise_scale must be in"):
        SocialTrackConfig(measurement_noise_scale=0.0)
    with pytest.raises(ValueError, match="measurement_noise_scale_with_cmc must be 0"):
        SocialTrackConfig(measurement_noise_scale_with_cmc=1000.0)
    from socialtrack_plugins.adapters._common import camera_aware, kf_mode

    cfg = SocialTrackConfig(measurement_noise_scale=0.5, measurement_noise_scale_with_cmc=0.25)
    assert camera_aware(cfg, host_cmc=True).measurement_noise_scale == 0.25
    assert camera_aware(cfg, host_cmc=False).measurement_noise_scale == 0.5
    assert kf_mode(SocialTrackConfig(vackf=False, gmcs=False, stmp=False, measurement_noise_scale=0.5)) == "linear"
