"""Camera motion for boxmot ByteTrack (the ``camera_motion`` host option; docs/plus.md, "The seventh step").

References: the unpatched ByteTrack (which has no camera-motion step), the warp formula
``motion.cmc.camera_motion(..., sizes="keep")`` applied by hand to the states of a tracker fed the same frames
without camera motion, and the real MOT17-05 val-half detections with BoT-SORT's GMC warps (bundled).
"""
from __future__ import annotations

import contextlib
import copy
import pickle

import numpy as np
import pytest

pytest.importorskip("boxmot")
from boxmot import ByteTrack  # noqa: E402
from boxmot.trackers.box.bytetrack.tracker import ByteTrack as HostByteTrack  # noqa: E402

from socialtrack_plugins.adapters import boxmot as ad  # noqa: E402
from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402
from socialtrack_plugins.data.gmc import FileCMC  # noqa: E402
from socialtrack_plugins.motion.cmc import camera_motion  # noqa: E402

W, H = 40.0, 80.0
CENTRES = np.array([[100.0 + 150.0 * i, 300.0 + 40.0 * (i % 2)] for i in range(8)])
PAN = 34.0  # px: IoU of a box with itself moved by 34 px is 0.08, below ByteTrack's first gate
STATIC = 6


def _rows(centres: np.ndarray) -> np.ndarray:
    c = np.asarray(centres, dtype=np.float64)
    return np.column_stack([c[:, 0] - W / 2, c[:, 1] - H / 2, c[:, 0] + W / 2, c[:, 1] + H / 2,
                            np.full(len(c), 0.9), np.zeros(len(c))]).astype(np.float32)


def _pan_scene() -> tuple[list[np.ndarray], np.ndarray]:
    """8 static boxes for ``STATIC`` frames, then the camera pans: every box is seen ``PAN`` px further left in the
    next two frames. Returns the frames and the camera warps (line k: frame k-1 -> frame k; line 0 the identity)."""
    frames = [_rows(CENTRES)] * STATIC + [_rows(CENTRES - [PAN, 0.0]), _rows(CENTRES - [2 * PAN, 0.0])]
    warps = np.tile(np.eye(2, 3), (len(frames), 1, 1))
    warps[STATIC:, 0, 2] = -PAN
    return frames, warps


def _bytetrack() -> ByteTrack:
    return ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1)


def _ids(out: np.ndarray) -> set[int]:
    return {int(i) for i in out[:, 4]}


@pytest.mark.parametrize("how", ["unpatched", "paper", "plus"])
def test_a_camera_pan_keeps_every_id_with_camera_motion_and_loses_them_without(how):
    frames, warps = _pan_scene()

    def build(camera: bool):
        t = _bytetrack()
        kw = {"camera_motion": warps} if camera else {}
        if how == "unpatched":
            return ad.apply_protocol(t, **kw) if camera else t
        return ad.patch(t, config=how, **kw)

    for camera in (False, True):
        t = build(camera)
        outs = [t.update(f) for f in frames]
        before, after = _ids(outs[STATIC - 1]), _ids(outs[-1])
        assert len(before) == 8
        if camera:
            assert after == before, "the warp moves the predictions onto the panned detections"
        else:
            assert not after & before, "without camera motion the pan is too far for the first association"


def test_unpatched_bytetrack_with_camera_motion_becomes_the_generated_class_without_a_patch():
    _, warps = _pan_scene()
    t = ad.apply_protocol(_bytetrack(), camera_motion=warps)
    assert isinstance(t, ad.SocialByteTrack) and not ad.is_patched(t) and ad.has_camera_motion(t)
    assert not ad.has_camera_motion(_bytetrack())


