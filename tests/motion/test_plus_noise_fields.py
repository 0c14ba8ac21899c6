"""The SocialTrack+ noise fields of VACKF: ``measurement_noise_scale`` against the same filter given boxmot's
``measurement_noise_scale`` (an independent path through ``noise_config``); the batched update against the one-track
one under the "plus" filter."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion.vackf import VACKF


def _track(kf: VACKF, rng: np.random.Generator):
    z = np.array([rng.uniform(100, 1800), rng.uniform(100, 900), rng.uniform(0.3, 0.6), rng.uniform(30, 300)])
    if kf.measurement == "xywh":
        z[2] *= z[3]
    m, P = kf.initiate(z)
    for _ in range(4):
        m, P = kf.predict(m, P)
        m, P = kf.update(m, P, m[:4] + np.array([1.0, -1.0, 0.0, 0.5]))
    return kf.predict(m, P)


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_multi_update_is_the_one_track_update(measurement):
    rng = np.random.default_rng(9)
    on = VACKF(measurement, True, config=SocialTrackConfig.preset("plus"))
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
    from socialtrack_plugins.adapters._common import kf_mode

    assert kf_mode(SocialTrackConfig(vackf=False, gmcs=False, stmp=False, measurement_noise_scale=0.5)) == "linear"
