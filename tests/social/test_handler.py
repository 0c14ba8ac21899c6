"""LowQualityHandler: decisions on a scripted scene, the pseudo-update, lazy STMP loading, errors."""
from __future__ import annotations

import subprocess
import sys
import types
from dataclasses import dataclass

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.gmcs import group_motion_compensation
from socialtrack_plugins.social.handler import LowQualityHandler, box_geometry

from socialtrack_plugins.motion import VACKF


def make_kf(measurement="xyah", config=None, adaptive=False):
    return VACKF(measurement=measurement, adaptive=adaptive, config=config)


@dataclass
class Track:
    track_id: int
    mean: np.ndarray
    covariance: np.ndarray


class FakeSTMP:
    """Constant-velocity 'predictor' with the STMP interface; records every call."""

    history_length = 8

    def __init__(self):
        self.calls = []

    def predict(self, centres, sizes):
        centres, sizes = np.asarray(centres), np.asarray(sizes)
        assert centres.ndim == 3 and centres.shape[1:] == (8, 2) and sizes.shape == (centres.shape[0], 2)
        assert np.isfinite(centres).all()
        self.calls.append((centres.copy(), sizes.copy()))
        return centres[:, -1] + (centres[:, -1] - centres[:, -2])


def _track(kf, tid, x, y, h, vx, vy, aspect=0.5):
    z = np.array([x, y, aspect, h]) if kf.measurement == "xyah" else np.array([x, y, aspect * h, h])
    mean, cov = kf.initiate(z)
    mean[4:6] = vx, vy
    return Track(tid, mean, cov)


def _advance(tracks):
    """Constant-velocity step of the means (test scaffolding: the scene is scripted, not filtered)."""
    for t in tracks:
        t.mean = t.mean.copy()
        t.mean[0:2] += t.mean[4:6]


def _scene(kf, frames=10):
    """Five tracks recorded for `frames` frames (frames 1..frames):

    1 and 2 walk side by side to the right at 2 px/frame, 30 px apart (boxes 40 wide, 80 tall);
    3 walks up alone far away; 4 was born at frame frames-2 (3 frames of history); 5 walks left next to 2.
    """
    t = {
        1: _track(kf, 1, 100, 200, 80, 2, 0),
        2: _track(kf, 2, 130, 200, 80, 2, 0),
        3: _track(kf, 3, 900, 600, 80, 0, -2),
        4: _track(kf, 4, 500, 900, 80, 1, 1),
        5: _track(kf, 5, 140, 240, 80, -2, 0),
    }
    return t


def _run_history(handler, tracks, frames, born=None, lost_from=None):
    born = born or {}
    lost_from = lost_from or {}
    for f in range(1, frames + 1):
        live = [tr for tid, tr in tracks.items() if born.get(tid, 1) <= f]
        obs = [not (tid in lost_from and f >= lost_from[tid]) for tid, tr in tracks.items() if born.get(tid, 1) <= f]
        handler.record(live, f, obs)
        if f < frames:
            _advance(live)


