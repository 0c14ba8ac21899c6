"""ultralytics adapter: equivalence with the host, seams, isolation, registration, model.track, errors.

The reference for "identical" is always the unpatched ultralytics tracker (BYTETracker / BOTSORT 8.4) run on the
same real detections (MOT17 val half, YOLOX-X ablation detections, the bundled benchmarks/data) fed as ultralytics
``Boxes``; BOTSORT's camera motion is driven by BoT-SORT's precomputed GMC warps of the same frames.
"""
from __future__ import annotations

import socket
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

pytest.importorskip("ultralytics")

from ultralytics.engine.results import OBB, Boxes  # noqa: E402
from ultralytics.trackers.bot_sort import BOTrack, BOTSORT  # noqa: E402
from ultralytics.trackers.byte_tracker import BYTETracker, STrack  # noqa: E402
from ultralytics.trackers.fast_tracker import FASTTracker  # noqa: E402
from ultralytics.trackers.oc_sort import OCSORT  # noqa: E402
from ultralytics.utils import IterableSimpleNamespace  # noqa: E402

from socialtrack_plugins.adapters import ultralytics as ad  # noqa: E402
from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402
from socialtrack_plugins.data import (  # noqa: E402
    MOT17_VAL_SEQUENCES,
    iter_frames,
    read_detections,
    read_gmc,
    read_seqinfo,
    to_tracker_input,
)
from socialtrack_plugins.data.bundled import mot17_split  # noqa: E402
from socialtrack_plugins.motion import VACKF  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
VAL = mot17_split("val-half")  # the bundled MOT17 val half (benchmarks/data, package data)

# MOT17 half-val host settings in the spirit of the ByteTrack protocol (high 0.6, new 0.7)
HOST_KEYS = dict(
    track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7, track_buffer=30, match_thresh=0.8,
    fuse_score=True, gmc_method="none", proximity_thresh=0.5, appearance_thresh=0.8, with_reid=False, model="auto",
)


def _args(**extra) -> IterableSimpleNamespace:
    return IterableSimpleNamespace(**{**HOST_KEYS, **extra})


# ---------------------------------------------------------------------------------------------------------------
# data helpers
# ---------------------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _seq(seq: str, n: int | None = None) -> tuple:
    """(Boxes per val-half frame, GMC warps per val-half frame) for the first ``n`` frames of ``seq``."""
    info = read_seqinfo(VAL.gt / seq)
    dets = read_detections(VAL.detections / f"{seq[:8]}.txt")
    n = info.length if n is None else min(n, info.length)
    boxes = tuple(Boxes(to_tracker_input(rows), (info.height, info.width)) for _, rows in iter_frames(dets, n))
    warps = read_gmc(VAL.gmc / f"GMC-{seq[:8]}.txt")
    return boxes, warps[:n]


class _FileWarps:
    """Stands in for ``tracker.gmc``: returns BoT-SORT's precomputed warp of each frame in turn."""

    method = "file"

    def __init__(self, warps: np.ndarray) -> None:
        self.warps, self.k = warps, 0

    def apply(self, img, dets=None):
        w = self.warps[self.k].copy()
        self.k += 1
        return w

    def reset_params(self) -> None:
        self.k = 0


_IMG = np.zeros((2, 2, 3), np.uint8)  # any non-None image lets the host run its GMC step


def _run(tracker, boxes, warps=None) -> list[np.ndarray]:
    if warps is not None:
        tracker.gmc = _FileWarps(warps)
    img = _IMG if warps is not None else None
    return [np.array(tracker.update(b, img), dtype=np.float64).reshape(-1, 8) for b in boxes]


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


def _assert_valid(frames: list[np.ndarray]) -> None:
    for k, out in enumerate(frames):
        if not len(out):
            continue
        assert np.isfinite(out).all(), f"frame {k + 1}: non-finite output"
        assert (out[:, 2] > out[:, 0]).all() and (out[:, 3] > out[:, 1]).all(), f"frame {k + 1}: w or h <= 0"
        assert len(np.unique(out[:, 4])) == len(out), f"frame {k + 1}: duplicate ids"


