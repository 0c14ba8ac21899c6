"""roboflow ``trackers`` adapter: equivalence with the host, seams, isolation, copy / pickle, registry, errors.

Reference for "identical" is always the *unpatched* ``trackers`` tracker on the same detections: the bundled MOT17
val half (YOLOX-X ablation detections, BoT-SORT GMC warps; ``socialtrack_plugins.evaluation.datasets.load_mot17``),
fed as supervision ``Detections``.
"""
from __future__ import annotations

import copy
import pickle
from functools import lru_cache

import numpy as np
import pytest

pytest.importorskip("trackers")
sv = pytest.importorskip("supervision")

from trackers import BoTSORTTracker, ByteTrackTracker, CBIoUTracker, SORTTracker  # noqa: E402
from trackers.core.base import BaseTracker  # noqa: E402
from trackers.utils.state_representations import XCYCSRStateEstimator, XYXYStateEstimator  # noqa: E402

from socialtrack_plugins.adapters import trackers as ad  # noqa: E402
from socialtrack_plugins.data import MOT17_VAL_SEQUENCES, iter_frames  # noqa: E402
from socialtrack_plugins.data.protocols import PROTOCOLS  # noqa: E402
from socialtrack_plugins.evaluation.datasets import load_mot17  # noqa: E402
from socialtrack_plugins.evaluation.hosts import RowSpec, TrackerRunner  # noqa: E402
from socialtrack_plugins.motion import VACKF  # noqa: E402

HOSTS = {"bytetrack": ByteTrackTracker, "botsort": BoTSORTTracker}
IMG = np.zeros((1, 1, 3), dtype=np.uint8)  # placeholder frame: BoTSORTTracker runs its CMC only with a frame


@lru_cache(maxsize=None)
def _seq(name: str):
    (seq,) = load_mot17(None, [name])
    return seq


@lru_cache(maxsize=None)
def _frames(name: str, n: int | None = None) -> tuple:
    """Val-half frames of ``name`` (all, or the first ``n``) as supervision Detections (score > 0.1)."""
    seq = _seq(name)
    out = []
    for _, rows in iter_frames(seq.detections, n or seq.length):
        r = np.asarray(rows, dtype=np.float64).reshape(-1, 7)
        r = r[r[:, 6] > 0.1]
        xyxy = np.column_stack([r[:, 2], r[:, 3], r[:, 2] + r[:, 4], r[:, 3] + r[:, 5]]).astype(np.float32)
        out.append(sv.Detections(xyxy=xyxy, confidence=r[:, 6].astype(np.float32), class_id=np.zeros(len(r), int)))
    return tuple(out)


def _host(name: str, seq: str, **kw):
    """Unpatched host with the mapped official settings (BoT-SORT with the sequence's GMC warps)."""
    t = HOSTS[name](**dict(ad.official_host_kwargs(name, seq), **kw))
    if name == "botsort":
        ad.apply_protocol(t, camera_motion=_seq(seq).warps)
    return t


def _make(name: str, seq: str, **kw):
    gmc = {"gmc_file": _seq(seq).warps} if name == "botsort" else {}
    return ad.make_tracker(name, sequence=seq, **gmc, **{"config": "paper", **kw})


def _step(t, det):
    out = t.update(det, IMG if isinstance(t, BoTSORTTracker) else None)
    return np.column_stack([out.xyxy, out.confidence, out.tracker_id]).astype(np.float64)


def _run(t, frames) -> list[np.ndarray]:
    return [_step(t, f) for f in frames]


def _assert_same(a, b):
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        assert x.shape == y.shape, f"frame {k + 1}: {x.shape} vs {y.shape}"
        np.testing.assert_array_equal(x, y, err_msg=f"frame {k + 1}")


def _assert_valid(outs) -> int:
    rows = 0
    for k, o in enumerate(outs):
        assert np.isfinite(o).all(), f"frame {k + 1}: non-finite output"
        ids = o[o[:, 5] >= 0, 5]
        assert len(np.unique(ids)) == len(ids), f"frame {k + 1}: duplicate ids"
        rows += len(ids)
    return rows


def _differs(a, b) -> bool:
    return any(x.shape != y.shape or not np.array_equal(x, y) for x, y in zip(a, b))


class CVPredictor:
    """Test double for STMP: constant-velocity extrapolation of the last centres."""

    history_length = 8

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, centres, sizes):
        self.calls += 1
        c = np.asarray(centres, float)
        return c[:, -1] + (c[:, -1] - c[:, -2])


