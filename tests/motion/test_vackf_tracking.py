"""Synthetic targets with known truth: VACKF against the constant-velocity (host) filter.

Truth: a box of height h = 100 px; detections = true centre + N(0, (0.25 * h / 20)^2) per axis (a quarter of
the host's measurement std). Error = one-step prediction error of the centre (prior mean vs truth), RMS over
frames 11..159, averaged over 16 noise seeds. The margins asserted are the measured ones rounded down
(measured with the defaults: accelerating + turning 0.85 (xyah) / 0.82 (xywh) of the CV error;
constant velocity 1.045 / 1.049).

What the acceleration state learns is pinned too: with the paper's rule (Eq. 4's cubature) only ~6 % of the true
acceleration survives Eq. 3's dead zone, so most of the gain comes from the extra along-heading velocity
uncertainty the acceleration adds.
"""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion import VACKF

H = 100.0
SEEDS = range(16)


def _truth(kind: str, T: int = 160) -> np.ndarray:
    pos = np.zeros((T, 2))
    s, th, p = (5.0 if kind == "cv" else 1.0), 0.3, np.array([100.0, 100.0])
    for t in range(T):
        pos[t] = p
        if kind == "accel":  # speed up 1 -> 10 px/frame, cruise while turning 2 deg/frame, slow down turning
            a = 0.3 if 20 <= t < 50 else (-0.3 if 80 <= t < 110 else 0.0)
            om = np.deg2rad(2.0) if 50 <= t < 110 else 0.0
        else:
            a, om = 0.0, 0.0
        u = np.array([np.cos(th), np.sin(th)])
        p = p + s * u + 0.5 * a * u
        s, th = s + a, th + om
    return pos


def _run(kf: VACKF, pos: np.ndarray, seed: int):
    rng = np.random.default_rng(seed)
    T = len(pos)
    size = 0.5 if kf.measurement == "xyah" else 0.5 * H
    zs = np.c_[pos + rng.normal(size=(T, 2)) * 0.25 * H / 20, np.full(T, size), np.full(T, H)]
    m, P = kf.initiate(zs[0])
    err, acc = [], []
    for t in range(1, T):
        m, P = kf.predict(m, P)
        err.append(np.linalg.norm(m[:2] - pos[t]))
        m, P = kf.update(m, P, zs[t])
        acc.append(m[8])
    err = np.asarray(err)
    return float(np.sqrt(np.mean(err[10:] ** 2))), np.asarray(acc)


def _ratio(face: str, kind: str, **cfg):
    pos = _truth(kind)
    cv = np.mean([_run(VACKF(face, adaptive=False), pos, s)[0] for s in SEEDS])
    runs = [_run(VACKF(face, config=SocialTrackConfig(**cfg)), pos, s) for s in SEEDS]
    va = np.mean([r[0] for r in runs])
    return va / cv, np.mean([r[1] for r in runs], axis=0)


@pytest.mark.parametrize("face,margin", [("xyah", 0.88), ("xywh", 0.86)])
def test_accelerating_turning_target_beats_constant_velocity(face, margin):
    ratio, acc = _ratio(face, "accel")
    assert ratio < margin, f"VACKF / CV one-step error = {ratio:.3f}"
    # the acceleration state has the right sign in the speed-up and slow-down phases
    assert acc[29:48].mean() > 0 and acc[89:108].mean() < 0


@pytest.mark.parametrize("face", ["xyah", "xywh"])
def test_constant_velocity_target_at_most_5_percent_worse(face):
    ratio, acc = _ratio(face, "cv")
    assert ratio <= 1.05, f"VACKF / CV one-step error = {ratio:.3f}"
    assert np.abs(acc[20:]).max() < 0.1  # stays in Eq. 3's constant-velocity mode


def test_dead_zone_limits_how_much_acceleration_is_learned():
    """With the host's loose noise a single update moves acc by << 0.1, so Eq. 3's dead zone resets most of it
    each step: the learned acceleration is ~6 % of the true 0.3 px/frame^2. Without the dead zone (tau = 0)
    the filter learns ~3x more of it and predicts better. This pins the behaviour reported in the docs."""
    r_paper, acc_paper = _ratio("xyah", "accel")
    r_free, acc_free = _ratio("xyah", "accel", accel_threshold=0.0)
    assert 0 < acc_paper[29:48].mean() < 0.05
    assert acc_free[29:48].mean() > 2 * acc_paper[29:48].mean()
    assert r_free < r_paper
