"""SocialTrack+ ``frame_shift`` through the boxmot, ultralytics, official and trackers adapters (docs/plus.md).

Hand-made scene: 8 static boxes tracked for 6 frames, then every box is detected 34 px to the right (a camera
jerk) for two frames. IoU with the predicted boxes is then 0.08, below every host's first-association gate, so
the unpatched host (and the patched one with ``frame_shift`` off) loses the 8 tracks and starts new ids; with
``frame_shift`` the pool is moved by the median offset before the first association and every id survives. With
incoherent jumps the gates close and the output is that of the tracker without ``frame_shift``, row for row.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
from host_drivers import HOSTS, Driver, real_frames  # noqa: F401

HOSTS = ["boxmot-bytetrack", "boxmot-botsort", "ultralytics-bytetrack", "ultralytics-botsort", "official-bytetrack",
         "official-botsort", "trackers-bytetrack", "trackers-botsort"]
W, H = 40.0, 80.0
CENTRES = np.array([[100.0 + 150.0 * i, 300.0 + 40.0 * (i % 2)] for i in range(8)])
JUMP = 34.0


def _rows(centres: np.ndarray) -> np.ndarray:
    c = np.asarray(centres, dtype=np.float64)
    return np.column_stack([c[:, 0] - W / 2, c[:, 1] - H / 2, c[:, 0] + W / 2, c[:, 1] + H / 2,
                            np.full(len(c), 0.9), np.zeros(len(c))])


def _cfg(**over) -> SocialTrackConfig:
    return SocialTrackConfig(**{**dict(vackf=False, gmcs=False, stmp=False, frame_shift=True,
                                       frame_shift_min_iou=0.05), **over})


def _run(drv: Driver, config, jumps: np.ndarray, adaptive=False):
    """Outputs (K, 5) per frame: 6 static frames, then 2 frames with box i at CENTRES[i] + jumps[i]."""
    t = drv.build(config, adaptive=adaptive)
    frames = [_rows(CENTRES)] * 6 + [_rows(CENTRES + jumps)] * 2
    return t, [drv.feed(t, f) for f in frames]


def _ids(out: np.ndarray) -> set[int]:
    return {int(i) for i in out[:, 4]}


@pytest.mark.parametrize("host", HOSTS)
def test_a_camera_jerk_keeps_every_id_with_frame_shift_and_loses_them_without(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    jumps = np.tile([JUMP, 0.0], (len(CENTRES), 1))
    on, outs_on = _run(drv, _cfg(), jumps)
    off, outs_off = _run(drv, _cfg(frame_shift=False), jumps)
    before = _ids(outs_on[5])
    assert len(before) == 8 and len(_ids(outs_off[5])) == 8  # (official: ids from a process-global counter)
    assert _ids(outs_on[7]) == before, "frame_shift must keep the ids through the jerk"
    np.testing.assert_allclose(np.sort(outs_on[7][:, 0]), np.sort(CENTRES[:, 0] + JUMP - W / 2), atol=1e-3)
    assert on.socialtrack.stats["frame_shift"] >= 1
    assert not (_ids(outs_off[7]) & _ids(outs_off[5])), "without frame_shift the host loses the 8 tracks"
    assert "frame_shift" not in off.socialtrack.stats


@pytest.mark.parametrize("host", HOSTS)
def test_incoherent_jumps_close_the_gates_and_change_nothing(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    rng = np.random.default_rng(3)
    ang = rng.uniform(0, 2 * np.pi, len(CENTRES))
    jumps = 30.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    on, outs_on = _run(drv, _cfg(), jumps)
    _, outs_off = _run(drv, _cfg(frame_shift=False), jumps)
    assert on.socialtrack.stats["frame_shift"] == 0
    for a, b in zip(_relabelled(outs_on), _relabelled(outs_off)):
        np.testing.assert_array_equal(a, b)


def _relabelled(outs: list[np.ndarray]) -> list[np.ndarray]:
    """Rows sorted by box, ids renumbered by first appearance (the official hosts count ids process-wide)."""
    first: dict[int, int] = {}
    res = []
    for out in outs:
        out = out[np.lexsort(out[:, :4].T[::-1])].copy()
        for row in out:
            row[4] = first.setdefault(int(row[4]), len(first))
        res.append(out)
    return res


def test_plus_has_no_frame_shift_on_a_camera_motion_host_and_a_config_of_ones_own_keeps_it():
    drv = Driver("boxmot-botsort")
    warps = np.tile(np.eye(2, 3), (10, 1, 1))
    assert drv.build("plus", warps=warps).socialtrack.config.frame_shift is False  # PRESET_TABLE: host motion
    assert drv.build(_cfg(), warps=warps).socialtrack.config.frame_shift is True  # no preset: as given
    assert drv.build("plus").socialtrack.config.frame_shift is True  # no camera-motion source


def test_trackers_botsort_with_cmc_refuses_frame_shift_but_takes_plus():
    """trackers' BoT-SORT applies its CMC after the predict, where the frame shift runs: refused with CMC."""
    pytest.importorskip("trackers")
    from trackers import BoTSORTTracker

    from socialtrack_plugins.adapters import trackers as ad

    tracker = BoTSORTTracker(enable_cmc=True)
    with pytest.raises(ValueError, match="frame_shift"):
        ad.patch(tracker, config=_cfg())
    assert not ad.is_patched(tracker)
    ad.patch(tracker, config="plus")
    assert tracker.socialtrack.config.frame_shift is False