def _first_cost_states(t, frames) -> list[tuple[np.ndarray, np.ndarray]]:
    """Means and covariances of the pool at the host's first association cost of every frame."""
    seen: list = []
    original = HostByteTrack._fused_association_cost

    def spy(self, tracks, detections):
        if self is t and (not seen or seen[-1][0] != self.frame_count):
            seen.append((self.frame_count, np.array([x.mean for x in tracks]),
                         np.array([x.covariance for x in tracks])))
        return original(self, tracks, detections)

    HostByteTrack._fused_association_cost = spy
    try:
        for f in frames:
            t.update(f)
    finally:
        HostByteTrack._fused_association_cost = original
    return [(m, P) for _, m, P in seen]


@pytest.mark.parametrize("adaptive", [False, True], ids=["linear", "vackf"])
def test_the_warp_is_applied_to_the_predicted_pool_before_the_first_association(adaptive):
    """A rotation, scale and shift in one frame: the pool the host's first association sees equals the formula
    applied to the pool of the same tracker without camera motion (8 host states or 9 VACKF states)."""
    frames = [_rows(CENTRES + [3.0 * k, 1.0 * k]) for k in range(STATIC)]
    a = np.deg2rad(2.0)
    rot = 1.01 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    warp = np.column_stack([rot, [5.0, -3.0]])
    warps = np.tile(np.eye(2, 3), (STATIC, 1, 1))
    warps[STATIC - 1] = warp
    cfg = SocialTrackConfig(vackf=True, gmcs=False, stmp=False)
    with_cam = ad.patch(_bytetrack(), config=cfg, adaptive=adaptive, camera_motion=warps)
    without = ad.patch(_bytetrack(), config=cfg, adaptive=adaptive)
    got, ref = _first_cost_states(with_cam, frames), _first_cost_states(without, frames)
    assert len(got) == len(ref) == STATIC
    for (m1, P1), (m0, P0) in zip(got[:-1], ref[:-1]):  # identity warps: untouched, to the bit
        np.testing.assert_array_equal(m1, m0)
        np.testing.assert_array_equal(P1, P0)
    (m1, P1), (m0, P0) = got[-1], ref[-1]
    assert m0.shape[1] == 9 and len(m0) == 8
    exp_m, exp_P = camera_motion(m0, P0, warp, sizes="keep")
    np.testing.assert_allclose(m1, exp_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(P1, exp_P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(m1[:, :2], m0[:, :2] @ rot.T + warp[:, 2], atol=1e-9)  # centres warped
    np.testing.assert_array_equal(m1[:, 2:4], m0[:, 2:4])  # aspect and height as they were


def test_one_warp_per_frame_even_without_detections_and_reset_rewinds():
    _, warps = _pan_scene()
    cmc = FileCMC(warps)
    t = ad.patch(_bytetrack(), config="plus", camera_motion=cmc)
    empty = np.zeros((0, 6), np.float32)
    for f in [_rows(CENTRES), empty, _rows(CENTRES)]:
        t.update(f)
    assert cmc.index == 3
    t.reset()
    assert cmc.index == 0


class _ImageCMC:
    """An image-based source: records what it was given, returns a fixed shift."""

    def __init__(self):
        self.calls: list = []

    def apply(self, img, dets):
        self.calls.append((None if img is None else img.shape, None if dets is None else np.array(dets)))
        return np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0]])


def test_an_image_based_source_gets_the_frame_and_the_boxes_and_a_call_without_the_frame_is_refused():
    src = _ImageCMC()
    t = ad.patch(_bytetrack(), config="plus", camera_motion=src)
    img = np.zeros((480, 1280, 3), np.uint8)
    f = _rows(CENTRES)
    t.update(f, img)
    assert len(src.calls) == 1 and src.calls[0][0] == img.shape
    np.testing.assert_allclose(src.calls[0][1], f[:, :4])
    assert "_socialtrack_camera_input" not in t.__dict__  # no reference to the frame is kept
    with pytest.raises(ValueError, match="requires a frame"):  # boxmot refuses it before tracking
        t.update(f)


