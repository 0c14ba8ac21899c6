"""adaptive=False VACKF == roboflow ``trackers``' own tracklet filters, to 1e-8 relative, and its camera motion.

References (the host's own code, run here): ``ByteTrackTracklet`` with its default ``XYXYStateEstimator`` (corners,
noise from ``_configure_noise``) and ``BoTSORTTracklet`` with ``XCYCWHStateEstimator`` (scale-aware noise), driven
through the same random predict / update sequences; ``CMC.apply_batch`` for the camera motion. The ByteTrack filter
is compared after the linear change of coordinates corners -> centre-size (``T``; covariance ``T P T^T``).
"""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("trackers")

from trackers.core.botsort.tracklet import BoTSORTTracklet  # noqa: E402
from trackers.core.bytetrack.tracklet import ByteTrackTracklet  # noqa: E402
from trackers.utils.cmc import CMC  # noqa: E402

from socialtrack_plugins.adapters.trackers import TRACKERS_BYTETRACK_NOISE, _EstimatorFactory  # noqa: E402
from socialtrack_plugins.motion import VACKF  # noqa: E402
from socialtrack_plugins.motion.cmc import camera_motion  # noqa: E402

RTOL = 1e-8
T4 = np.array([[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5], [-1, 0, 1, 0], [0, -1, 0, 1]], dtype=float)
T8 = np.kron(np.eye(2), T4)


def _close(ours, ref, what):
    ref = np.asarray(ref, dtype=float)
    atol = RTOL * max(np.abs(ref).max(), 1e-300)
    np.testing.assert_allclose(np.asarray(ours, dtype=float), ref, rtol=RTOL, atol=atol, err_msg=what)


def _xyxy(rng):
    x, y = rng.uniform(50, 1800), rng.uniform(50, 1000)
    return np.array([x, y, x + rng.uniform(10, 150), y + rng.uniform(20, 300)])


def _to_xywh(box):
    return T4 @ box


def _sequence(rng, n=40):
    """Random schedule: each step predicts, then updates with a jittered box with probability 0.7."""
    box = start = _xyxy(rng)
    steps = []
    for _ in range(n):
        box = box + rng.normal(0, 3, 4) + np.array([2.0, 1.0, 2.0, 1.0])
        box[2:] = np.maximum(box[2:], box[:2] + 5)
        steps.append(box.copy() if rng.random() < 0.7 else None)
    return start, steps


def _host_state(tracklet, corners: bool):
    kf = tracklet.state_estimator.kf
    x, P = kf.state.reshape(-1), kf.state_covariance
    return (T8 @ x, T8 @ P @ T8.T) if corners else (x, P)


@pytest.mark.parametrize("closed_form", [True, False], ids=["closed", "points"])
@pytest.mark.parametrize("host", ["bytetrack", "botsort"])
@pytest.mark.parametrize("seed", range(4))
def test_linear_vackf_matches_host_tracklet_filter(host, seed, closed_form):
    rng = np.random.default_rng(seed)
    first, steps = _sequence(rng)
    corners = host == "bytetrack"
    tracklet = ByteTrackTracklet(first) if corners else BoTSORTTracklet(first)
    kf = VACKF("xywh", adaptive=False, fixed_noise=TRACKERS_BYTETRACK_NOISE if corners else None)
    kf._closed_form = closed_form
    mean, cov = kf.initiate(_to_xywh(first))
    m, P = _host_state(tracklet, corners)
    _close(mean[:8], m, "initiate mean")
    _close(cov[:8, :8], P, "initiate covariance")
    for k, box in enumerate(steps):
        tracklet.predict()
        mean, cov = kf.predict(mean, cov)
        m, P = _host_state(tracklet, corners)
        _close(mean[:8], m, f"step {k}: predicted mean")
        _close(cov[:8, :8], P, f"step {k}: predicted covariance")
        if box is not None:
            tracklet.update(box)
            mean, cov = kf.update(mean, cov, _to_xywh(box))
            m, P = _host_state(tracklet, corners)
            _close(mean[:8], m, f"step {k}: updated mean")
            _close(cov[:8, :8], P, f"step {k}: updated covariance")
        # linear mode: the acceleration stays decoupled (exactly in closed form, to rounding through the points)
        assert np.abs(cov[8, :8]).max() <= 1e-12 * np.abs(cov).max()


