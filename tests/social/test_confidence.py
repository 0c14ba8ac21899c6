"""``social.confidence``: the expected score of a track and the cost term, against hand-computed values."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.confidence import ConfidenceMemory, confidence_bonus


def test_linear_carries_the_last_change_one_step_and_clips():
    m = ConfidenceMemory()
    m.record([1, 2, 3], [0.9, 0.3, 0.5], [True, True, True])
    exp, known = m.query([1, 2, 3, 4])
    np.testing.assert_array_equal(known, [True, True, True, False])
    np.testing.assert_allclose(exp, [0.9, 0.3, 0.5, 0.0])  # one score known: the last one
    m.record([1, 2, 3], [0.7, 0.8, 0.0], [True, True, False])  # 3 missed: its scores stay
    exp, _ = m.query([1, 2, 3])
    np.testing.assert_allclose(exp, [0.5, 1.0, 0.5])  # 2 * 0.7 - 0.9; 2 * 0.8 - 0.3 = 1.3 clipped
    m.record([1], [0.1], [True])
    np.testing.assert_allclose(m.query([1])[0], [0.0])  # 2 * 0.1 - 0.7 < 0: clipped


def test_bonus_is_minus_weight_times_the_score_gap_and_zero_for_unknown_tracks():
    b = confidence_bonus(np.array([0.6, 0.0]), np.array([True, False]), np.array([0.9, 0.5, 0.6]), 0.5)
    np.testing.assert_allclose(b, [[-0.15, -0.05, 0.0], [0.0, 0.0, 0.0]])


def test_bad_input_is_refused_by_name():
    m = ConfidenceMemory()
    with pytest.raises(ValueError, match="score must be in"):
        m.record([1], [float("nan")], [True])
    with pytest.raises(ValueError, match="score must be in"):
        m.record([1], [1.5], [True])
    with pytest.raises(ValueError, match="one row per track"):
        m.record([1, 2], [0.5], [True, True])
    assert len(m) == 0  # nothing was stored by a refused call
    with pytest.raises(ValueError, match=r"got 2\.0 \(id 9\)"):
        m.record([8, 9], [0.5, 2.0], [True, True])
    assert len(m) == 0  # not even the valid row before the bad one
    m.record([1], [float("nan")], [False])  # an unobserved track's score is not read
    with pytest.raises(ValueError, match="det_scores must be finite"):
        confidence_bonus(np.zeros(1), np.ones(1, bool), np.array([np.nan]), 0.3)


def test_ids_no_longer_live_are_dropped():
    m = ConfidenceMemory()
    m.record(list(range(200)), np.full(200, 0.5), np.ones(200, bool))
    m.record([0, 1], [0.5, 0.5], [True, True])  # 200 held > 2 * 2 + 64: the 198 others go
    assert len(m) == 2 and m.query([5])[1].tolist() == [False]


@pytest.mark.parametrize("field, value", [("confidence_weight", -0.1), ("confidence_weight", 1.5),
                                          ("confidence_weight", float("nan"))])
def test_config_refuses_out_of_range_values(field, value):
    with pytest.raises(ValueError, match=field):
        SocialTrackConfig(**{field: value})