def test_bad_sources_are_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="camera_motion must be a GMC file"):
        ad.apply_protocol(_bytetrack(), camera_motion=3.0)
    with pytest.raises(ValueError, match=r"\(F, 2, 3\)"):
        ad.apply_protocol(_bytetrack(), camera_motion=np.zeros((4, 3, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        ad.apply_protocol(_bytetrack(), camera_motion=np.full((4, 2, 3), np.nan))
    with pytest.raises(ValueError, match="cmc='official' is a BotSort option"):
        ad.patch(_bytetrack(), cmc="official", config="paper")


def test_plus_with_camera_motion_resolves_as_on_a_camera_motion_host():
    _, warps = _pan_scene()
    t = ad.patch(_bytetrack(), config="plus", camera_motion=warps)
    cfg = t.socialtrack.config
    assert t.socialtrack.mode == "linear"  # PRESET_TABLE: the host's motion model (VACKF's CV case)
    assert not cfg.frame_shift and cfg.mahalanobis_weight == 0.0 and cfg.lost_velocity_decay == 1.0
    plain = ad.patch(_bytetrack(), config="plus").socialtrack
    assert plain.mode == "adaptive" and plain.config.frame_shift and plain.config.mahalanobis_weight > 0


def test_unpatch_keeps_the_camera_motion_and_copies_continue_alike():
    frames, warps = _pan_scene()
    t = ad.patch(_bytetrack(), config="plus", camera_motion=warps)
    for f in frames[:STATIC]:
        t.update(f)
    b, c = copy.deepcopy(t), pickle.loads(pickle.dumps(t))
    rest = [t.update(f) for f in frames[STATIC:]]
    for other in (b, c):
        again = [other.update(f) for f in frames[STATIC:]]
        assert all(np.array_equal(x, y) for x, y in zip(rest, again))
    u = ad.unpatch(ad.patch(_bytetrack(), config="plus", camera_motion=warps))
    assert not ad.is_patched(u) and ad.has_camera_motion(u) and isinstance(u, ad.SocialByteTrack)


def test_on_real_data_plus_with_camera_motion_equals_the_host_with_camera_motion():
    """MOT17-05 val half (bundled detections and GMC warps), 200 frames: ``plus`` given camera motion resolves to
    the host's own motion model with the warp (VACKF's constant-velocity case, numerically the host's filter); without its three association-side options on boxmot ByteTrack (the
    tracklet-confidence term, the height-modulated IoU and the detection-box output, which act whatever the motion
    model) it gives the same tracks as the unpatched host with the same warps; both differ from the host without
    them."""
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, 200)]
    warps = np.asarray(seq.warps)[:200]
    host = ad.apply_protocol(_bytetrack(), camera_motion=warps)
    assert ad.patch(_bytetrack(), config="plus", camera_motion=warps).socialtrack.config.confidence_weight == 0.5
    motion_only = ad.effective_config(_bytetrack(), "plus", camera_motion=warps).replace(
        confidence_weight=0.0, output_detection_box=False, height_modulated_iou=False)
    plus = ad.patch(_bytetrack(), config=motion_only, camera_motion=warps)
    plain = _bytetrack()
    outs = [(host.update(f), plus.update(f), plain.update(f)) for f in frames]
    assert sum(len(o[0]) for o in outs) > 1000
    for a, b, _ in outs:
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:])  # ids, scores, classes, detection indices
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=0, atol=1e-3)
    assert any(len(a) != len(p) or not np.array_equal(a[:, 4], p[:, 4]) for a, _, p in outs)


