"""SocialTrack+ on the host adapters (docs/plus.md): the camera-aware switches, the "plus" preset on a
camera-motion host and on real data, and the boxmot-only options on the other adapters.
"""
from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig


# ------------------------------------------------------------------------------------------------------------------
# boxmot
# ------------------------------------------------------------------------------------------------------------------
def test_boxmot_camera_aware_switches_decided_at_patch_time():
    plus = SocialTrackConfig.preset("plus").replace(stmp=True)  # STMP on, so that its camera switch shows
    bt = _boxmot_tracker_plain("bytetrack", plus)
    assert bt.socialtrack.mode == "adaptive" and bt.socialtrack.config.stmp
    bs = _boxmot_tracker_plain("botsort", plus)  # no camera motion: as ByteTrack
    assert bs.socialtrack.mode == "adaptive" and bs.socialtrack.config.stmp
    bs_cmc = _boxmot_tracker_plain("botsort", plus, warps=np.repeat(np.eye(2, 3)[None], 3, axis=0))
    assert bs_cmc.socialtrack.mode == "linear" and not bs_cmc.socialtrack.config.stmp
    decay = plus.replace(lost_velocity_decay_with_cmc=0.9)
    assert _boxmot_tracker_plain("bytetrack", decay).socialtrack.config.lost_velocity_decay == plus.lost_velocity_decay
    cmc = _boxmot_tracker_plain("botsort", decay, warps=np.repeat(np.eye(2, 3)[None], 3, axis=0))
    assert cmc.socialtrack.config.lost_velocity_decay == pytest.approx(0.9)


def test_boxmot_plus_on_a_camera_motion_host_is_the_hosts_own_motion():
    """On BoT-SORT with camera motion "plus" resolves to the plus_no_decay ablation row: VACKF linear (the host's
    filter in the 9-state layout), no velocity decay, STMP off."""
    from socialtrack_plugins.evaluation.ablation import select_rows

    plus = SocialTrackConfig.preset("plus")
    (row,) = select_rows(["plus_no_decay"])
    no_decay = plus.replace(**dict(row.overrides))
    warps = np.repeat(np.eye(2, 3)[None], 3, axis=0)
    a = _boxmot_tracker_plain("botsort", plus, warps=warps).socialtrack
    b = _boxmot_tracker_plain("botsort", no_decay, warps=warps).socialtrack
    assert a.mode == b.mode == "linear"
    for name in ("lost_velocity_decay", "stmp", "gmcs", "frame_shift"):
        assert getattr(a.config, name) == getattr(b.config, name), name
    assert a.config.lost_velocity_decay == 1.0 and not a.config.stmp
    assert not a.config.frame_shift
    # without camera motion the decay stays on
    assert _boxmot_tracker_plain("bytetrack", plus).socialtrack.config.lost_velocity_decay < 1.0


def _boxmot_tracker_plain(kind, config, warps=None):
    pytest.importorskip("boxmot")
    from boxmot import BotSort, ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad

    if kind == "bytetrack":
        return ad.patch(ByteTrack(), config=config)
    t = BotSort(use_cmc=False, use_embeddings=False)
    return ad.patch(t, config=config, **({} if warps is None else {"camera_motion": warps}))


# ------------------------------------------------------------------------------------------------------------------
# the plus preset on real data (bundled MOT17-02, 200 frames)
# ------------------------------------------------------------------------------------------------------------------
def _real(n: int = 200):
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, n)]
    return frames, seq


def _check_outputs(outs: list[np.ndarray], id_col: int) -> None:
    assert sum(len(o) for o in outs) > 0
    for o in outs:
        assert np.isfinite(o).all()
        assert len(np.unique(o[:, id_col])) == len(o), "duplicate ids in one frame"