# ---------------------------------------------------------------------------------------------------------------
# equivalence with the host
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", [BYTETracker, BOTSORT])
def test_modules_off_output_identical_to_host_frame_by_frame(host):
    boxes, warps = _seq("MOT17-02-FRCNN")
    w = warps if host is BOTSORT else None
    ref = _run(host(_args()), boxes, w)
    tracker = ad.patch(host(_args()), vackf=False, gmcs=False, stmp=False, config="paper")
    assert tracker.socialtrack.mode == "host" and tracker.socialtrack.handler is None
    out = _run(tracker, boxes, w)
    assert sum(len(o) for o in ref) > 1000  # the sequence really produced tracks
    for k, (a, b) in enumerate(zip(ref, out)):
        assert np.array_equal(a, b), f"frame {k + 1} differs"


@pytest.mark.parametrize("host", [BYTETracker, BOTSORT])
def test_linear_vackf_reproduces_host_including_camera_motion(host):
    """VACKF with adaptive=False (9-state layout, host noise) through every seam == the host's linear KF.

    For BOTSORT the real GMC warps of MOT17-02 go through our 9-state camera motion and through the host's 8x8
    ``multi_gmc``; any difference in the CMC seam, the predict seam or the filter would show up here."""
    boxes, warps = _seq("MOT17-02-FRCNN")
    assert np.abs(warps - np.eye(2, 3)).max() > 1e-3  # the warps are not all identities
    w = warps if host is BOTSORT else None
    ref = _run(host(_args()), boxes, w)
    tracker = ad.patch(host(_args()), gmcs=False, stmp=False, adaptive=False, config="paper")
    assert isinstance(tracker.kalman_filter, VACKF) and not tracker.kalman_filter.adaptive
    out = _run(tracker, boxes, w)
    assert all(t.mean.shape == (9,) for t in tracker.tracked_stracks)
    for k, (a, b) in enumerate(zip(ref, out)):
        assert a.shape == b.shape, f"frame {k + 1}: {len(a)} vs {len(b)} tracks"
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:], err_msg=f"frame {k + 1}: ids/scores differ")
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=0, atol=2.5e-4, err_msg=f"frame {k + 1}")  # 2 float32 ulps at 2048 px


# ---------------------------------------------------------------------------------------------------------------
# modules on: valid output on all 7 val-half sequences, seams fire
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", [BYTETracker, BOTSORT])
def test_modules_on_valid_on_all_val_half_sequences(host):
    totals = {"gmcs": 0, "stmp": 0, "none": 0}
    for seq in MOT17_VAL_SEQUENCES:
        boxes, warps = _seq(seq, 40)
        tracker = ad.patch(host(_args()), stmp_model=_stmp_model(), config="paper")
        assert tracker.socialtrack.mode == "adaptive"
        out = _run(tracker, boxes, warps if host is BOTSORT else None)
        _assert_valid(out)
        assert sum(len(o) for o in out) > 0, seq
        stats = tracker.socialtrack.stats
        assert stats["frames_recorded"] == len(boxes)
        for key in totals:
            totals[key] += stats[key]
    assert totals["gmcs"] > 0 and totals["stmp"] > 0, totals


def test_seam_sees_first_stage_state():
    """At _post_first_association, 'high' tracks carry this frame's detection update and 'low' ones do not."""
    boxes, _ = _seq("MOT17-04-FRCNN", 30)
    tracker = ad.patch(BYTETracker(_args()), stmp_model=_stmp_model(), config="paper")
    seen = []
    real_step = tracker.socialtrack.handler.step

    def spy(low, high, frame_id):
        seen.append((frame_id, [v.track.frame_id for v in low], [v.track.frame_id for v in high]))
        return real_step(low, high, frame_id)

    tracker.socialtrack.handler.step = spy
    _run(tracker, boxes)
    assert len(seen) > 10
    for frame_id, low_frames, high_frames in seen:
        assert all(f == frame_id for f in high_frames)
        assert all(f < frame_id for f in low_frames)