def test_boxmot_sof_from_the_frames_keeps_every_id_through_a_pan():
    """The image path end to end: a textured synthetic scene that pans by ``PAN`` px per frame; boxmot's own sparse
    optical flow (``SOF``) estimates the warp from the frames and ByteTrack keeps all 8 ids, while the host fed the
    same frames without it loses them."""
    cv2 = pytest.importorskip("cv2")
    from boxmot.motion.cmc.sof import SOF

    rng = np.random.default_rng(0)
    texture = cv2.GaussianBlur((rng.random((600, 1500)) * 255).astype(np.uint8), (0, 0), 6)
    texture = cv2.cvtColor(cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX), cv2.COLOR_GRAY2BGR)
    frames, warps = _pan_scene()
    offsets = np.cumsum(-warps[:, 0, 2])  # how far the camera has moved right at each frame
    images = [np.ascontiguousarray(texture[50:530, int(x):int(x) + 1280]) for x in offsets]
    src = SOF(scale=0.5)
    with_sof = ad.patch(_bytetrack(), config="plus", camera_motion=src)
    plain = _bytetrack()
    outs = [(with_sof.update(f, img), plain.update(f)) for f, img in zip(frames, images)]
    assert len(_ids(outs[STATIC - 1][0])) == 8
    assert _ids(outs[-1][0]) == _ids(outs[STATIC - 1][0])
    assert not _ids(outs[-1][1]) & _ids(outs[STATIC - 1][1])


# ------------------------------------------------------------------------------------------------------------------
# ultralytics BYTETracker (patched trackers: the host's multi_gmc assumes the xywh layout)
# ------------------------------------------------------------------------------------------------------------------
def _ultra_bytetrack():
    pytest.importorskip("ultralytics")
    from ultralytics.trackers.byte_tracker import BYTETracker
    from ultralytics.utils import IterableSimpleNamespace

    return BYTETracker(IterableSimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                               track_buffer=30, match_thresh=0.8, fuse_score=True))


def _ultra_feed(t, rows, img=None):
    from ultralytics.engine.results import Boxes

    return np.asarray(t.update(Boxes(rows, (720, 1280)), img), dtype=np.float64).reshape(-1, 8)


@pytest.mark.parametrize("config", ["paper", "plus", "off"])
def test_ultralytics_bytetrack_with_camera_motion_keeps_every_id_through_a_pan(config):
    from socialtrack_plugins.adapters import ultralytics as ua

    cfg = SocialTrackConfig(vackf=False, gmcs=False, stmp=False) if config == "off" else config
    frames, warps = _pan_scene()
    img = np.zeros((2, 2, 3), np.uint8)  # the host runs its camera-motion step only when given a frame
    for camera in (False, True):
        t = ua.patch(_ultra_bytetrack(), config=cfg, **({"camera_motion": warps} if camera else {}))
        outs = [_ultra_feed(t, f, img) for f in frames]
        before, after = _ids(outs[STATIC - 1]), _ids(outs[-1])
        assert len(before) == 8
        assert (after == before) if camera else not (after & before)
    assert t.gmc.index == len(frames)  # one warp per frame
    t.reset()
    assert t.gmc.index == 0


def test_ultralytics_unpatched_bytetrack_refuses_camera_motion_and_plus_resolves_as_with_cmc():
    from socialtrack_plugins.adapters import ultralytics as ua

    _, warps = _pan_scene()
    with pytest.raises(ValueError, match="applied by the patched tracker only"):
        ua.apply_protocol(_ultra_bytetrack(), camera_motion=warps)
    t = ua.patch(_ultra_bytetrack(), config="plus", camera_motion=warps)
    assert t.socialtrack.mode == "linear" and not t.socialtrack.config.frame_shift
    with pytest.raises(ValueError, match="camera_motion must be a GMC file"):
        ua.patch(_ultra_bytetrack(), config="plus", camera_motion=object())