# ---------------------------------------------------------------------------------------------------------------
# equivalence with the host
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", HOSTS)
def test_all_modules_off_equals_unpatched_on_the_val_half(host):
    """Every val-half frame of every sequence, frame by frame: boxes, scores and ids identical."""
    rows = 0
    for seq in MOT17_VAL_SEQUENCES:
        frames = _frames(seq)
        ref = _run(_host(host, seq), frames)
        t = _make(host, seq, vackf=False, gmcs=False, stmp=False)
        assert t.socialtrack.mode == "host" and t.socialtrack.kf is None
        assert t.state_estimator_class is ad._DEFAULT_ESTIMATOR[HOSTS[host]]
        _assert_same(ref, _run(t, frames))
        rows += sum(int((o[:, 5] >= 0).sum()) for o in ref)
    assert rows > 20000  # the val half really is tracked


@pytest.mark.parametrize("host", HOSTS)
def test_linear_vackf_equals_unpatched(host):
    """VACKF with adaptive=False (9 states, batched predict, 9-state CMC) reproduces the host on every sequence."""
    for seq in MOT17_VAL_SEQUENCES:
        frames = _frames(seq, 150)
        ref = _run(_host(host, seq), frames)
        t = _make(host, seq, vackf=False, gmcs=False, stmp=False, adaptive=False)
        kf = t.socialtrack.kf
        assert isinstance(kf, VACKF) and not kf.adaptive and kf.measurement == "xywh"
        assert (kf.fixed_noise is not None) == (host == "bytetrack")
        out = _run(t, frames)
        assert all(isinstance(tr.state_estimator, ad.VACKFStateEstimator) and tr.state_estimator.mean.shape == (9,)
                   for tr in t.tracks)
        _assert_same(ref, out)


def test_botsort_camera_motion_reaches_patched_tracks():
    """The GMC warps move the 9-state tracks: without them the linear patched tracker differs, with them it is the
    host (previous test); the wrapped CMC hands the host None, so its own 8-state step never runs."""
    seq = "MOT17-13-FRCNN"  # moving camera
    frames = _frames(seq, 120)
    with_cmc = _run(_make("botsort", seq, vackf=False, gmcs=False, stmp=False, adaptive=False), frames)
    without = _run(ad.make_tracker("botsort", sequence=seq, vackf=False, gmcs=False, stmp=False, adaptive=False, config="paper"),
                   frames)
    assert _differs(with_cmc, without)
    t = _make("botsort", seq, adaptive=False, vackf=False, gmcs=False, stmp=False)
    assert isinstance(t.cmc, ad._CMCSeam) and isinstance(t.cmc.inner, ad.FileCMC)
    assert t.cmc.estimate(IMG) is None and t.cmc.inner.index == 1
    # installed after patch: wrapped as well, and the same output as installing it before
    late = ad.patch(BoTSORTTracker(**ad.official_host_kwargs("botsort", seq)), vackf=False, gmcs=False, stmp=False,
                    adaptive=False, config="paper")
    ad.apply_protocol(late, camera_motion=_seq(seq).warps)
    assert isinstance(late.cmc, ad._CMCSeam)
    _assert_same(with_cmc, _run(late, frames))


@pytest.mark.parametrize("host", HOSTS)
def test_modules_on_valid_on_all_val_sequences(host):
    total = {"gmcs": 0, "stmp": 0}
    for seq in MOT17_VAL_SEQUENCES:
        t = _make(host, seq)  # shipped STMP weights
        assert t.socialtrack.kf.adaptive and t.socialtrack.handler is not None
        outs = _run(t, _frames(seq, 60))
        assert _assert_valid(outs) > 0, seq
        stats = t.socialtrack.stats
        assert stats["frames"] == stats["steps"] == 60
        total["gmcs"] += stats["gmcs"]
        total["stmp"] += stats["stmp"]
        for tr in t.tracks:
            e = tr.state_estimator
            assert np.isfinite(e.mean).all() and np.all(np.linalg.eigvalsh(e.covariance) > 0)
    assert total["gmcs"] > 0 and total["stmp"] > 0, total


