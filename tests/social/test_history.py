"""TrackHistory: continuity, observed runs, ring wrap-around, pruning, vectorised extraction."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.history import TrackHistory


def _rec(h, ids, frame, observed, base=0.0):
    ids = np.asarray(ids)
    c = np.stack([ids * 100.0 + frame + base, ids * 10.0 - frame], axis=1)  # encodes (id, frame)
    s = np.stack([ids + 10.0, ids + 20.0], axis=1)
    v = np.stack([np.full(ids.size, float(frame)), -ids.astype(float)], axis=1)
    h.record(ids, frame, c, s, v, np.broadcast_to(observed, ids.shape))


def test_capacity_must_hold_nine_frames():
    with pytest.raises(ValueError, match="capacity"):
        TrackHistory(capacity=8)


def test_consecutive_observed_frames_give_a_complete_window():
    h = TrackHistory(capacity=9)
    for f in range(1, 11):
        _rec(h, [3], f, True)
    w = h.window([3], 11, 8)
    assert w.complete[0] and w.observed.all()
    np.testing.assert_array_equal(w.centres[0, :, 0], 300.0 + np.arange(3, 11))  # frames 3..10, oldest first
    np.testing.assert_array_equal(w.centres[0, :, 1], 30.0 - np.arange(3, 11))
    assert h.observed_run([3], 11)[0] == 10
    assert h.missed([3], 11)[0] == 1
    e = h.at([3], 10)
    assert e.valid[0] and e.observed[0]
    np.testing.assert_array_equal(e.velocities[0], [10.0, -3.0])
    np.testing.assert_array_equal(e.sizes[0], [13.0, 23.0])


def test_a_frame_gap_breaks_continuity():
    h = TrackHistory()
    for f in [1, 2, 3, 4, 6, 7, 8, 9, 10, 11, 12]:  # frame 5 never recorded
        _rec(h, [1], f, True)
    w = h.window([1], 13, 8)  # frames 5..12
    assert not w.complete[0]
    np.testing.assert_array_equal(w.present[0], [False] + [True] * 7)
    assert np.isnan(w.centres[0, 0]).all()
    assert h.observed_run([1], 13)[0] == 7  # the run restarted at frame 6
    # querying a frame whose previous frame was not recorded -> run 0 (the history does not reach `frame - 1`)
    assert h.observed_run([1], 14)[0] == 0 and not h.window([1], 14, 8).complete[0]
    _rec(h, [1], 13, True)
    assert h.window([1], 14, 8).complete[0]  # frames 6..13
    assert h.observed_run([1], 14)[0] == 8


def test_window_query_for_frame_after_last_needs_last_frame_recorded():
    h = TrackHistory()
    for f in range(1, 10):
        _rec(h, [1], f, True)
    assert h.window([1], 10, 8).complete[0]
    assert not h.window([1], 11, 8).complete[0]  # frame 10 missing


def test_observed_run_survives_predicted_frames_but_not_a_gap():
    h = TrackHistory()
    for f in range(1, 9):
        _rec(h, [1, 2], f, True)  # 8 observed frames
    for f in range(9, 12):
        _rec(h, [1], f, False)  # track 1: 3 predicted / pseudo-updated frames, no gap
    _rec(h, [2], 11, False)  # track 2: frames 9, 10 never recorded (gap), then a predicted frame
    run = h.observed_run([1, 2], 12)
    np.testing.assert_array_equal(run, [8, 0])
    np.testing.assert_array_equal(h.missed([1, 2], 12), [4, 4])
    w = h.window([1], 12, 8)  # frames 4..11: 5 observed then 3 predicted
    assert w.complete[0]
    np.testing.assert_array_equal(w.observed[0], [True] * 5 + [False] * 3)


def test_interrupted_run_restarts():
    h = TrackHistory()
    for f in range(1, 8):
        _rec(h, [1], f, True)  # 7 observed
    _rec(h, [1], 8, False)
    for f in range(9, 12):
        _rec(h, [1], f, True)
    assert h.observed_run([1], 12)[0] == 3
    assert h.missed([1], 12)[0] == 1


def test_ring_wraps_and_keeps_the_latest_frames():
    h = TrackHistory(capacity=9)
    for f in range(1, 101):
        _rec(h, [7], f, f % 3 != 0)
    w = h.window([7], 101, 8)
    assert w.complete[0]
    np.testing.assert_array_equal(w.centres[0, :, 0], 700.0 + np.arange(93, 101))
    np.testing.assert_array_equal(w.observed[0], [f % 3 != 0 for f in range(93, 101)])
    assert not h.at([7], 91).valid[0]  # overwritten by frame 100 (100 % 9 == 91 % 9)
    assert h.at([7], 92).valid[0]


def test_many_tracks_are_extracted_at_once_in_query_order():
    h = TrackHistory()
    ids = np.array([40, 3, 17, 1001, 5])
    for f in range(1, 10):
        _rec(h, ids, f, True)
    q = np.array([5, 1001, 3, 999])  # 999 unknown
    w = h.window(q, 10, 8)
    np.testing.assert_array_equal(w.complete, [True, True, True, False])
    np.testing.assert_array_equal(w.centres[:3, -1, 0], q[:3] * 100.0 + 9)
    np.testing.assert_array_equal(h.observed_run(q, 10), [9, 9, 9, 0])
    assert h.missed(q, 10)[3] > 10**9
    assert 999 not in h and 1001 in h


def test_dead_tracks_are_pruned_and_memory_stays_bounded():
    h = TrackHistory(capacity=9, prune_after=5)
    rng = np.random.default_rng(0)
    next_id, live = 0, []
    for f in range(1, 2001):
        live = [i for i in live if rng.random() > 0.05]  # tracks die
        while len(live) < 30:
            live.append(next_id)
            next_id += 1
        _rec(h, live, f, rng.random(len(live)) < 0.8)
    assert next_id > 1500
    assert len(h) <= 30 + 5 * 10  # live ones plus those dead for <= prune_after frames
    assert h._ids.size <= 256  # slots are reused, not grown per id
    assert set(live) <= set(h.ids.tolist())


def test_drop_and_reset():
    h = TrackHistory()
    _rec(h, [1, 2], 1, True)
    h.drop([1, 42])
    assert 1 not in h and 2 in h
    h.reset()
    assert len(h) == 0


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(ids=[1, 1]), "twice"),
        (dict(centres=np.zeros((1, 2))), "centres"),
        (dict(observed=[True]), "observed"),
        (dict(velocities=np.full((2, 2), np.nan)), "velocities"),
        (dict(frame=1.5), "frame"),
    ],
)
def test_bad_records_raise(kwargs, word):
    h = TrackHistory()
    args = dict(ids=[1, 2], frame=1, centres=np.zeros((2, 2)), sizes=np.ones((2, 2)), velocities=np.zeros((2, 2)),
                observed=[True, False])
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        h.record(**args)


def test_recording_a_frame_twice_or_backwards_raises():
    h = TrackHistory()
    _rec(h, [1], 5, True)
    with pytest.raises(ValueError, match="not after"):
        _rec(h, [1], 5, True)
    with pytest.raises(ValueError, match="not after"):
        _rec(h, [1], 4, True)


def test_camera_motion_warps_centres_and_velocities_not_sizes():
    h = TrackHistory()
    _rec(h, [1, 2], 1, True)
    _rec(h, [1, 2], 2, False)
    before = h.at([1, 2], 1), h.at([1, 2], 2)
    warp = np.array([[1.01, -0.02, 4.0], [0.02, 1.01, -7.0]])
    h.apply_camera_motion(warp)
    for old, f in zip(before, (1, 2)):
        new = h.at([1, 2], f)
        np.testing.assert_allclose(new.centres, old.centres @ warp[:, :2].T + warp[:, 2])
        np.testing.assert_allclose(new.velocities, old.velocities @ warp[:, :2].T)
        np.testing.assert_array_equal(new.sizes, old.sizes)
        np.testing.assert_array_equal(new.observed, old.observed)
    with pytest.raises(ValueError, match="warp"):
        h.apply_camera_motion(np.full((2, 3), np.nan))