# ---------------------------------------------------------------------------------------------------------------
# isolation, unpatch, reset
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", [BYTETracker, BOTSORT])
def test_two_patched_and_one_unpatched_do_not_interfere(host):
    boxes, warps = _seq("MOT17-09-FRCNN", 80)
    w = warps if host is BOTSORT else None
    shared = (STrack.shared_kalman, BOTrack.shared_kalman)

    def make():
        a = ad.patch(host(_args()), stmp_model=_stmp_model(), config="paper")
        b = ad.patch(host(_args()), config={"gmcs": False, "accel_threshold": 0.3}, stmp_model=_stmp_model())
        return a, b, host(_args())

    alone = [_run(t, boxes, w) for t in make()]
    trackers = make()
    if w is not None:
        for t in trackers:
            t.gmc = _FileWarps(w)
    together = [[], [], []]
    for b in boxes:
        for j, t in enumerate(trackers):
            together[j].append(np.array(t.update(b, _IMG if w is not None else None), dtype=np.float64).reshape(-1, 8))
    for j in range(3):
        for k, (x, y) in enumerate(zip(alone[j], together[j])):
            assert np.array_equal(x, y), f"tracker {j}, frame {k + 1}"
    assert not np.array_equal(np.concatenate(alone[0]), np.concatenate(alone[2]))  # patched != host
    assert (STrack.shared_kalman, BOTrack.shared_kalman) == shared
    assert type(STrack.shared_kalman).__name__ == "KalmanFilterXYAH"


def test_unpatch_and_fresh_instance_restore_host_behaviour():
    boxes, _ = _seq("MOT17-10-FRCNN", 60)
    ref = _run(BYTETracker(_args()), boxes)
    tracker = ad.patch(BYTETracker(_args()), stmp_model=_stmp_model(), config="paper")
    patched = _run(tracker, boxes)
    assert not all(np.array_equal(a, b) for a, b in zip(ref, patched))
    ad.unpatch(tracker)
    assert type(tracker) is BYTETracker and not hasattr(tracker, "socialtrack")
    assert type(tracker.kalman_filter).__name__ == "KalmanFilterXYAH"
    for a, b in zip(ref, _run(tracker, boxes)):
        assert np.array_equal(a, b)
    for a, b in zip(ref, _run(BYTETracker(_args()), boxes)):  # a fresh host instance after all of this
        assert np.array_equal(a, b)


def test_reset_keeps_vackf_and_clears_history():
    boxes, _ = _seq("MOT17-11-FRCNN", 40)
    tracker = ad.patch(BYTETracker(_args()), stmp_model=_stmp_model(), config="paper")
    first = _run(tracker, boxes)
    kf = tracker.kalman_filter
    tracker.reset()
    assert tracker.kalman_filter is kf and isinstance(kf, VACKF)
    assert tracker.socialtrack.frames == 0
    second = _run(tracker, boxes)
    for a, b in zip(first, second):
        assert np.array_equal(a, b)


def test_patch_changes_only_this_instance_class():
    a, b = BYTETracker(_args()), BYTETracker(_args())
    ad.patch(a, vackf=False, gmcs=False, stmp=False, config="paper")
    assert type(a) is ad.SocialBYTETracker and type(b) is BYTETracker
    assert BYTETracker.multi_predict is not ad.SocialBYTETracker.multi_predict
    assert isinstance(a, BYTETracker)


def test_user_subclass_is_patched_through_a_derived_class():
    class MyTracker(BOTSORT):
        pass

    t = ad.patch(MyTracker(_args()), gmcs=False, stmp=False, config="paper")
    assert isinstance(t, MyTracker) and isinstance(t, ad._SocialBotMixin)
    assert isinstance(t.kalman_filter, VACKF) and t.kalman_filter.measurement == "xywh"
    ad.unpatch(t)
    assert type(t) is MyTracker


