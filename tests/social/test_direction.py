"""social/direction.py: the direction-consistency bonus and its memory, against hand-computed cases."""
from __future__ import annotations

import math

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.direction import DirectionMemory, apply_bonus, direction_bonus


def _walk(mem: DirectionMemory, frames, centres, observed=None):
    for k, f in enumerate(frames):
        obs = [True] * len(centres[k]) if observed is None else observed[k]
        mem.record(list(range(len(centres[k]))), f, centres[k], [50.0] * len(centres[k]), obs)


def test_direction_is_from_the_observation_delta_t_before_the_last_one_and_the_anchor_t_minus_delta_t():
    mem = DirectionMemory(delta_t=3)
    # track 0: x = 10, 12, 14, 16, 18 at frames 1..5, y fixed; the last direction is (16 - ...): from frame 2 (x 12)
    # to frame 5 (x 18), pointing +x. Its anchor at frame 6 is the observation of frame 3 (x 14).
    _walk(mem, range(1, 6), [np.array([[10.0 + 2 * k, 5.0]]) for k in range(5)])
    u, anchors, valid = mem.query([0], 6)
    assert valid.tolist() == [True]
    np.testing.assert_allclose(u, [[1.0, 0.0]])
    np.testing.assert_allclose(anchors, [[14.0, 5.0]])


def test_a_lost_track_keeps_its_direction_and_anchors_at_its_last_observation():
    mem = DirectionMemory(delta_t=3)
    obs = [[True], [True], [False], [False], [False], [False]]
    _walk(mem, range(1, 7), [np.array([[0.0, 3.0 * k]]) for k in range(6)], obs)
    u, anchors, valid = mem.query([0], 7)
    assert valid.tolist() == [True]
    np.testing.assert_allclose(u, [[0.0, 1.0]])
    np.testing.assert_allclose(anchors, [[0.0, 3.0]])  # frame 2's observation (frames 4..6 unobserved)


def test_no_direction_for_one_observation_a_static_track_or_one_below_min_speed():
    mem = DirectionMemory(delta_t=3, min_speed=0.05)  # 0.05 box heights (50 px) = 2.5 px / frame
    _walk(mem, [1], [np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])])
    assert not mem.query([0, 1, 2, 9], 2)[2].any()  # one observation each; 9 unknown
    _walk(mem, [2, 3], [np.array([[0.0, 0.0], [2.0, 0.0], [3.0, 0.0]]),
                        np.array([[0.0, 0.0], [4.0, 0.0], [6.0, 0.0]])])
    u, _, valid = mem.query([0, 1, 2], 4)
    assert valid.tolist() == [False, False, True]  # static; 2 px / frame < 2.5; 3 px / frame
    np.testing.assert_allclose(u[2], [1.0, 0.0])


def test_bonus_is_half_weight_times_score_ahead_minus_behind_and_zero_across():
    u, anchors, valid = np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]]), np.array([True])
    dets = np.array([[10.0, 0.0], [-10.0, 0.0], [0.0, 7.0], [10.0, 10.0], [0.0, 0.0]])
    b = direction_bonus(u, anchors, valid, dets, np.array([1.0, 0.5, 1.0, 1.0, 1.0]), 0.4)
    np.testing.assert_allclose(b[0], [0.2, -0.1, 0.0, 0.4 * (math.pi / 2 - math.pi / 4) / math.pi, 0.0],
                               atol=1e-12)
    assert not direction_bonus(u, anchors, np.array([False]), dets, np.ones(5), 0.4).any()


def test_apply_bonus_keeps_the_hosts_gate_both_ways():
    cost = np.array([[0.10, 0.79, 0.85]])
    out = apply_bonus(cost, np.array([[0.2, -0.2, 0.3]]), thresh=0.8)
    np.testing.assert_allclose(out, [[-0.10, 0.80, 0.85]])  # a penalty cannot push past the gate, nor a bonus in
    with pytest.raises(ValueError, match="one shape"):
        apply_bonus(cost, np.zeros((2, 3)), 0.8)


def test_camera_motion_moves_the_anchors_and_turns_the_direction():
    mem = DirectionMemory(delta_t=1)
    _walk(mem, [1, 2], [np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]])])
    rot = np.array([[0.0, -1.0, 5.0], [1.0, 0.0, 0.0]])  # a quarter turn, then 5 px along x
    mem.apply_camera_motion(rot)
    u, anchors, valid = mem.query([0], 3)
    np.testing.assert_allclose(u, [[0.0, 1.0]], atol=1e-12)
    np.testing.assert_allclose(anchors, [[5.0, 1.0]], atol=1e-12)
    with pytest.raises(ValueError, match="affine"):
        mem.apply_camera_motion(np.eye(3))


def test_bad_input_is_refused_by_name():
    mem = DirectionMemory()
    with pytest.raises(ValueError, match="one row per track"):
        mem.record([1, 2], 1, np.zeros((1, 2)), [1.0], [True])
    with pytest.raises(ValueError, match="finite"):
        mem.record([1], 1, np.array([[np.nan, 0.0]]), [1.0], [True])
    with pytest.raises(ValueError, match="delta_t"):
        DirectionMemory(delta_t=0)
    for bad in (dict(direction_weight=-0.1), dict(direction_weight=3.0), dict(direction_delta_t=0),
                dict(direction_min_speed=-1.0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            SocialTrackConfig(**bad)


def test_ids_that_are_no_longer_live_are_dropped():
    mem = DirectionMemory()
    for f in range(1, 200):  # a new id every frame, one live at a time
        mem.record([f], f, np.array([[float(f), 0.0]]), [10.0], [True])
    assert len(mem) <= 2 * 1 + 64 + 1
