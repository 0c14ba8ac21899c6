"""SocialTrack+ on the host adapters (docs/plus.md): the presets as boxmot's ``PRESET_TABLE`` resolves them, the
"plus" preset on real data, and the options the other adapters do not wire.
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
def test_boxmot_presets_are_decided_at_patch_time_from_the_host_and_its_camera_motion():
    from socialtrack_plugins.adapters._common import HOST_ASSOCIATION, HOST_MOTION

    plus = SocialTrackConfig.preset("plus")
    warps = np.repeat(np.eye(2, 3)[None], 3, axis=0)
    bt = _boxmot_tracker_plain("bytetrack", "plus").socialtrack
    assert bt.mode == "adaptive" and bt.config == plus
    bs = _boxmot_tracker_plain("botsort", "plus").socialtrack  # no camera motion: without the association options
    assert bs.mode == "adaptive" and bs.config == plus.replace(**HOST_ASSOCIATION)
    bs_cmc = _boxmot_tracker_plain("botsort", "plus", warps=warps).socialtrack  # the host's motion model
    assert bs_cmc.mode == "linear" and bs_cmc.config == plus.replace(**HOST_MOTION, **HOST_ASSOCIATION)
    crossing = _boxmot_tracker_plain("botsort", "crossing", warps=warps).socialtrack
    assert crossing.mode == "linear" and crossing.config == SocialTrackConfig.preset("crossing").replace(**HOST_MOTION)
    # a config of one's own runs as given, camera motion or not
    own = plus.replace(stmp=True)
    assert _boxmot_tracker_plain("botsort", own, warps=warps).socialtrack.config == own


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
        cfg = cfg.replace(reupdate=True, lost_velocity_decay=0.9, gmcs=True)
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
    # the decay runs where the resolved config has one ("plus": not on a camera-motion host, PRESET_TABLE)
    assert (t.socialtrack.stats.get("decayed", 0) > 0) == (t.socialtrack.config.lost_velocity_decay < 1.0)
    # the re-update runs where the resolved config keeps it ("plus": not on a camera-motion host)
    assert (t.socialtrack.stats.get("reupdate", 0) > 0) == t.socialtrack.config.reupdate
    assert t.socialtrack.config.reupdate == (kind == "bytetrack" or config != "plus")  # the others: as given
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
def test_other_adapters_refuse_the_options_they_do_not_wire_and_take_plus(make):
    from socialtrack_plugins.adapters._common import HOST_ASSOCIATION, HOST_TRACKING

    ad, tracker = make()
    family = ad.__name__.rpartition(".")[2]
    own = SocialTrackConfig.preset("plus").replace(**HOST_ASSOCIATION, mahalanobis_weight=0.0)  # not a preset
    if family == "ultralytics":  # the re-update is wired there (WIRES)
        ad.patch(tracker, config=own)
        assert tracker.socialtrack.config == own and tracker.socialtrack.handler is not None
        ad, tracker = make()
    else:
        with pytest.raises(ValueError, match="reupdate"):
            ad.patch(tracker, config=own)
        assert not ad.is_patched(tracker)
    for option in ("confidence_weight", "output_detection_box", "height_modulated_iou"):
        with pytest.raises(ValueError, match=option):
            make()[0].patch(make()[1], config=own.replace(reupdate=False, **{option: 0.5 if "weight" in option
                                                                                else True}))
    ad.patch(tracker, config="plus")  # "plus" resolves to what this adapter wires and its table keeps
    want = (SocialTrackConfig.preset("plus").replace(**HOST_ASSOCIATION, mahalanobis_weight=0.0,
                                                     std_weight_velocity=1 / 160, reupdate=False)
            if family == "ultralytics" else SocialTrackConfig(**HOST_TRACKING))
    assert tracker.socialtrack.config == want
    assert tracker.socialtrack.mode == ("adaptive" if family == "ultralytics" else "host")
    ad, tracker = make()
    ad.patch(tracker, config=SocialTrackConfig(vackf=False, gmcs=False, stmp=False, lost_velocity_decay=0.9))
    assert tracker.socialtrack.handler is not None and tracker.socialtrack.mode == "linear"