# ---------------------------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------------------------
def test_errors_unknown_hosts():
    for bad in (object(), SimpleNamespace(frame_id=0)):
        with pytest.raises(ad.UnsupportedHostError, match="not an ultralytics"):
            ad.patch(bad, config="paper")
    for cls in (FASTTracker, OCSORT):  # BYTETracker subclasses with their own flows (host type check only)
        with pytest.raises(ValueError, match="is not supported"):  # UnsupportedHostError: TypeError + ValueError
            ad.patch(cls.__new__(cls), config="paper")
    with pytest.raises(TypeError):
        ad.patch(OCSORT.__new__(OCSORT), config="paper")


def test_errors_obb_repatch_started_unpatched():
    tracker = ad.patch(BYTETracker(_args()), gmcs=False, stmp=False, config="paper")
    obb = OBB(np.array([[50.0, 50.0, 20.0, 10.0, 0.3, 0.9, 0.0]]), (100, 100)).numpy()
    with pytest.raises(ValueError, match="oriented boxes"):
        tracker.update(obb)
    # same settings: no-op; different settings: ValueError naming the difference
    assert ad.patch(tracker, gmcs=False, stmp=False, config="paper") is tracker
    with pytest.raises(ValueError, match="already patched with different settings.*gmcs"):
        ad.patch(tracker, gmcs=True, stmp=False, config="paper")
    started = BYTETracker(_args())
    started.update(Boxes(np.array([[10.0, 10.0, 40.0, 80.0, 0.9, 0.0]]), (100, 100)))
    with pytest.raises(ValueError, match="already run 1 frame"):
        ad.patch(started, config="paper")
    with pytest.raises(ValueError, match="not patched"):
        ad.unpatch(BYTETracker(_args()))
    with pytest.raises(ValueError, match="unknown tracker"):
        ad.tracker_yaml("deepsort")
    with pytest.raises(ValueError, match="unknown SocialTrackConfig key"):
        ad.patch(BYTETracker(_args()), config={"gmcs_treshold": 0.3})


# ---------------------------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------------------------
def test_shipped_yamls_host_keys_and_socialtrack_section():
    """Host keys equal ultralytics' stock YAML; the socialtrack: section names the preset "plus", which a tracker
    built from the YAML resolves for its host."""
    from ultralytics.utils import ROOT

    for name, host in (("bytetrack", "bytetrack.yaml"), ("botsort", "botsort.yaml")):
        path = ad.tracker_yaml(name)
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        data = yaml.safe_load(text)
        assert data["tracker_type"] == f"social{name}"
        assert data["socialtrack"] == "plus"
        assert SocialTrackConfig.from_yaml(path) == SocialTrackConfig.preset("plus")
        t = (ad.SocialBYTETracker if name == "bytetrack" else ad.SocialBOTSORT)(IterableSimpleNamespace(**data))
        assert t.socialtrack.config == ad.effective_config(t, "plus")
        with open(ROOT / "cfg" / "trackers" / host, encoding="utf-8") as fh:
            stock = yaml.safe_load(fh)
        # the stock host keys, plus (ByteTrack) SocialTrack+'s camera motion from the frames, off as shipped
        extra = {"gmc_method": "none"} if name == "bytetrack" else {}
        assert {k: v for k, v in data.items() if k not in ("tracker_type", "socialtrack")} == {
            **{k: v for k, v in stock.items() if k != "tracker_type"}, **extra
        }