def test_ultralytics_social_bytetrack_with_gmc_method_estimates_the_pan_from_the_frames():
    """``SocialBYTETracker(args)`` with ``gmc_method: sparseOptFlow`` (the shipped YAML's key) runs ultralytics' GMC
    on the frames ``update`` gets: a textured synthetic pan keeps all 8 ids; with ``gmc_method: none`` (the shipped
    default) it has no camera motion and loses them."""
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("ultralytics")
    from ultralytics.utils import IterableSimpleNamespace

    from socialtrack_plugins.adapters.ultralytics import SocialBYTETracker

    rng = np.random.default_rng(1)
    texture = cv2.GaussianBlur((rng.random((600, 1500)) * 255).astype(np.uint8), (0, 0), 6)
    texture = cv2.cvtColor(cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX), cv2.COLOR_GRAY2BGR)
    frames, warps = _pan_scene()
    offsets = np.cumsum(-warps[:, 0, 2])
    images = [np.ascontiguousarray(texture[50:530, int(x):int(x) + 1280]) for x in offsets]
    ids = {}
    for method in ("sparseOptFlow", "none"):
        args = IterableSimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                       track_buffer=30, match_thresh=0.8, fuse_score=True, gmc_method=method)
        t = SocialBYTETracker(args, config="plus")
        assert hasattr(t, "gmc") == (method != "none")
        assert (t.socialtrack.mode == "linear") == (method != "none")  # a camera-motion host: the host's motion
        outs = [_ultra_feed(t, f, img) for f, img in zip(frames, images)]
        ids[method] = (_ids(outs[STATIC - 1]), _ids(outs[-1]))
    assert len(ids["sparseOptFlow"][0]) == 8 and ids["sparseOptFlow"][1] == ids["sparseOptFlow"][0]
    assert not ids["none"][1] & ids["none"][0]


def test_warps_that_run_out_are_refused_before_the_host_tracks_and_a_failing_image_source_falls_back():
    frames, warps = _pan_scene()
    t = ad.patch(_bytetrack(), config="plus", camera_motion=warps[:3])
    for f in frames[:3]:
        t.update(f)
    before = (t.frame_count, [(tr.id, tr.mean.copy()) for tr in t.active_tracks])
    with pytest.raises(ValueError, match="the warps have 3 lines and this update needs line 3"):
        t.update(frames[3])
    after = (t.frame_count, [(tr.id, tr.mean.copy()) for tr in t.active_tracks])
    assert before[0] == after[0] and all(a[0] == b[0] and np.array_equal(a[1], b[1])
                                         for a, b in zip(before[1], after[1]))  # nothing was lost

    class Broken(_ImageCMC):
        def apply(self, img, dets):
            return np.full((2, 3), np.nan)

    broken = ad.patch(_bytetrack(), config="plus", camera_motion=Broken())
    plain = ad.patch(_bytetrack(), config="plus")
    img = np.zeros((8, 8, 3), np.uint8)
    with pytest.warns(RuntimeWarning, match="Broken failed on frame 1"):
        a = broken.update(frames[0], img)
    np.testing.assert_array_equal(a, plain.update(frames[0]))


def test_per_class_bytetrack_refuses_camera_motion():
    _, warps = _pan_scene()
    with pytest.raises(ValueError, match="one tracker pass per frame: use per_class=False"):
        ad.apply_protocol(ByteTrack(per_class=True), camera_motion=warps)


# ------------------------------------------------------------------------------------------------------------------
# roboflow trackers ByteTrackTracker (no camera-motion step of its own)
# ------------------------------------------------------------------------------------------------------------------
def _trackers_feed(t, rows, frame=None):
    import supervision as sv

    d = sv.Detections(xyxy=rows[:, :4].astype(np.float64), confidence=rows[:, 4].astype(np.float64),
                      class_id=rows[:, 5].astype(int))
    res = t.update(d, frame)
    ids = np.asarray(res.tracker_id)
    return np.column_stack([res.xyxy[ids >= 0], ids[ids >= 0]]) if len(res) else np.zeros((0, 5))