def test_trackers_tentative_tracks_do_not_vote():
    """On trackers' ByteTrackTracker only confirmed tracks (with a tracker id) vote, as the other hosts' Tracked
    tracks do: with a confirmation longer than the scene, no track votes and the jerk is not compensated."""
    pytest.importorskip("trackers")
    from trackers import ByteTrackTracker

    from socialtrack_plugins.adapters import trackers as ad

    drv = Driver("trackers-bytetrack")
    jumps = np.tile([JUMP, 0.0], (len(CENTRES), 1))
    frames = [_rows(CENTRES)] * 6 + [_rows(CENTRES + jumps)] * 2
    counts = {}
    for confirm in (3, 20):
        t = ad.patch(ByteTrackTracker(minimum_consecutive_frames=confirm), config=_cfg())
        for f in frames:
            drv.feed(t, f)
        counts[confirm] = t.socialtrack.stats["frame_shift"]
    assert counts[3] >= 1 and counts[20] == 0


def test_shift_pool_moves_each_centre_by_the_shift_and_nothing_else():
    """``shift_pool`` (every adapter's frame shift): each track's centre moves by the shift, and nothing else of the
    state changes."""
    from types import SimpleNamespace

    from socialtrack_plugins.adapters._common import SocialTrackState

    state = SocialTrackState(config=_cfg(), mode="linear", host="test")
    rng = np.random.default_rng(3)
    tracks = [SimpleNamespace(mean=np.array([*c, 0.5, H, *rng.normal(0, 2, 4), 0.0])) for c in CENTRES]
    before = np.array([t.mean for t in tracks])
    boxes = _rows(CENTRES)[:, :4]
    dets = _rows(CENTRES + [JUMP / 3, -5.0])[:, :4]  # a shift the boxes still overlap (IoU ~0.6)
    shift = state.shift_pool(tracks, boxes, np.ones(len(tracks), bool), dets)
    assert shift is not None and np.allclose(shift, [JUMP / 3, -5.0])
    after = np.array([t.mean for t in tracks])
    expect = before.copy()
    expect[:, 0:2] += shift
    np.testing.assert_allclose(after, expect, rtol=0, atol=1e-12)


PAN_SPEEDS = [10.0, 20.0, 30.0, 40.0, 45.0, 45.0, 45.0]
"""Pixels per frame of a camera pan that speeds up: from 40 px / frame on, a box's IoU with its position one frame
earlier is 0 (a box is 40 px wide), below every host's gate."""


@pytest.mark.parametrize("host", HOSTS)
def test_a_pan_keeps_every_id_with_the_frame_shift(host, official_modules, tmp_path):
    """The shift moves positions only, so every frame of a pan has to be found anew; at 40 px / frame and more a
    search from zero finds no pair (tests/social/test_frame_shift.py), while the search from the previous frame's
    shift finds one in every pan frame and carries all 8 ids through."""
    drv = Driver(host, official_modules, tmp_path)
    offsets = np.cumsum(PAN_SPEEDS)
    frames = [_rows(CENTRES)] * 6 + [_rows(CENTRES + [u, 0.0]) for u in offsets]
    t = drv.build(_cfg(), adaptive=False)
    outs = [drv.feed(t, f) for f in frames]
    assert t.socialtrack.stats["frame_shift"] == len(PAN_SPEEDS)
    before = _ids(outs[5])
    assert len(before) == 8
    assert _ids(outs[-1]) == before, "the shift from the previous frame's must carry the ids through the pan"
    np.testing.assert_allclose(np.sort(outs[-1][:, 0]), np.sort(CENTRES[:, 0] + offsets[-1] - W / 2), atol=1e-3)
