"""Official ByteTrack / BoT-SORT adapter, tested against a stand-in of their module layouts.

The official repositories cannot be installed, so ``official_standin/`` (written for these tests; see its README)
provides ``yolox.tracker.byte_tracker`` and ``tracker.bot_sort`` with the official attribute layout and the
official ``update()`` call order. What this proves and what it does not is stated in that README and in the
adapter's report: it proves the adapter's seams work on code with that layout and call order (and that the
stand-in's Kalman filters are the official ones, checked against ultralytics' identical filters below); it does not
prove that an unmodified checkout of the official repositories runs (np.float, cython_bbox, fast_reid imports).
"""
from __future__ import annotations

import types
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from host_drivers import standin_modules
from socialtrack_plugins.adapters import official as ad
from socialtrack_plugins.data import (
    MOT17_VAL_SEQUENCES,
    iter_frames,
    read_detections,
    read_seqinfo,
    to_tracker_input,
)
from socialtrack_plugins.data.bundled import mot17_split
from socialtrack_plugins.motion import VACKF

HERE = Path(__file__).resolve().parent
REPO = Path(__file__).resolve().parents[2]
VAL = mot17_split("val-half")  # the bundled MOT17 val half (benchmarks/data, package data)


@pytest.fixture
def hosts():
    """Freshly imported stand-in modules (unpatched) for every test; removed again afterwards."""
    with standin_modules() as modules:
        yield modules


# ---------------------------------------------------------------------------------------------------------------
# data and driving helpers
# ---------------------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _seq(seq: str, n: int | None = None) -> tuple:
    """(per-frame (N,5) [x1,y1,x2,y2,score] arrays, (h, w), GMC file) for the first n val-half frames."""
    info = read_seqinfo(VAL.gt / seq)
    dets = read_detections(VAL.detections / f"{seq[:8]}.txt")
    n = info.length if n is None else min(n, info.length)
    frames = tuple(to_tracker_input(rows)[:, :5] for _, rows in iter_frames(dets, n))
    return frames, (info.height, info.width), str(VAL.gmc / f"GMC-{seq[:8]}.txt")


def _byte_args(**kw):
    return SimpleNamespace(**{"track_thresh": 0.6, "track_buffer": 30, "match_thresh": 0.9, "mot20": False, **kw})


def _bot_args(gmc_file: str, **kw):
    return SimpleNamespace(**{
        "track_high_thresh": 0.6, "track_low_thresh": 0.1, "new_track_thresh": 0.7, "track_buffer": 30,
        "match_thresh": 0.8, "mot20": False, "proximity_thresh": 0.5, "appearance_thresh": 0.25,
        "with_reid": False, "cmc_method": "file", "name": gmc_file, "ablation": True, **kw,
    })


def _make(hosts, flavour: str, seq: str):
    _, _, gmc_file = _seq(seq)
    if flavour == "bytetrack":
        return hosts.bt.BYTETracker(_byte_args())
    return hosts.bs.BoTSORT(_bot_args(gmc_file))


def _step(tracker, dets, shape) -> np.ndarray:
    if hasattr(tracker, "det_thresh"):  # ByteTrack: update(output_results, img_info, img_size)
        out = tracker.update(dets.copy(), shape, shape)
    else:  # BoT-SORT: update(output_results, img)
        out = tracker.update(dets.copy(), None)
    return np.array([[*t.tlwh, t.track_id, t.score] for t in out], dtype=np.float64).reshape(-1, 6)


def _run(tracker, seq: str, n: int | None = None) -> list[np.ndarray]:
    frames, shape, _ = _seq(seq, n)
    return [_step(tracker, d, shape) for d in frames]


def _relabel(frames: list[np.ndarray]) -> list[np.ndarray]:
    """Ids renumbered by first appearance (the official id counter is process-global)."""
    mapping: dict[int, int] = {}
    out = []
    for f in frames:
        g = f.copy()
        for row in g:
            row[4] = mapping.setdefault(int(row[4]), len(mapping) + 1)
        out.append(g)
    return out


def _equal(a: list[np.ndarray], b: list[np.ndarray], atol: float = 0.0) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(_relabel(a), _relabel(b))):
        assert x.shape == y.shape, f"frame {k + 1}: {len(x)} vs {len(y)} tracks"
        np.testing.assert_array_equal(x[:, 4:], y[:, 4:], err_msg=f"frame {k + 1}: ids/scores")
        np.testing.assert_allclose(x[:, :4], y[:, :4], rtol=0, atol=atol, err_msg=f"frame {k + 1}")


class _ConstantVelocity:
    """A deterministic STMP stand-in (last centre + last displacement) for tests that need no trained model."""

    history_length = 8

    def predict(self, centres, sizes):
        c = np.asarray(centres, dtype=np.float64)
        return c[:, -1] + (c[:, -1] - c[:, -2])