def test_scripted_scene_decisions_gmcs_stmp_none():
    kf = make_kf("xyah")
    stmp = FakeSTMP()
    handler = LowQualityHandler(kf, SocialTrackConfig(), stmp=stmp)
    tr = _scene(kf)
    _run_history(handler, tr, 10, born={4: 8})
    _advance(tr.values())  # predict frame 11
    # frame 11: 2 matched (updated: it speeds up to 3 px/frame), 1, 3, 4, 5 unmatched
    tr[2].mean[0] += 1.0
    tr[2].mean[4] = 3.0
    before = {k: (v.mean.copy(), v.covariance.copy()) for k, v in tr.items()}
    res = handler.step([tr[1], tr[3], tr[4], tr[5]], [tr[2]], 11)

    # 1: neighbour 2 (D = 31/40, cos = 1 -> S = 1.29 > 0.5) -> GMCS. 5: moves opposite to 2 -> V = 3 -> excluded,
    # has 10 observed frames -> STMP. 3: no matched track near / alike -> STMP. 4: 3 frames of history -> nothing.
    np.testing.assert_array_equal(res.gmcs_ids, [1])
    np.testing.assert_array_equal(res.stmp_ids, [3, 5])
    np.testing.assert_array_equal(res.none_ids, [4])
    assert res.counts == {"gmcs": 1, "stmp": 2, "none": 1}
    assert len(stmp.calls) == 1 and stmp.calls[0][0].shape == (2, 8, 2)  # one batched call
    # STMP input = the 8 recorded centres of frames 3..10 of tracks 3 and 5; sizes = current [w, h]
    np.testing.assert_allclose(stmp.calls[0][0][0, :, 1], 600 - 2 * np.arange(2, 10))
    np.testing.assert_allclose(stmp.calls[0][1], [[40, 80], [40, 80]])

    # GMCS centre of track 1: T^c = prev (118, 200) + (2,0) - prev_vel_2 (2,0) + vel_2 (3,0) = (121, 200)
    np.testing.assert_allclose(res.gmcs_centres, [[121.0, 200.0]])
    # track 1 moved towards T^c (its prediction was (120, 200)); untouched tracks are bit-identical
    assert abs(tr[1].mean[0] - 121.0) < abs(before[1][0][0] - 121.0)
    assert tr[1].mean[0] > 120.0
    np.testing.assert_array_equal(tr[4].mean, before[4][0])
    np.testing.assert_array_equal(tr[4].covariance, before[4][1])
    np.testing.assert_array_equal(tr[2].mean, before[2][0])
    assert handler.stats["gmcs"] == 1 and handler.stats["stmp"] == 2 and handler.stats["none"] == 1


def test_default_keeps_the_predicted_covariance_and_moves_the_mean_by_the_kalman_gain():
    kf = make_kf("xyah")
    handler = LowQualityHandler(kf, SocialTrackConfig(stmp=False))
    tr = _scene(kf)
    _run_history(handler, tr, 10)
    _advance(tr.values())
    tr[2].mean[4] = 3.0
    m0, P0 = tr[1].mean.copy(), tr[1].covariance.copy()
    res = handler.step([tr[1]], [tr[2]], 11)
    ref_m, _ = kf.update_position(m0[None], P0[None], res.gmcs_centres, 2.0)
    np.testing.assert_allclose(tr[1].mean, ref_m[0], rtol=1e-12)
    np.testing.assert_array_equal(tr[1].covariance, P0)


def test_lost_tracks_roll_stmp_forward_and_max_missed_limits_them():
    kf = make_kf("xywh")
    stmp = FakeSTMP()
    handler = LowQualityHandler(kf, SocialTrackConfig(gmcs=False), stmp=stmp)
    tr = {3: _track(kf, 3, 900, 600, 80, 0, -2)}
    _run_history(handler, tr, 10)
    decisions = []
    for f in range(11, 16):  # lost from frame 11 on: predicted, STMP-updated, recorded as not observed
        _advance(tr.values())
        res = handler.step([tr[3]], [], f)
        decisions.append(res.n_stmp)
        handler.record([tr[3]], f, [False])
    assert decisions == [1, 1, 1, 1, 1]
    # the last window holds 3 observed and 5 pseudo-updated centres, still gap-free
    assert stmp.calls[-1][0].shape == (1, 8, 2)
    # xywh sizes come from mean[2:4]
    np.testing.assert_allclose(stmp.calls[-1][1], [[40, 80]])

    limited = LowQualityHandler(kf, SocialTrackConfig(gmcs=False, lowq_max_missed=2), stmp=FakeSTMP())
    tr = {3: _track(kf, 3, 900, 600, 80, 0, -2)}
    _run_history(limited, tr, 10)
    got = []
    for f in range(11, 15):
        _advance(tr.values())
        got.append(limited.step([tr[3]], [], f).n_stmp)
        limited.record([tr[3]], f, [False])
    assert got == [1, 1, 0, 0]  # missed = 1, 2 -> treated; 3, 4 -> nothing


