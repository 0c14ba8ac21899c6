"""social/cost.py: the bonus subtracted inside the host's gate (the Mahalanobis and confidence terms use it)."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.cost import apply_bonus


def test_apply_bonus_keeps_the_hosts_gate_both_ways():
    cost = np.array([[0.10, 0.79, 0.85]])
    out = apply_bonus(cost, np.array([[0.2, -0.2, 0.3]]), thresh=0.8)
    np.testing.assert_allclose(out, [[-0.10, 0.80, 0.85]])  # a penalty cannot push past the gate, nor a bonus in
    with pytest.raises(ValueError, match="one shape"):
        apply_bonus(cost, np.zeros((2, 3)), 0.8)


# ---- height_iou (Hybrid-SORT's height IoU) ------------------------------------------------------------------------
def test_height_iou_of_identical_boxes_is_one():
    from socialtrack_plugins.social.cost import height_iou

    boxes = np.array([[10.0, 20.0, 40.0, 100.0], [200.0, 5.0, 260.0, 65.0]])
    out = height_iou(boxes, boxes)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(np.diag(out), 1.0)


def test_height_iou_of_vertically_disjoint_or_touching_boxes_is_zero():
    from socialtrack_plugins.social.cost import height_iou

    a = np.array([[0.0, 0.0, 10.0, 50.0]])
    b = np.array([[0.0, 60.0, 10.0, 90.0], [0.0, 50.0, 10.0, 80.0]])  # disjoint; touching at y = 50
    np.testing.assert_array_equal(height_iou(a, b), [[0.0, 0.0]])


def test_height_iou_partial_overlap_by_hand_ignores_x():
    """[0, 100] and [50, 170]: overlap 50, union 170 -> 5 / 17, whatever the boxes' x; [20, 60] inside [0, 100]:
    40 / 100."""
    from socialtrack_plugins.social.cost import height_iou

    a = np.array([[0.0, 0.0, 30.0, 100.0]])
    b = np.array([[500.0, 50.0, 540.0, 170.0], [-9.0, 20.0, 1.0, 60.0]])
    np.testing.assert_allclose(height_iou(a, b), [[5.0 / 17.0, 0.4]])
    np.testing.assert_allclose(height_iou(b, a), [[5.0 / 17.0], [0.4]])


def test_height_iou_shapes_and_degenerate_boxes():
    from socialtrack_plugins.social.cost import height_iou

    assert height_iou(np.zeros((0, 4)), np.zeros((3, 4))).shape == (0, 3)
    assert height_iou(np.zeros((2, 4)), np.zeros((0, 4))).shape == (2, 0)
    flat = np.array([[0.0, 5.0, 10.0, 5.0]])  # zero height on both sides: union 0 -> 0, not NaN
    assert height_iou(flat, flat)[0, 0] == 0.0