@lru_cache(maxsize=1)
def _stmp_model():
    """The shipped MOT17 STMP weights (a missing or broken file fails the test, as it should)."""
    from socialtrack_plugins.social.stmp import STMP

    return STMP.pretrained("mot17")


FLAVOURS = ["bytetrack", "botsort"]


# ---------------------------------------------------------------------------------------------------------------
# the stand-in's filters are the official ones
# ---------------------------------------------------------------------------------------------------------------
def test_standin_kalman_filters_match_ultralytics_filters(hosts):
    """ultralytics' KalmanFilterXYAH / XYWH use the official noise formulas (host-anatomy §3.1); agreeing with them
    pins the stand-in's filters to the official ones independently of this project's code."""
    kfmod = pytest.importorskip("ultralytics.trackers.utils.kalman_filter")
    rng = np.random.default_rng(0)
    for ours, ref, z0 in (
        (hosts.bt.STrack.shared_kalman, kfmod.KalmanFilterXYAH(), np.array([500.0, 300.0, 0.4, 180.0])),
        (hosts.bs.STrack.shared_kalman, kfmod.KalmanFilterXYWH(), np.array([500.0, 300.0, 70.0, 180.0])),
    ):
        m1, P1 = ours.initiate(z0)
        m2, P2 = ref.initiate(z0)
        for _ in range(5):
            m1, P1 = ours.predict(m1, P1)
            m2, P2 = ref.predict(m2, P2)
            z = m2[:4] + rng.normal(0, 2, 4) * np.array([1, 1, 0.01 if z0[2] < 1 else 1, 1])
            m1, P1 = ours.update(m1, P1, z)
            m2, P2 = ref.update(m2, P2, z)
        np.testing.assert_allclose(m1, m2, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(P1, P2, rtol=1e-10, atol=1e-9)
        M, C = ours.multi_predict(np.stack([m1, m1 + 1]), np.stack([P1, P1]))
        M2, C2 = ref.multi_predict(np.stack([m2, m2 + 1]), np.stack([P2, P2]))
        np.testing.assert_allclose(M, M2, rtol=1e-12)
        np.testing.assert_allclose(C, C2, rtol=1e-10, atol=1e-9)


# ---------------------------------------------------------------------------------------------------------------
# equivalence with the host
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flavour", FLAVOURS)
def test_modules_off_output_identical_to_host(hosts, flavour):
    seq = "MOT17-02-FRCNN"
    ref = _run(_make(hosts, flavour, seq), seq)
    tracker = ad.patch(_make(hosts, flavour, seq), vackf=False, gmcs=False, stmp=False, config="paper")
    assert tracker.socialtrack.mode == "host" and not isinstance(tracker.kalman_filter, VACKF)
    out = _run(tracker, seq)
    assert sum(len(f) for f in ref) > 1000
    _equal(ref, out)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_linear_vackf_reproduces_host_through_every_seam(hosts, flavour):
    """adaptive=False VACKF via the multi_predict dispatcher (+ multi_gmc dispatcher with BoT-SORT's real GMC
    warps for MOT17-02) and tracker.kalman_filter == the official linear filter and 8x8 multi_gmc."""
    seq = "MOT17-02-FRCNN"
    ref = _run(_make(hosts, flavour, seq), seq)
    tracker = ad.patch(_make(hosts, flavour, seq), gmcs=False, stmp=False, adaptive=False, config="paper")
    out = _run(tracker, seq)
    assert all(t.mean.shape == (9,) for t in tracker.tracked_stracks)
    _equal(ref, out, atol=1e-6)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_patch_module_is_behaviour_neutral_for_unpatched_trackers(hosts, flavour):
    seq = "MOT17-05-FRCNN"
    ref = _run(_make(hosts, flavour, seq), seq, 120)
    module = hosts.bt if flavour == "bytetrack" else hosts.bs
    ad.patch_module(module)
    assert isinstance(module.matching, ad._MatchingProxy)
    _equal(ref, _run(_make(hosts, flavour, seq), seq, 120))
    ad.unpatch_module(module)
    assert isinstance(module.matching, types.ModuleType)
    assert module.STrack.__dict__["multi_predict"].__func__.__module__ == module.__name__


# ---------------------------------------------------------------------------------------------------------------
# modules on
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flavour", FLAVOURS)
def test_modules_on_valid_on_all_val_half_sequences(hosts, flavour):
    totals = {"gmcs": 0, "stmp": 0}
    for seq in MOT17_VAL_SEQUENCES:
        tracker = ad.patch(_make(hosts, flavour, seq), stmp_model=_stmp_model(), config="paper")
        assert isinstance(tracker.kalman_filter, VACKF) and tracker.kalman_filter.adaptive
        out = _run(tracker, seq, 40)
        assert sum(len(f) for f in out) > 0, seq
        for k, f in enumerate(out):
            assert np.isfinite(f).all(), (seq, k)
            assert (f[:, 2] > 0).all() and (f[:, 3] > 0).all(), (seq, k)
            assert len(np.unique(f[:, 4])) == len(f), (seq, k)
        for key in totals:
            totals[key] += tracker.socialtrack.stats[key]
        assert tracker.socialtrack.stats["frames_recorded"] == 40
    assert totals["gmcs"] > 0 and totals["stmp"] > 0, totals


def test_seam_position_in_the_official_call_order(hosts, monkeypatch):
    """handler.step runs between the 1st and 2nd association, with 'high' tracks already updated in this frame and
    'low' tracks not."""
    seq = "MOT17-04-FRCNN"
    tracker = ad.patch(_make(hosts, "bytetrack", seq), stmp_model=_stmp_model(), config="paper")
    events: list = []
    real = hosts.bt.matching._real
    real_iou = real.iou_distance
    monkeypatch.setattr(real, "iou_distance", lambda a, b: events.append(("iou", tracker.frame_id)) or real_iou(a, b))
    real_step = tracker.socialtrack.handler.step

    def spy(low, high, frame_id):
        assert all(v.track.frame_id == frame_id for v in high)
        assert all(v.track.frame_id < frame_id for v in low)
        events.append(("step", frame_id))
        return real_step(low, high, frame_id)

    tracker.socialtrack.handler.step = spy
    _run(tracker, seq, 30)
    steps = 0
    for frame in range(1, 31):
        kinds = [k for k, f in events if f == frame]
        if "step" in kinds:
            steps += 1
            assert kinds.index("step") == 1, (frame, kinds)
            assert kinds.count("iou") == 4  # pool, second/r_tracked, unconfirmed, duplicates
    assert steps > 10


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_two_patched_and_one_unpatched_do_not_interfere(hosts, flavour):
    seq = "MOT17-09-FRCNN"
    frames, shape, _ = _seq(seq, 80)
    module = hosts.bt if flavour == "bytetrack" else hosts.bs
    shared_kf = module.STrack.shared_kalman

    def make():
        a = ad.patch(_make(hosts, flavour, seq), stmp_model=_stmp_model(), config="paper")
        b = ad.patch(_make(hosts, flavour, seq), config={"gmcs": False, "accel_threshold": 0.3},
                     stmp_model=_stmp_model())
        return [a, b, _make(hosts, flavour, seq)]

    alone = [[_step(t, d, shape) for d in frames] for t in make()]
    trackers = make()
    together: list[list] = [[], [], []]
    for d in frames:
        for j, t in enumerate(trackers):
            together[j].append(_step(t, d, shape))
    for j in range(3):
        _equal(alone[j], together[j])
    patched_boxes = np.concatenate(alone[0])[:, :4]
    host_boxes = np.concatenate(alone[2])[:, :4]
    assert patched_boxes.shape != host_boxes.shape or not np.array_equal(patched_boxes, host_boxes)
    assert module.STrack.shared_kalman is shared_kf and not isinstance(shared_kf, VACKF)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_unpatch_restores_host_behaviour(hosts, flavour):
    seq = "MOT17-10-FRCNN"
    ref = _run(_make(hosts, flavour, seq), seq, 60)
    tracker = ad.patch(_make(hosts, flavour, seq), stmp_model=_stmp_model(), config="paper")
    _run(tracker, seq, 30)
    module = hosts.bt if flavour == "bytetrack" else hosts.bs
    with pytest.raises(ValueError, match="still alive"):
        ad.unpatch_module(module)
    ad.unpatch(tracker)
    assert "update" not in tracker.__dict__ and not hasattr(tracker, "socialtrack")
    assert not isinstance(tracker.kalman_filter, VACKF) and tracker.frame_id == 0
    if flavour == "botsort":
        tracker.gmc = _make(hosts, flavour, seq).gmc  # the GMC file reader has advanced 30 lines
    _equal(ref, _run(tracker, seq, 60))
    ad.unpatch_module(module)  # now allowed
    assert isinstance(module.matching, types.ModuleType)


# ---------------------------------------------------------------------------------------------------------------
# errors and configuration
# ---------------------------------------------------------------------------------------------------------------
def test_errors(hosts):
    with pytest.raises(ad.UnsupportedHostError, match="is not an official"):
        ad.patch(object(), config="paper")
    ul = pytest.importorskip("ultralytics.trackers.byte_tracker")
    with pytest.raises(ValueError, match="adapters.ultralytics"):
        ad.patch(ul.BYTETracker.__new__(ul.BYTETracker), config="paper")
    with pytest.raises(TypeError, match="neither BYTETracker"):
        ad.patch_module(types.ModuleType("not_a_tracker"))
    fake = types.ModuleType("fake_tracker_module")
    fake.BYTETracker = type("BYTETracker", (), {})
    with pytest.raises(ValueError, match="lacks STrack"):
        ad.patch_module(fake)
    tracker = ad.patch(hosts.bt.BYTETracker(_byte_args()), gmcs=False, stmp=False, config="paper")
    assert ad.patch(tracker, gmcs=False, stmp=False, config="paper") is tracker
    with pytest.raises(ValueError, match="different settings"):
        ad.patch(tracker, gmcs=False, stmp=False, config={"accel_threshold": 0.2})
    started = hosts.bt.BYTETracker(_byte_args())
    started.update(np.array([[10.0, 10.0, 50.0, 90.0, 0.9]]), (100, 100), (100, 100))
    with pytest.raises(ValueError, match="already run 1 frame"):
        ad.patch(started, config="paper")
    with pytest.raises(ValueError, match="not patched"):
        ad.unpatch(hosts.bt.BYTETracker(_byte_args()))


def test_unexpected_update_flow_is_refused(hosts):
    bt = hosts.bt

    class OneStage(bt.BYTETracker):
        def update(self, output_results, img_info, img_size):  # a layout whose update skips the 2nd association
            self.frame_id += 1
            bt.matching.iou_distance([], [])
            bt.matching.linear_assignment(np.zeros((0, 0)), thresh=0.8)
            return []

    tracker = ad.patch(OneStage(_byte_args()), stmp_model=_ConstantVelocity(), config="paper")
    with pytest.raises(RuntimeError, match="unexpected sequence of matching calls"):
        tracker.update(np.zeros((0, 5)), (10, 10), (10, 10))


def test_config_from_yaml_and_top_level_dispatch(hosts, tmp_path):
    path = tmp_path / "st.yaml"
    path.write_text("socialtrack:\n  stmp: false\n  gmcs_similarity_threshold: 0.7\n  lowq_max_missed: 5\n")
    t = ad.patch(hosts.bs.BoTSORT(_bot_args("unused", cmc_method="none")), config=path)
    cfg = t.socialtrack.config
    assert (cfg.stmp, cfg.gmcs, cfg.gmcs_similarity_threshold, cfg.lowq_max_missed) == (False, True, 0.7, 5)
    assert t.kalman_filter.measurement == "xywh" and t.socialtrack.handler is not None
    import socialtrack_plugins

    t2 = socialtrack_plugins.patch(hosts.bt.BYTETracker(_byte_args()), vackf=False, gmcs=False, stmp=False, config="paper")
    assert t2.socialtrack.host == "official.BYTETracker" and t2.kalman_filter.__class__.__name__ == "KalmanFilter"


def test_handler_history_follows_the_camera_warp_once_per_frame(hosts):
    seq = "MOT17-02-FRCNN"
    tracker = ad.patch(_make(hosts, "botsort", seq), stmp_model=_stmp_model(), config="paper")
    seen = []
    tracker.socialtrack.handler.apply_camera_motion = lambda w: seen.append(np.array(w))
    _run(tracker, seq, 20)
    warps = np.loadtxt(_seq(seq)[2], ndmin=2)[:20, 1:7].reshape(-1, 2, 3)
    expected = [w for w in warps[1:] if not np.array_equal(w, np.eye(2, 3))]  # frame 1 has no tracks yet
    assert len(seen) == len(expected) > 10
    for a, b in zip(seen, expected):
        np.testing.assert_array_equal(a, b)


def test_install_gmc_gives_botsort_file_warps_and_refuses_other_objects(hosts):
    from socialtrack_plugins.data.gmc import FileCMC

    seq = "MOT17-05-FRCNN"
    _, _, gmc_file = _seq(seq, 20)
    warps = np.loadtxt(gmc_file, usecols=range(1, 7))[:20].reshape(-1, 2, 3)
    own = hosts.bs.BoTSORT(_bot_args(gmc_file))  # the host reading its GMC file itself
    given = hosts.bs.BoTSORT(_bot_args(gmc_file, cmc_method="none"))
    cmc = FileCMC(warps)
    assert ad.install_gmc(given, cmc) is cmc and given.gmc is cmc
    _equal(_relabel(_run(given, seq, 20)), _relabel(_run(own, seq, 20)))  # ids: the stand-in's global counter
    with pytest.raises(ad.UnsupportedHostError, match="official BoTSORT"):
        ad.install_gmc(object(), cmc)
    with pytest.raises(TypeError, match="apply"):
        ad.install_gmc(hosts.bs.BoTSORT(_bot_args(gmc_file)), object())