def test_gmcs_off_sends_neighboured_tracks_to_stmp_and_both_off_does_nothing():
    kf = make_kf()
    tr = _scene(kf)
    h = LowQualityHandler(kf, SocialTrackConfig(gmcs=False), stmp=FakeSTMP())
    _run_history(h, tr, 10)
    _advance(tr.values())
    res = h.step([tr[1]], [tr[2]], 11)
    np.testing.assert_array_equal(res.stmp_ids, [1])

    tr = _scene(kf)
    h = LowQualityHandler(kf, SocialTrackConfig(gmcs=False, stmp=False))
    _run_history(h, tr, 10)
    _advance(tr.values())
    before = tr[1].mean.copy()
    res = h.step([tr[1], tr[3]], [tr[2]], 11)
    np.testing.assert_array_equal(res.none_ids, [1, 3])
    np.testing.assert_array_equal(tr[1].mean, before)


def test_gmcs_matches_the_pure_function_on_a_random_crowd():
    # the handler's GMCS centres equal group_motion_compensation() fed by hand, the low tracks' own motion from
    # the current prediction (prev_pos := T_p - T_v, prev_vel := T_v)
    rng = np.random.default_rng(3)
    kf = make_kf()
    handler = LowQualityHandler(kf, SocialTrackConfig(stmp=False, gmcs_similarity_threshold=0.3))
    tracks = [_track(kf, i, *rng.uniform(0, 400, 2), rng.uniform(40, 120), *rng.normal(0, 2, 2)) for i in range(30)]
    for f in range(1, 4):
        handler.record(tracks, f, np.ones(30, bool))
        prev = [t.mean.copy() for t in tracks]
        for t in tracks:
            t.mean = t.mean.copy()
            t.mean[4:6] += rng.normal(0, 0.3, 2)
            t.mean[0:2] += t.mean[4:6]
    low, high = tracks[:12], tracks[12:]
    lp, lsz, lv = box_geometry(np.stack([t.mean for t in low]), "xyah")
    hp, _, hv = box_geometry(np.stack([t.mean for t in high]), "xyah")
    _, _, hpv = box_geometry(np.stack(prev[12:]), "xyah")
    pp, pv = lp - lv, lv
    ref = group_motion_compensation(lp, lv, lsz[:, 0], pp, pv, hp, hv, hpv, threshold=0.3, min_speed=0.5,
                                    min_distance=0.01)
    res = handler.step(low, high, 4)
    np.testing.assert_array_equal(res.gmcs_ids, np.flatnonzero(ref.has_neighbour))
    np.testing.assert_allclose(res.gmcs_centres, ref.centres[ref.has_neighbour], rtol=1e-12)
    assert 0 < res.n_gmcs < 12  # the scene exercises both outcomes


def test_camera_motion_keeps_the_history_in_current_coordinates():
    # a host warps its tracks (camera pan of +15 px in x, small rotation); with apply_camera_motion the history
    # (the neighbours' previous velocities, the STMP window) follows the warp, so T^c is the warped one and no
    # pseudo-update pulls back
    kf = make_kf()
    stmp = FakeSTMP()
    h = LowQualityHandler(kf, SocialTrackConfig(), stmp=stmp)
    tr = _scene(kf)
    _run_history(h, tr, 10)
    _advance(tr.values())  # predict frame 11 (unwarped)
    th = 0.01
    warp = np.array([[np.cos(th), -np.sin(th), 15.0], [np.sin(th), np.cos(th), -3.0]])
    A, t = warp[:, :2], warp[:, 2]
    for tk in tr.values():  # what a BoT-SORT host does to its predicted states (centre and velocity)
        tk.mean = tk.mean.copy()
        tk.mean[0:2] = A @ tk.mean[0:2] + t
        tk.mean[4:6] = A @ tk.mean[4:6]
    h.apply_camera_motion(warp)
    res = h.step([tr[1], tr[3]], [tr[2]], 11)
    # the neighbour's velocity is unchanged apart from the warp, so T^c = the warped prediction A (120, 200) + t
    np.testing.assert_allclose(res.gmcs_centres[0], A @ [120.0, 200.0] + t, atol=1e-9)
    np.testing.assert_allclose(res.gmcs_centres[0], tr[1].mean[:2], atol=0.5)  # ~ its own warped prediction
    # STMP window of track 3 is warped too: last centre = A (900, 582) + t
    np.testing.assert_allclose(stmp.calls[0][0][0, -1], A @ [900.0, 582.0] + t, atol=1e-9)
    with pytest.raises(ValueError, match="warp"):
        h.apply_camera_motion(np.eye(2))