@pytest.mark.parametrize("how", ["unpatched", "paper", "plus"])
def test_trackers_bytetrack_with_camera_motion_keeps_every_id_through_a_pan(how):
    """``plus`` is the host's own tracking on this host (``host_own_on``): its corner-state estimators take the
    host's own ``CMC.apply_batch``; ``paper`` runs VACKF estimators (``camera_motion(..., sizes="keep")``)."""
    pytest.importorskip("trackers")
    from trackers import ByteTrackTracker

    from socialtrack_plugins.adapters import trackers as ta

    frames, warps = _pan_scene()
    for camera in (False, True):
        kw = {"camera_motion": warps} if camera else {}
        t = ByteTrackTracker(minimum_consecutive_frames=1)
        t = (ta.apply_protocol(t, **kw) if camera else t) if how == "unpatched" else ta.patch(t, config=how, **kw)
        outs = [_trackers_feed(t, f) for f in frames]
        before, after = _ids(outs[STATIC - 1]), _ids(outs[-1])
        assert len(before) == 8
        assert (after == before) if camera else not (after & before), (how, camera)
    if how != "unpatched":
        assert (t.socialtrack.mode == "host") == (how == "plus")
    t.reset()
    assert t.__dict__["_socialtrack_camera"].index == 0


def test_trackers_bytetrack_image_source_needs_the_frame_and_bad_sources_are_refused():
    pytest.importorskip("trackers")
    from trackers import ByteTrackTracker

    from socialtrack_plugins.adapters import trackers as ta

    class Shift:
        def estimate(self, frame, dets):
            return np.array([[1.0, 0.0, -PAN], [0.0, 1.0, 0.0]])

    t = ta.patch(ByteTrackTracker(minimum_consecutive_frames=1), config="plus", camera_motion=Shift())
    with pytest.raises(ValueError, match="Shift computes the warp from the frame"):
        _trackers_feed(t, _rows(CENTRES))
    assert t.frame_id == 0 if hasattr(t, "frame_id") else not t.tracks  # refused before the host ran
    _trackers_feed(t, _rows(CENTRES), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="camera_motion must be a GMC file"):
        ta.apply_protocol(ByteTrackTracker(), camera_motion=object())


@pytest.mark.parametrize("host", ["ultralytics", "trackers"])
def test_warps_that_run_out_are_refused_before_the_host_and_a_bad_image_warp_falls_back(host):
    frames, warps = _pan_scene()
    if host == "ultralytics":
        from socialtrack_plugins.adapters import ultralytics as adapter

        build, feed, img = _ultra_bytetrack, _ultra_feed, np.zeros((2, 2, 3), np.uint8)
        nan_source = type("NanGMC", (), {"method": "x", "apply": lambda self, i, d: np.full((2, 3), np.nan),
                                         "reset_params": lambda self: None})()
    else:
        pytest.importorskip("trackers")
        from trackers import ByteTrackTracker

        from socialtrack_plugins.adapters import trackers as adapter

        def build():
            return ByteTrackTracker(minimum_consecutive_frames=1)

        feed, img = _trackers_feed, np.zeros((2, 2, 3), np.uint8)
        nan_source = type("NanCMC", (), {"estimate": lambda self, f, d: np.full((2, 3), np.nan)})()
    t = adapter.patch(build(), config="plus", camera_motion=warps[:3])
    for f in frames[:3]:
        feed(t, f, img)
    tracks = t.tracked_stracks if host == "ultralytics" else t.tracks
    before = [np.array(getattr(x, "mean", None) if host == "ultralytics" else x.state_estimator.kf.state)
              for x in tracks]
    with pytest.raises(ValueError, match="the warps have 3 lines and this update needs line 3"):
        feed(t, frames[3], img)
    tracks = t.tracked_stracks if host == "ultralytics" else t.tracks
    after = [np.array(getattr(x, "mean", None) if host == "ultralytics" else x.state_estimator.kf.state)
             for x in tracks]
    assert len(before) == len(after) == 8 and all(np.array_equal(a, b) for a, b in zip(before, after))
    bad = adapter.patch(build(), config="plus", camera_motion=nan_source)
    # trackers warns (RuntimeWarning); ultralytics logs it, as its host does for a failing GMC
    with pytest.warns(RuntimeWarning) if host == "trackers" else contextlib.nullcontext():
        for f in frames[:2]:
            out = feed(bad, f, img)
    assert np.isfinite(out).all() and len(out) == 8
