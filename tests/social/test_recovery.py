"""social/recovery.py: the observation recovery's cost and its memory of last observed boxes, against hand-computed
values."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.recovery import ObservationMemory, recovery_cost


def test_recovery_lowers_only_the_rows_of_recoverable_tracks_to_their_last_box_cost():
    cost = np.array([[0.95, 0.30, 1.0],
                     [1.00, 0.97, 0.99]])
    iou = np.array([[0.80, 0.10, 0.0]])  # row 1's last observed box against the three detections
    scores = np.array([0.9, 0.5, 0.7])
    out, lowered = recovery_cost(cost, [1], iou, scores)
    np.testing.assert_allclose(out[0], cost[0])  # not recoverable: the host's cost
    # 1 - IoU * score: 0.28 < 1.00, 0.95 < 0.97, 1.0 > 0.99 (kept)
    np.testing.assert_allclose(out[1], [1 - 0.8 * 0.9, 1 - 0.1 * 0.5, 0.99])
    assert lowered == 2
    unfused, _ = recovery_cost(cost, [1], iou)  # a host that does not fuse the scores: 1 - IoU
    np.testing.assert_allclose(unfused[1], [0.20, 0.90, 0.99])
    assert out is not cost and cost[1, 0] == 1.0  # the caller's array is not changed


def test_leftover_mode_lowers_only_pairs_the_predictions_leave_outside_the_gate():
    # detection 0 is within the gate (0.8) of track 0's prediction; detection 1 of nobody's; track 2's prediction
    # has detection 2 within the gate
    cost = np.array([[0.20, 0.95, 0.90],
                     [0.99, 0.98, 0.97],
                     [0.96, 0.99, 0.50]])
    iou = np.array([[0.9, 0.9, 0.9],
                    [0.9, 0.9, 0.9]])  # tracks 1 and 2 recoverable
    out, lowered = recovery_cost(cost, [1, 2], iou, None, leftover=0.8)
    expect = cost.copy()
    expect[1, 1] = 0.1  # track 1 (no prediction in the gate) and detection 1 (no prediction in the gate)
    np.testing.assert_allclose(out, expect)
    assert lowered == 1
    compete, n = recovery_cost(cost, [1, 2], iou, None)
    assert n == 6 and np.allclose(compete[1:], 0.1)


def test_recovery_cost_refuses_mismatched_or_non_finite_iou():
    cost = np.ones((2, 3))
    with pytest.raises(ValueError, match="iou must be"):
        recovery_cost(cost, [0, 1], np.ones((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        recovery_cost(cost, [0], np.array([[np.nan, 0.0, 0.0]]))
    out, n = recovery_cost(cost, [], np.zeros((0, 3)))
    assert n == 0 and np.array_equal(out, cost)


def _box(cx, cy, w=40.0, h=80.0):
    return [cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]


def test_memory_keeps_the_last_detection_and_makes_a_track_recoverable_from_its_second_missed_frame():
    m = ObservationMemory()
    m.record([7, 9], 10, [_box(100, 200), _box(300, 200)], [True, True])
    m.record([7, 9], 11, [_box(110, 200), [0, 0, 0, 0]], [True, False])  # 9 missed frame 11
    rows, boxes = m.query([9, 7], 12)  # frame 12: 9 last seen at 10 (gap 2), 7 at 11 (gap 1)
    assert rows.tolist() == [0]
    np.testing.assert_allclose(boxes, [_box(300, 200)])
    rows, boxes = m.query([7, 9], 13)
    assert rows.tolist() == [0, 1]
    np.testing.assert_allclose(boxes, [_box(110, 200), _box(300, 200)])
    assert m.query([5], 13)[0].size == 0  # an id never observed


def test_memory_max_gap_and_forgetting():
    m = ObservationMemory(max_gap=3)
    m.record([1, 2], 5, [_box(0, 0), _box(50, 0)], [True, True])
    assert m.query([1, 2], 8)[0].tolist() == [0, 1]  # gap 3
    assert m.query([1, 2], 9)[0].size == 0  # gap 4 > 3
    m.record([2], 6, [[0, 0, 0, 0]], [False])  # 1 is no longer live
    assert len(m) == 1 and m.query([1, 2], 8)[0].tolist() == [1]
    m.reset()
    assert len(m) == 0


def test_memory_follows_translations_warps_and_displacements():
    m = ObservationMemory()
    m.record([1, 2], 1, [_box(100, 200), _box(300, 100, 20, 30)], [True, True])
    m.translate([5.0, -2.0])
    a = np.array([[1.01, 0.02, 3.0], [-0.01, 0.99, -4.0]])
    m.apply_camera_motion(a)
    m.displace(lambda c: 0.1 * c)
    c = np.array([[105.0, 198.0], [305.0, 98.0]]) @ a[:, :2].T + a[:, 2]
    c = c * 1.1
    _, boxes = m.query([1, 2], 5)
    np.testing.assert_allclose(boxes, [_box(*c[0]), _box(*c[1], 20, 30)])  # sizes kept
    m.apply_camera_motion(np.eye(3))  # a 3x3 affine is taken; the identity moves nothing
    np.testing.assert_allclose(m.query([1, 2], 5)[1], boxes)
    with pytest.raises(ValueError, match="projective"):
        m.apply_camera_motion(np.array([[1, 0, 0], [0, 1, 0], [1e-3, 0, 1.0]]))


def test_memory_refuses_bad_input_by_name():
    with pytest.raises(ValueError, match="max_gap"):
        ObservationMemory(max_gap=-1)
    with pytest.raises(ValueError, match="max_gap"):
        ObservationMemory(max_gap=True)
    m = ObservationMemory()
    with pytest.raises(ValueError, match="one box and one observed flag"):
        m.record([1, 2], 1, [_box(0, 0)], [True, True])
    with pytest.raises(ValueError, match="finite"):
        m.record([1], 1, [[0, np.nan, 1, 1]], [True])
    assert len(m) == 0  # nothing was stored by the refused calls
    m.record([1], 1, [[np.nan] * 4], [False])  # an unobserved row is not read
    assert len(m) == 0