def test_missing_previous_frame_uses_the_documented_substitutes():
    # no history at all: T̄_p = T_p - T_v, T̄_v = T_v, T̄^H_v = T^H_v -> T^c = the track's own prediction T_p
    kf = make_kf()
    handler = LowQualityHandler(kf, SocialTrackConfig(stmp=False))
    a, b = _track(kf, 1, 100, 100, 80, 2, 0), _track(kf, 2, 120, 100, 80, 2.5, 0)
    res = handler.step([a], [b], 1)
    np.testing.assert_allclose(res.gmcs_centres, [[100.0, 100.0]])


def _fake_stmp_module(monkeypatch, loads):
    mod = types.ModuleType("socialtrack_plugins.social.stmp")

    class STMP:
        @classmethod
        def pretrained(cls, name="mot17"):
            loads.append(name)
            return FakeSTMP()

    mod.STMP = STMP
    monkeypatch.setitem(sys.modules, "socialtrack_plugins.social.stmp", mod)


def test_stmp_weights_load_once_when_the_handler_is_built(monkeypatch):
    """At patch time (the handler is built there), never mid-sequence (issue 11), and only once."""
    loads = []
    _fake_stmp_module(monkeypatch, loads)
    kf = make_kf()
    handler = LowQualityHandler(kf, SocialTrackConfig(stmp_weights="uavdt"))
    assert loads == ["uavdt"]
    tr = {3: _track(kf, 3, 900, 600, 80, 0, -2)}
    _run_history(handler, tr, 5)  # too short for STMP
    _advance(tr.values())
    assert handler.step([tr[3]], [], 6).n_none == 1
    assert loads == ["uavdt"]
    handler.record([tr[3]], 6, [True])
    for f in range(7, 9):
        _advance(tr.values())
        handler.record([tr[3]], f, [True])
    _advance(tr.values())
    assert handler.step([tr[3]], [], 9).n_stmp == 1
    assert loads == ["uavdt"]
    _advance(tr.values())
    handler.record([tr[3]], 9, [False])
    handler.step([tr[3]], [], 10)
    assert loads == ["uavdt"]  # loaded once