class _Spy:
    """Wraps a handler: checks what the adapter passes at the seam and to record(), and remembers the boxes of the
    low tracks after the pseudo-update (which the second association must then use)."""

    def __init__(self, handler, tracker):
        self.h, self.t = handler, tracker
        self.steps = self.records = 0
        self.after_step: list[np.ndarray] = []

    def __getattr__(self, name):
        return getattr(self.h, name)

    def step(self, low, high, frame_id):
        t = self.t
        assert frame_id == t.socialtrack.frames + 1
        by_est = {id(tr.state_estimator): tr for tr in t.tracks}
        low_t = [by_est[id(v.track)] for v in low]
        high_t = [by_est[id(v.track)] for v in high]
        assert all(tr.time_since_update == 0 for tr in high_t)  # matched: already updated this frame
        assert all(tr.time_since_update > 0 for tr in low_t)  # unmatched: not updated this frame
        assert not ({id(x) for x in low_t} & {id(x) for x in high_t})
        if isinstance(t, BoTSORTTracker):  # pool = confirmed + lost (time_since_update > 1 after predict)
            pool = [tr for tr in t.tracks if tr.time_since_update > 1 or tr.tracker_id != -1
                    or tr.number_of_successful_updates >= t.minimum_consecutive_frames]
        else:
            pool = list(t.tracks)
        assert {id(x) for x in low_t + high_t} == {id(x) for x in pool}
        res = self.h.step(low, high, frame_id)
        self.after_step.append(np.array([v.track.state_to_bbox() for v in low]).reshape(-1, 4))
        self.steps += 1
        return res

    def record(self, tracks, frame_id, observed):
        t = self.t
        assert frame_id == t.socialtrack.frames  # SocialTrackState.record counts the frame first
        assert [v.track for v in tracks] == [tr.state_estimator for tr in t.tracks]
        np.testing.assert_array_equal(observed, [tr.time_since_update == 0 for tr in t.tracks])
        self.records += 1
        return self.h.record(tracks, frame_id, observed)


class _IoURecorder:
    def __init__(self, inner):
        self.inner, self.calls = inner, []

    def compute(self, a, b):
        self.calls.append(np.array(a, dtype=np.float64).reshape(-1, 4))
        return self.inner.compute(a, b)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("host", HOSTS)
def test_seam_inputs_record_and_second_association_boxes(host):
    seq = "MOT17-04-FRCNN"
    t = _make(host, seq, stmp_model=CVPredictor())
    spy = _Spy(t.socialtrack.handler, t)
    t.socialtrack.handler = spy
    if host == "bytetrack":
        rec = _IoURecorder(t.iou.inner)
        t.iou.inner = rec
    else:
        rec = _IoURecorder(t.iou)
        t.iou = rec
    n = 30
    for k, f in enumerate(_frames(seq, n)):
        rec.calls.clear()
        before = len(spy.after_step)
        _step(t, f)
        assert len(spy.after_step) == before + 1
        if host == "bytetrack":
            # the second IoU call's rows are the low tracks' boxes *after* the pseudo-update
            assert len(rec.calls) == 2
            np.testing.assert_array_equal(rec.calls[1], spy.after_step[-1], err_msg=f"frame {k + 1}")
    assert spy.steps == n and spy.records == n
    moved = t.socialtrack.stats["gmcs"] + t.socialtrack.stats["stmp"]
    assert moved > 0


# ---------------------------------------------------------------------------------------------------------------
# isolation, unpatch, reset, copy / pickle
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", HOSTS)
def test_two_patched_and_one_unpatched_do_not_interfere(host):
    seq = "MOT17-02-FRCNN"
    frames = _frames(seq, 60)

    def fresh():
        return (_make(host, seq, stmp_model=CVPredictor()),
                _make(host, seq, config={"gmcs_noise_scale": 1.0}, stmp=False),
                _host(host, seq))

    alone = [_run(t, frames) for t in fresh()]
    trio = fresh()
    together = [[], [], []]
    for f in frames:  # interleaved, frame by frame
        for i, t in enumerate(trio):
            together[i].append(_step(t, f))
    for a, b in zip(alone, together):
        _assert_same(a, b)
    assert _differs(alone[0], alone[2])  # the patched tracker really differs from the host
    assert not ad.is_patched(trio[2]) and type(trio[2]) is HOSTS[host]