@pytest.mark.parametrize("kind", ["bytetrack", "botsort"])
@pytest.mark.parametrize("config", ["plus", "plus_all_parts", "plus_reupdate"])
def test_boxmot_plus_preset_on_real_data_finite_unique_ids_copy_pickle(kind, config):
    pytest.importorskip("boxmot")
    from boxmot import BotSort, ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad

    frames, seq = _real()
    cfg = SocialTrackConfig.preset("plus")
    if config != "plus":  # every option of the preset on, its STMP included
        cfg = cfg.replace(stmp=True)
    if config == "plus_reupdate":
        cfg = cfg.replace(reupdate=True, reupdate_with_cmc=True, lost_velocity_decay=0.9, gmcs=True)
    if kind == "bytetrack":
        t = ad.patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1), config=cfg)
    else:
        t = BotSort(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7, match_thresh=0.8,
                    use_cmc=False, fuse_first_associate=True, use_embeddings=False)
        t = ad.patch(t, config=cfg, camera_motion=np.asarray(seq.warps))

    def run(tr, fs):
        return [np.asarray(tr.update(f), dtype=np.float64).reshape(-1, 8) for f in fs]

    head = run(t, frames[:100])
    b, c = copy.deepcopy(t), pickle.loads(pickle.dumps(t))
    rest = run(t, frames[100:])
    _check_outputs(head + rest, 4)
    # the decay runs where the resolved config has one (not on a camera-motion host: PRESETS["plus"])
    assert (t.socialtrack.stats.get("decayed", 0) > 0) == (t.socialtrack.config.lost_velocity_decay < 1.0)
    # the re-update runs where the resolved config keeps it ("plus": not on a camera-motion host)
    assert (t.socialtrack.stats.get("reupdate", 0) > 0) == t.socialtrack.config.reupdate
    assert t.socialtrack.config.reupdate == (kind == "bytetrack" or config == "plus_reupdate")
    for other in (b, c):
        again = run(other, frames[100:])
        assert all(np.array_equal(x, y) for x, y in zip(rest, again))


# ------------------------------------------------------------------------------------------------------------------
# the other adapters wire the plus preset but refuse the boxmot-only options (instead of silently ignoring them)
# ------------------------------------------------------------------------------------------------------------------
def _ultralytics_bytetracker():
    pytest.importorskip("ultralytics")
    from ultralytics.trackers.byte_tracker import BYTETracker
    from ultralytics.utils import IterableSimpleNamespace

    from socialtrack_plugins.adapters import ultralytics as ad

    args = IterableSimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                   track_buffer=30, match_thresh=0.8, fuse_score=True)
    return ad, BYTETracker(args)


def _trackers_bytetrack():
    pytest.importorskip("trackers")
    from trackers import ByteTrackTracker

    from socialtrack_plugins.adapters import trackers as ad

    return ad, ByteTrackTracker()


@pytest.mark.parametrize("make", [_ultralytics_bytetracker, _trackers_bytetrack])
@pytest.mark.parametrize("option", [dict(reupdate=True, reupdate_hosts="")])
def test_other_adapters_refuse_the_boxmot_only_options_and_take_plus(make, option):
    ad, tracker = make()
    name = next(iter(option))
    plus = SocialTrackConfig.preset("plus").replace(host_own_on="")  # the preset's options, on every host
    if make is _ultralytics_bytetracker and name == "reupdate":  # wired there (adapters._common.ULTRALYTICS_WIRES)
        ad.patch(tracker, config=plus.replace(**option))
        assert tracker.socialtrack.config.reupdate
        ad, tracker = make()
    else:
        with pytest.raises(ValueError, match=name):
            ad.patch(tracker, config=plus.replace(**option))
        assert not ad.is_patched(tracker)
    ad.patch(tracker, config=plus)
    # the preset's mahalanobis_hosts and std_weight_velocity_hosts ("boxmot,official") resolve the bonus off and the
    # velocity noise to the hosts' 1/160 on the adapters they do not name; reupdate_hosts the re-update
    assert plus.mahalanobis_weight > 0 and "ultralytics" not in plus.mahalanobis_hosts
    assert plus.std_weight_velocity != 1 / 160 and "ultralytics" not in plus.std_weight_velocity_hosts
    family = ad.__name__.rpartition(".")[2]
    # and association_hosts ("boxmot") the confidence term, the detection-box output and the height-modulated IoU
    assert plus.confidence_weight > 0 and plus.output_detection_box and plus.host_names("confidence_weight") == (
        "boxmot.ByteTrack",)
    assert plus.height_modulated_iou and plus.host_names("height_modulated_iou") == ("boxmot.ByteTrack",)
    assert tracker.socialtrack.config == plus.replace(mahalanobis_weight=0.0, std_weight_velocity=1 / 160,
                                                      reupdate=family in plus.host_names("reupdate"),
                                                      confidence_weight=0.0, output_detection_box=False,
                                                      height_modulated_iou=False)
    assert tracker.socialtrack.handler is not None
    ad, tracker = make()
    ad.patch(tracker, config=SocialTrackConfig(vackf=False, gmcs=False, stmp=False, lost_velocity_decay=0.9))
    assert tracker.socialtrack.handler is not None and tracker.socialtrack.mode == "linear"