def test_stmp_disabled_never_imports_the_stmp_module():
    code = (
        "import sys, numpy as np\n"
        "from socialtrack_plugins.config import SocialTrackConfig\n"
        "from socialtrack_plugins.social.handler import LowQualityHandler\n"
        "class KF:\n"
        "    measurement = 'xyah'\n"
        "    def update_position(self, m, P, c, s=1.0): return m, P\n"
        "h = LowQualityHandler(KF(), SocialTrackConfig(stmp=False))\n"
        "class T: pass\n"
        "t = T(); t.track_id = 1; t.mean = np.r_[10., 10., .5, 80., 1., 0., 0., 0., 0.]; t.covariance = np.eye(9)\n"
        "for f in range(1, 20):\n"
        "    h.step([t], [], f); h.record([t], f, [f < 12])\n"
        "assert h.stats['none'] == 19, h.stats\n"
        "assert 'socialtrack_plugins.social.stmp' not in sys.modules\n"
        "assert 'torch' not in sys.modules\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_bad_inputs_raise_value_errors():
    kf = make_kf()
    h = LowQualityHandler(kf, SocialTrackConfig(stmp=False))
    a = _track(kf, 1, 0, 0, 80, 1, 0)
    with pytest.raises(ValueError, match="both low and high"):
        h.step([a], [a], 1)
    bad = Track(2, np.zeros(8), np.eye(8))
    with pytest.raises(ValueError, match="mean"):
        h.step([bad], [], 1)
    with pytest.raises(ValueError, match="frame_id"):
        h.step([a], [], 1.0)
    with pytest.raises(ValueError, match="observed"):
        h.record([a], 1, [True, False])
    with pytest.raises(ValueError, match="kf"):
        LowQualityHandler(object(), SocialTrackConfig())
    with pytest.raises(ValueError, match="stmp"):
        LowQualityHandler(kf, SocialTrackConfig(), stmp=object())
    with pytest.raises(ValueError, match="lowq_max_missed"):
        SocialTrackConfig(lowq_max_missed=-1)


def test_reset_clears_history_and_empty_low_is_a_no_op():
    kf = make_kf()
    h = LowQualityHandler(kf, SocialTrackConfig(), stmp=FakeSTMP())
    tr = _scene(kf)
    _run_history(h, tr, 10)
    assert len(h.history) == 5
    h.reset()
    assert len(h.history) == 0
    res = h.step([], list(tr.values()), 11)
    assert res.counts == {"gmcs": 0, "stmp": 0, "none": 0}


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_long_random_run_with_adaptive_vackf_stays_finite_and_pd(measurement):
    # 120 frames, 25 tracks with random occlusions, real predict / update / step / record loop
    rng = np.random.default_rng(21)
    kf = make_kf(measurement, adaptive=True)
    stmp = FakeSTMP()
    h = LowQualityHandler(kf, SocialTrackConfig(), stmp=stmp)
    n = 25
    truth = np.c_[rng.uniform(100, 900, (n, 2)), rng.uniform(60, 160, n)]
    vel = rng.normal(0, 2, (n, 2))
    tracks = [_track(kf, i, *truth[i], *vel[i]) for i in range(n)]
    lows = 0
    for f in range(1, 121):
        vel += rng.normal(0, 0.1, vel.shape)
        truth[:, :2] += vel
        M, P = kf.multi_predict(np.stack([t.mean for t in tracks]), np.stack([t.covariance for t in tracks]))
        for t, m, p in zip(tracks, M, P):
            t.mean, t.covariance = m, p
        obs = rng.random(n) > 0.3
        hi = [t for t, o in zip(tracks, obs) if o]
        lo = [t for t, o in zip(tracks, obs) if not o]
        if hi:
            zs = np.c_[truth[obs, :2] + rng.normal(0, 2, (obs.sum(), 2)),
                       np.full(obs.sum(), 0.5 if measurement == "xyah" else 0.0), truth[obs, 2]]
            if measurement == "xywh":
                zs[:, 2] = 0.5 * truth[obs, 2]
            M, P = kf.multi_update(np.stack([t.mean for t in hi]), np.stack([t.covariance for t in hi]), zs)
            for t, m, p in zip(hi, M, P):
                t.mean, t.covariance = m, p
        res = h.step(lo, hi, f)
        lows += len(lo)
        assert res.n_gmcs + res.n_stmp + res.n_none == len(lo)
        h.record(tracks, f, obs)
    assert h.stats["gmcs"] > 50 and h.stats["stmp"] > 50
    assert h.stats["gmcs"] + h.stats["stmp"] + h.stats["none"] == lows
    for t in tracks:
        assert np.isfinite(t.mean).all()
        np.testing.assert_allclose(t.covariance, t.covariance.T, atol=1e-9)
        assert np.linalg.eigvalsh(t.covariance).min() > 0
    # tracks followed their true centres (GMCS / STMP never threw them away)
    err = np.linalg.norm(np.stack([t.mean[:2] for t in tracks]) - truth[:, :2], axis=1) / truth[:, 2]
    assert np.median(err) < 0.1