@pytest.mark.parametrize("host", HOSTS)
def test_unpatch_restores_host_behaviour(host):
    seq = "MOT17-10-FRCNN"
    frames = _frames(seq, 60)
    ref = _run(_host(host, seq), frames)
    t = _host(host, seq)
    iou, cmc, est = t.iou, getattr(t, "cmc", None), t.state_estimator_class
    ad.patch(t, stmp_model=CVPredictor(), config="paper")
    assert type(t) is not HOSTS[host] and t.state_estimator_class is not est
    _run(t, frames[:10])
    ad.unpatch(t)
    assert type(t) is HOSTS[host] and not hasattr(t, "socialtrack")
    assert t.iou is iou and getattr(t, "cmc", None) is cmc and t.state_estimator_class is est
    assert not t.tracks and not set(ad._OVERRIDES) & set(t.__dict__)
    _assert_same(ref, _run(t, frames))
    with pytest.raises(ValueError, match="not patched"):
        ad.unpatch(t)


@pytest.mark.parametrize("host", HOSTS)
def test_reset_keeps_patch(host):
    seq = "MOT17-11-FRCNN"
    frames = _frames(seq, 40)
    t = _make(host, seq, stmp_model=CVPredictor())
    kf = t.socialtrack.kf
    first = _run(t, frames)
    t.reset()
    assert t.socialtrack.kf is kf and t.state_estimator_class.kf is kf and not t.tracks
    second = _run(t, frames)
    _assert_same(first, second)  # same sequence after reset -> same output (history cleared)
    _assert_same(first, _run(_make(host, seq, stmp_model=CVPredictor()), frames))


@pytest.mark.parametrize("host", HOSTS)
def test_deepcopy_and_pickle_mid_sequence_continue_identically(host):
    seq = "MOT17-02-FRCNN"
    frames = _frames(seq, 200)
    t = _make(host, seq)  # every module on, shipped STMP weights
    _run(t, frames[:100])
    c = copy.deepcopy(t)
    p = pickle.loads(pickle.dumps(t))
    assert type(p) is type(t) and ad.is_patched(p) and p.socialtrack is not t.socialtrack
    cont = _run(t, frames[100:])
    _assert_same(cont, _run(c, frames[100:]))
    _assert_same(cont, _run(p, frames[100:]))
    assert p.socialtrack.stats["gmcs"] == t.socialtrack.stats["gmcs"] > 0


# ---------------------------------------------------------------------------------------------------------------
# registry, evaluation runner, errors
# ---------------------------------------------------------------------------------------------------------------
def test_registry_untouched_on_import_and_register_unregister():
    reg = BaseTracker._registry
    assert reg["bytetrack"].tracker_class is ByteTrackTracker and reg["botsort"].tracker_class is BoTSORTTracker
    assert ad.SocialByteTrackTracker.tracker_id is None and "socialbytetrack" not in reg
    bt, bs = ad.register(gmcs=False)
    try:
        assert reg["socialbytetrack"].tracker_class is bt and reg["socialbotsort"].tracker_class is bs
        assert reg["bytetrack"].tracker_class is ByteTrackTracker
        assert "lost_track_buffer" in reg["socialbytetrack"].parameters  # the host's keywords, for its CLI / tuner
        t = bt(lost_track_buffer=20)
        assert ad.is_patched(t) and t.socialtrack.config.gmcs is False and t.maximum_frames_without_update == 20
        _assert_valid(_run(t, _frames("MOT17-09-FRCNN", 20)))
    finally:
        ad.unregister()
    assert "socialbytetrack" not in reg and "socialbotsort" not in reg


@pytest.mark.parametrize("tracker", ["bytetrack", "botsort"])
def test_evaluation_runner_on_trackers_host(tracker):
    seq = _seq("MOT17-09-FRCNN")
    row = RowSpec("full", "x", vackf=True, gmcs=True, stmp=True, patched=True)
    runner = TrackerRunner("trackers", PROTOCOLS[tracker], seq, row)
    assert ad.is_patched(runner.tracker)
    for frame, rows in iter_frames(seq.detections, 40):
        tlwh, ids, scores = runner.step(frame, np.column_stack([rows[:, 2:4], rows[:, 2:4] + rows[:, 4:6],
                                                                rows[:, 6], np.zeros(len(rows))]))
        assert np.isfinite(tlwh).all() and (ids >= 1).all() and len(np.unique(ids)) == len(ids)
    assert runner.calls == 40