@pytest.mark.parametrize("host", ["bytetrack", "botsort"])
def test_vackf_estimator_inside_host_tracklet_matches_host(host):
    """The adapter's estimator in the host's own tracklet class (its noise calls, counters) gives the host's boxes."""
    rng = np.random.default_rng(7)
    first, steps = _sequence(rng, 60)
    corners = host == "bytetrack"
    cls = ByteTrackTracklet if corners else BoTSORTTracklet
    kf = VACKF("xywh", adaptive=False, fixed_noise=TRACKERS_BYTETRACK_NOISE if corners else None)
    ref, ours = cls(first), cls(first, state_estimator_class=_EstimatorFactory(kf))
    for k, box in enumerate(steps):
        _close(ours.predict(), ref.predict(), f"step {k}: predicted box")
        if box is not None:
            ref.update(box)
            ours.update(box)
        _close(ours.get_state_bbox(), ref.get_state_bbox(), f"step {k}: box")
        assert ours.time_since_update == ref.time_since_update


def test_fixed_noise_acceleration_and_position_update():
    """fixed_noise replaces the 8 host variances only; the acceleration keeps VACKF's (sigma_a r)^2, and the
    GMCS / STMP centre pseudo-update is the linear update with H = [I2 0] and the fixed R of x, y."""
    kf = VACKF("xywh", adaptive=True, fixed_noise=TRACKERS_BYTETRACK_NOISE)
    ref = VACKF("xywh", adaptive=True)
    z = np.array([500.0, 300.0, 40.0, 120.0])
    m, P = kf.initiate(z)
    _, Pr = ref.initiate(z)
    np.testing.assert_allclose(np.diag(P)[:8], TRACKERS_BYTETRACK_NOISE[0], rtol=1e-15)
    assert P[8, 8] == pytest.approx(Pr[8, 8], rel=1e-15)
    m[4:6] = [3.0, -1.0]
    c = np.array([[505.0, 297.0]])
    nm, nP = kf.update_position(m[None], P[None], c, 2.0)
    H = np.zeros((2, 9))
    H[0, 0] = H[1, 1] = 1
    S = H @ P @ H.T + np.diag(TRACKERS_BYTETRACK_NOISE[2][:2]) * 4.0
    K = P @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(nm[0], m + K @ (c[0] - m[:2]), rtol=1e-12)
    np.testing.assert_allclose(nP[0], P - K @ S @ K.T, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="fixed_noise"):
        VACKF("xywh", fixed_noise=(np.ones(8), np.ones(8), -np.ones(4)))


def test_camera_motion_keep_sizes_matches_host_apply_batch():
    """``sizes="keep"`` is ``CMC.apply_batch`` for XCYCWH tracklets (8 states); on 9 states the first 8 entries are
    the same and the acceleration is scaled by |R u|."""
    rng = np.random.default_rng(3)
    tracks = [BoTSORTTracklet(_xyxy(rng)) for _ in range(6)]
    for t in tracks:
        t.predict()
        t.update(t.get_state_bbox() + rng.normal(0, 4, 4))
        t.predict()
    means = np.stack([t.state_estimator.kf.state.reshape(-1) for t in tracks])
    covs = np.stack([t.state_estimator.kf.state_covariance for t in tracks])
    warp = np.array([[1.01, 0.02, 5.0], [-0.015, 0.99, -3.0]])
    CMC.apply_batch(warp.astype(np.float32), tracks)
    ref_m = np.stack([t.state_estimator.kf.state.reshape(-1) for t in tracks])
    ref_c = np.stack([t.state_estimator.kf.state_covariance for t in tracks])
    w32 = warp.astype(np.float32).astype(np.float64)
    m8, c8 = camera_motion(means, covs, w32, sizes="keep")
    _close(m8, ref_m, "8-state means")
    _close(c8, ref_c, "8-state covariances")
    m9 = np.column_stack([means, rng.normal(0, 0.2, len(means))])
    c9 = np.zeros((len(means), 9, 9))
    c9[:, :8, :8] = covs
    c9[:, 8, 8] = 0.01
    n9, nc9 = camera_motion(m9, c9, w32, sizes="keep")
    _close(n9[:, :8], ref_m, "9-state means")
    _close(nc9[:, :8, :8], ref_c, "9-state covariances")
    u = means[:, 4:6] / np.linalg.norm(means[:, 4:6], axis=1, keepdims=True)
    np.testing.assert_allclose(n9[:, 8], m9[:, 8] * np.linalg.norm(u @ w32[:, :2].T, axis=1), rtol=1e-12)