def test_yaml_and_dict_configs_and_keyword_overrides(tmp_path):
    path = tmp_path / "st.yaml"
    path.write_text("socialtrack:\n  gmcs: false\n  gmcs_noise_scale: 4.0\n  accel_threshold: 0.25\n")
    t = ad.patch(BYTETracker(_args()), config=str(path), stmp_model=_ConstantVelocity())
    assert t.socialtrack.config.gmcs is False and t.socialtrack.config.gmcs_noise_scale == 4.0
    assert t.socialtrack.config.accel_threshold == 0.25 and t.socialtrack.handler is not None
    t2 = ad.patch(BYTETracker(_args()), config=path, gmcs=True, stmp=False)
    assert t2.socialtrack.config.gmcs is True and t2.socialtrack.config.stmp is False
    # a tracker YAML's socialtrack: section reaches a tracker built the way model.track builds it
    with open(ad.tracker_yaml("botsort"), encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["socialtrack"] = {"stmp": False, "gmcs_similarity_threshold": 0.8}
    t3 = ad.SocialBOTSORT(IterableSimpleNamespace(**data))
    assert t3.socialtrack.config.stmp is False and t3.socialtrack.config.gmcs_similarity_threshold == 0.8
    assert isinstance(t3.kalman_filter, VACKF) and t3.kalman_filter.measurement == "xywh"
    # a plain host tracker built from such a YAML: patch() reads args.socialtrack too
    t4 = ad.patch(BOTSORT(IterableSimpleNamespace(**data)))
    assert t4.socialtrack.config == t3.socialtrack.config


# ---------------------------------------------------------------------------------------------------------------
# registration and model.track
# ---------------------------------------------------------------------------------------------------------------
def test_register_and_unregister_tracker_map():
    from ultralytics.trackers.track import TRACKER_MAP

    stock = {k: TRACKER_MAP[k] for k in ("bytetrack", "botsort")}
    ad.unregister()
    assert "socialbytetrack" not in TRACKER_MAP and "socialbotsort" not in TRACKER_MAP
    ad.register()
    ad.register()  # idempotent
    assert TRACKER_MAP["socialbytetrack"] is ad.SocialBYTETracker
    assert TRACKER_MAP["socialbotsort"] is ad.SocialBOTSORT
    assert {k: TRACKER_MAP[k] for k in ("bytetrack", "botsort")} == stock
    ad.unregister()
    assert "socialbytetrack" not in TRACKER_MAP
    TRACKER_MAP["socialbotsort"] = BOTSORT  # someone else's entry: register refuses, unregister leaves it
    try:
        with pytest.raises(ValueError, match="already taken"):
            ad.register()
        ad.unregister()
        assert TRACKER_MAP["socialbotsort"] is BOTSORT
    finally:
        TRACKER_MAP.pop("socialbotsort", None)
        TRACKER_MAP.pop("socialbytetrack", None)


@pytest.fixture
def no_network(monkeypatch):
    attempts = []

    def refuse(*args, **kwargs):
        attempts.append(args)
        raise OSError("network disabled by test")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setenv("YOLO_OFFLINE", "1")
    return attempts


@pytest.mark.parametrize("name,cls", [("bytetrack", "SocialBYTETracker"), ("botsort", "SocialBOTSORT")])
def test_model_track_with_shipped_yaml_offline(no_network, name, cls):
    """model.track(source, tracker=tracker_yaml(...)) on a weight-less model (built from yolo11n.yaml).

    The untrained network detects nothing, so a callback placed before the tracking callback writes two moving
    synthetic boxes into each result; everything else (YAML loading, TRACKER_MAP lookup, tracker construction,
    per-frame update with the real frame — sparse optical-flow GMC for BOTSORT, on 9-state tracks) is the host's
    own pipeline."""
    import torch
    from ultralytics import YOLO

    model = YOLO("yolo11n.yaml")
    frames, boxes = [], []
    for k in range(6):
        img = np.random.default_rng(k).integers(0, 60, (96, 128, 3), dtype=np.uint8)
        x = 10 + 4 * k
        img[20:70, x:x + 25] = 230
        img[30:60, 90 - 3 * k:110 - 3 * k] = 160
        frames.append(img)
        boxes.append([[x, 20, x + 25, 70, 0.9, 0.0], [90 - 3 * k, 30, 110 - 3 * k, 60, 0.8, 0.0]])

    def inject(predictor):
        for r in predictor.results:
            r.update(boxes=torch.tensor(boxes[inject.k], dtype=torch.float32))
        inject.k += 1

    inject.k = 0
    model.callbacks["on_predict_postprocess_end"].insert(0, inject)
    ids = []
    for img in frames:
        res = model.track(img, tracker=ad.tracker_yaml(name), persist=True, verbose=False, imgsz=64, device="cpu")
        if res[0].boxes.id is not None:
            ids.append(sorted(res[0].boxes.id.int().tolist()))
    tracker = model.predictor.trackers[0]
    # the shipped YAMLs name "plus": VACKF on BYTETracker; BOTSORT, with its GMC on, keeps the host's motion model
    # (VACKF's constant-velocity case)
    assert type(tracker).__name__ == cls and tracker.socialtrack.config == ad.effective_config(tracker, "plus")
    assert isinstance(tracker.kalman_filter, VACKF)
    assert tracker.socialtrack.mode == ("adaptive" if cls == "SocialBYTETracker" else "linear")
    assert tracker.socialtrack.stats["frames_recorded"] == len(frames)
    assert ids and ids[-1] == [1, 2]  # the two synthetic objects keep their ids
    assert all(t.mean.shape == (9,) for t in tracker.tracked_stracks)
    assert no_network == []


# ---------------------------------------------------------------------------------------------------------------
# host contract still holds with every module on (scenarios of the host's own offline tracker tests, rewritten)
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cls", [ad.SocialBYTETracker, ad.SocialBOTSORT])
def test_host_contract_second_association_ids_idx_and_degenerate_boxes(cls):
    with open(ad.tracker_yaml("bytetrack" if cls is ad.SocialBYTETracker else "botsort"), encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["gmc_method"] = "none"
    tracker = cls(IterableSimpleNamespace(**data), stmp_model=_ConstantVelocity())
    boxes = [[20, 20, 60, 90], [200, 210, 250, 300], [400, 380, 470, 520]]
    rows1 = [[*b, 0.9, 0] for b in boxes] + [[500, 100, 540, 100, 0.9, 0]]  # + a zero-height box
    rows2 = [[*b, c, 0] for b, c in zip(boxes, (0.9, 0.9, 0.2))] + [[300, 300, 290, 340, 0.2, 0]]  # + negative w
    out1 = tracker.update(Boxes(np.array(rows1, dtype=np.float32), (640, 640)))
    out2 = tracker.update(Boxes(np.array(rows2, dtype=np.float32), (640, 640)))
    assert len(out1) == 3 and len(out2) == 3  # degenerate boxes never become tracks
    ids1 = {int(r[7]): int(r[4]) for r in out1}
    low = out2[np.isclose(out2[:, 5], 0.2)]
    assert len(low) == 1 and int(low[0, 7]) == 2  # idx in the full detection set, recovered by the 2nd association
    assert int(low[0, 4]) == ids1[2]  # and it keeps its id
    assert sorted(int(i) for i in out2[:, 4]) == sorted(ids1.values())


def test_handler_history_follows_the_camera_warp_once_per_frame():
    boxes, warps = _seq("MOT17-02-FRCNN", 20)
    tracker = ad.patch(BOTSORT(_args()), stmp_model=_stmp_model(), config="paper")
    seen = []
    tracker.socialtrack.handler.apply_camera_motion = lambda w: seen.append(np.array(w))
    _run(tracker, boxes, warps)
    expected = [w for w in warps[1:] if not np.array_equal(w, np.eye(2, 3))]  # frame 1 has no tracks yet
    assert len(seen) == len(expected) > 10
    for a, b in zip(seen, expected):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", ["socialbytetrack", "socialbotsort"])
def test_shipped_yaml_points_to_the_page_that_names_every_config_field(name):
    """The shipped tracker YAMLs' socialtrack section points to docs/config.md, which names every field."""
    import dataclasses

    text = Path(ad.tracker_yaml(name)).read_text()
    assert "docs/config.md" in text[text.index("# SocialTrack plug-ins"):]
    page = (Path(__file__).resolve().parents[2] / "docs" / "config.md").read_text(encoding="utf-8")
    missing = [f.name for f in dataclasses.fields(SocialTrackConfig) if f"`{f.name}`" not in page]
    assert not missing, f"docs/config.md does not name {missing}"