"""SocialTrack+ ``mahalanobis_weight`` through the boxmot, ultralytics and official adapters (trackers refuses it).

A 60 x 80 px box stands still for 6 frames. In frame 7 two detections overlap it: one of its own size 6 px to the
right (IoU 0.82) and one at its centre but 50 px wide (IoU 0.83, a different aspect ratio). The unpatched host
gives the track the narrower box; with the Mahalanobis bonus the filter's innovation covariance (small for the
aspect ratio, larger for the centre) makes the shifted box of the same shape the more likely one, and it wins.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.cost import apply_bonus

HERE = Path(__file__).resolve().parent
from host_drivers import Driver, real_frames  # noqa: F401
W, H = 60.0, 80.0
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def _row(cx: float, w: float = W, cy: float = 300.0, score: float = 0.9) -> list[float]:
    return [cx - w / 2, cy - H / 2, cx + w / 2, cy + H / 2, score, 0.0]


def _frames() -> list[np.ndarray]:
    return [np.array([_row(100.0)]) for _ in range(6)] + [np.array([_row(106.0), _row(100.0, w=50.0)])]


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort", "ultralytics-bytetrack", "ultralytics-botsort",
                                  "official-bytetrack", "official-botsort"])
def test_the_likelier_detection_wins_with_the_mahalanobis_bonus(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    outs = {}
    for w in (0.0, 0.5):
        t = drv.build(OFF.replace(mahalanobis_weight=w))
        outs[w] = [drv.feed(t, f) for f in _frames()]
        if w:
            assert t.socialtrack.stats["mahalanobis"] >= 6
    # each run's own id for the track (the official hosts count ids process-wide)
    box = {w: o[6][o[6][:, 4] == o[5][0, 4]] for w, o in outs.items()}
    assert len(box[0.0]) == 1 and len(box[0.5]) == 1
    cx = {w: float(b[0, 0] + b[0, 2]) / 2 for w, b in box.items()}
    width = {w: float(b[0, 2] - b[0, 0]) for w, b in box.items()}
    assert cx[0.0] == pytest.approx(100.0, abs=0.5) and width[0.0] < 59.9  # updated with the narrower box
    assert cx[0.5] > 103.0 and width[0.5] == pytest.approx(W, abs=0.1)  # updated with the shifted box


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "ultralytics-bytetrack", "official-bytetrack"])
def test_the_cost_is_the_host_cost_minus_the_reference_bonus_inside_the_gate(host, official_modules, tmp_path):
    """Every first-association cost of 12 frames of three jittered walkers (the shipped plus preset with the bonus)
    against an independent reference: the VACKF's public ``project`` per track, the explicit inverse,
    ``max(0, 1 - d2 / chi2)``."""
    drv = Driver(host, official_modules, tmp_path)
    cfg = drv.build("plus").socialtrack.config.replace(mahalanobis_weight=0.25)  # "plus" as this host runs it
    t = drv.build(cfg)
    state = t.socialtrack
    calls = []
    real = state.mahalanobis_cost

    def spy(tracks, cost, det_boxes, thresh):
        snap = ([np.array(x.mean) for x in tracks], [np.array(x.covariance) for x in tracks],
                np.array(cost, float), np.array(det_boxes, float), thresh)
        out = real(tracks, cost, det_boxes, thresh)
        calls.append((*snap, np.array(out)))
        return out

    state.mahalanobis_cost = spy
    rng = np.random.default_rng(0)
    centres = np.array([[200.0, 300.0], [260.0, 310.0], [500.0, 200.0]])
    for f in range(12):
        rows = [_row(c[0] + 3.0 * f + rng.normal(0, 1.5), cy=c[1] + rng.normal(0, 1.5)) for c in centres]
        drv.feed(t, np.array(rows))
    assert len(calls) >= 10
    kf = state.kf
    for means, covs, cost, z, thresh, out in calls:
        ref = np.zeros(cost.shape)
        for i, (m, P) in enumerate(zip(means, covs)):
            hx, S = kf.project(m, P)
            Si = np.linalg.inv(S)
            for j, zj in enumerate(z):
                e = zj - hx
                ref[i, j] = 0.25 * max(0.0, 1.0 - float(e @ Si @ e) / cfg.mahalanobis_chi2)
        np.testing.assert_allclose(out, apply_bonus(cost, ref, thresh), rtol=1e-9, atol=1e-12)
        assert ((cost <= thresh) == (out <= thresh)).all()  # the gate is the host's


@pytest.mark.parametrize("host", ["trackers-bytetrack", "trackers-botsort"])
def test_hosts_that_do_not_wire_it_refuse_it(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    with pytest.raises(ValueError, match="mahalanobis_weight"):
        drv.build(OFF.replace(mahalanobis_weight=0.25))


@pytest.mark.parametrize("field, value, match", [
    ("mahalanobis_weight", 1.5, r"\[0, 1\]"), ("mahalanobis_weight", float("nan"), "mahalanobis_weight"),
    ("mahalanobis_chi2", 0.0, r"\(0, inf\)"),
])
def test_bad_settings_are_named(field, value, match):
    with pytest.raises(ValueError, match=match):
        SocialTrackConfig(**{field: value})