def test_errors():
    with pytest.raises(ad.UnsupportedHostError):
        ad.patch(SORTTracker(), config="paper")
    with pytest.raises(ad.UnsupportedHostError, match="CBIoU"):
        ad.patch(CBIoUTracker(), config="paper")
    with pytest.raises(TypeError):  # UnsupportedHostError is a TypeError
        ad.patch(object(), config="paper")
    with pytest.raises(ValueError, match="XYXYStateEstimator"):
        ad.patch(ByteTrackTracker(state_estimator_class=XCYCSRStateEstimator), config="paper")
    assert ad.patch(ByteTrackTracker(state_estimator_class=XCYCSRStateEstimator), vackf=False, gmcs=False,
                    stmp=False, config="paper").socialtrack.mode == "host"
    with pytest.raises(ValueError, match="XCYCWHStateEstimator"):
        ad.patch(BoTSORTTracker(state_estimator_class=XYXYStateEstimator, enable_cmc=False), config="paper")
    t = ByteTrackTracker()
    t.update(_frames("MOT17-09-FRCNN", 1)[0])
    with pytest.raises(ValueError, match="before its first update"):
        ad.patch(t, config="paper")
    t = ad.patch(ByteTrackTracker(), stmp_model=CVPredictor(), config="paper")
    with pytest.raises(ValueError, match="timestamp"):
        t.update(_frames("MOT17-09-FRCNN", 1)[0], timestamp=0.0)
    assert ad.patch(t, stmp_model=CVPredictor(), config="paper") is t  # same settings: no-op
    with pytest.raises(ValueError, match="already patched"):
        ad.patch(t, gmcs=False, config="paper")
    with pytest.raises(TypeError, match="unknown keyword"):
        ad.patch(ByteTrackTracker(), frame_rate=30, config="paper")
    with pytest.raises(ValueError, match="track_activation_threshold"):
        ad.patch(ByteTrackTracker(), new_track_thresh=0.7, config="paper")
    with pytest.raises(ValueError, match="boxmot"):
        ad.apply_protocol(ByteTrackTracker(), iou="official")
    # (ByteTrackTracker takes camera_motion since the seventh SocialTrack+ step: tests/adapters/
    # test_bytetrack_camera_motion.py)
    assert isinstance(ad.apply_protocol(ByteTrackTracker(), camera_motion=np.tile(np.eye(2, 3), (3, 1, 1))),
                      ad.SocialByteTrackTracker)
    with pytest.raises(ValueError, match="camera_motion must be"):
        ad.apply_protocol(BoTSORTTracker(enable_cmc=False), camera_motion=3)
    # VACKF alone takes timestamps (frame_step as dt)
    v = ad.patch(ByteTrackTracker(), gmcs=False, stmp=False, config="paper")
    for k, f in enumerate(_frames("MOT17-09-FRCNN", 5)):
        v.update(f, timestamp=k / 30.0)
    assert all(np.isfinite(tr.state_estimator.mean).all() for tr in v.tracks)


def test_official_host_kwargs():
    bt = ad.official_host_kwargs("bytetrack", "MOT17-05-FRCNN")
    assert bt == dict(lost_track_buffer=14, frame_rate=30.0, track_activation_threshold=0.7,
                      minimum_consecutive_frames=2, high_conf_det_threshold=0.6, minimum_iou_threshold=0.1)
    bs = ad.official_host_kwargs("botsort", "MOT17-13-FRCNN")
    assert bs["lost_track_buffer"] == 25 and bs["minimum_iou_threshold_first_assoc"] == 0.2
    assert bs["minimum_iou_threshold_second_assoc"] == 0.5 and bs["minimum_iou_threshold_unconfirmed_assoc"] == 0.3
    ByteTrackTracker(**bt)
    BoTSORTTracker(**bs)
    with pytest.raises(ValueError):
        ad.official_host_kwargs("sort")


def test_estimator_box_conversions_equal_the_hosts_converters_bit_for_bit():
    """VACKFStateEstimator converts boxes itself (no array dispatch); the results are the host converters'."""
    from trackers.utils.converters import xywh_to_xyxy, xyxy_to_xywh

    from socialtrack_plugins.adapters.trackers import VACKFStateEstimator
    from socialtrack_plugins.motion.vackf import VACKF

    rng = np.random.default_rng(4)
    kf = VACKF("xywh", own_states=True)
    for _ in range(50):
        x1, y1 = rng.uniform(-50, 1900, 2)
        box = np.array([x1, y1, x1 + rng.uniform(1, 300), y1 + rng.uniform(1, 500)], dtype=np.float32)
        est = VACKFStateEstimator(box, kf=kf, key=0)
        assert np.array_equal(est.bbox_to_measurement(box), xyxy_to_xywh(np.asarray(box, dtype=np.float64)))
        est.mean[:4] += rng.normal(0, 3, 4)
        assert np.array_equal(est.state_to_bbox(), xywh_to_xyxy(est.mean[:4]))
