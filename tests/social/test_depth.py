"""social/depth.py: pseudo-depth levels, the depth cascade and the imposed matching, against hand-worked cases and
the host's own assignment."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.depth import cascade_matching, depth_levels, impose_matching


def _solve(cost, thresh):
    """The host's assignment (boxmot's ``linear_assignment``, lapjv under a cost limit)."""
    from boxmot.trackers.common.association.matching import linear_assignment

    return linear_assignment(np.asarray(cost, dtype=np.float64), thresh)


def test_levels_split_the_bottoms_range_into_equal_intervals_nearest_first():
    # range [100, 400], 3 levels of 100 px: level 0 holds the largest bottoms (nearest)
    y = [400, 399, 301, 299, 200, 150, 100]
    assert depth_levels(y, 3).tolist() == [0, 0, 0, 1, 2, 2, 2]
    assert depth_levels(y, 1).tolist() == [0] * 7
    assert depth_levels([250, 250], 4).tolist() == [0, 0]  # one bottom: one level
    assert depth_levels([], 4).shape == (0,)
    with pytest.raises(ValueError, match="levels"):
        depth_levels(y, 0)
    with pytest.raises(ValueError, match="finite"):
        depth_levels([1.0, np.nan], 2)


def test_the_cascade_matches_the_near_level_first_and_carries_the_rest():
    pytest.importorskip("boxmot")
    # track 0 near, track 1 far; detection 0 near, detection 1 far. The global assignment prefers
    # (0 -> 1, 1 -> 0) (sum 0.3 against 0.8); the cascade matches the near pair first.
    cost = np.array([[0.40, 0.10],
                     [0.20, 0.40]])
    m = cascade_matching(cost, [0, 1], [0, 1], 2, 0.5, _solve)
    assert sorted(map(tuple, m.tolist())) == [(0, 0), (1, 1)]
    glob = np.asarray(_solve(cost, 0.5)[0]).tolist()
    assert sorted(map(tuple, glob)) == [(0, 1), (1, 0)]
    # one level: the host's assignment
    one = cascade_matching(cost, [0, 0], [0, 0], 1, 0.5, _solve)
    assert sorted(map(tuple, one.tolist())) == [(0, 1), (1, 0)]
    # a near track with no near detection waits: it is matched at the far level with what is left
    m = cascade_matching(cost, [0, 1], [1, 1], 2, 0.5, _solve)
    assert sorted(map(tuple, m.tolist())) == [(0, 1), (1, 0)]
    # the gate holds in every level: under 0.3 the near pair (0.40) is refused, and both are carried to the far
    # level, where the two pairs under the gate are taken
    m = cascade_matching(cost, [0, 1], [0, 1], 2, 0.3, _solve)
    assert sorted(map(tuple, m.tolist())) == [(0, 1), (1, 0)]
    with pytest.raises(ValueError, match="cost must be"):
        cascade_matching(cost, [0], [0, 1], 2, 0.5, _solve)


def test_an_imposed_matching_is_what_the_host_assignment_takes():
    pytest.importorskip("boxmot")
    rng = np.random.default_rng(4)
    for _ in range(50):
        cost = rng.uniform(0, 1, (6, 5))
        levels_t, levels_d = rng.integers(0, 3, 6), rng.integers(0, 3, 5)
        m = cascade_matching(cost, levels_t, levels_d, 3, 0.5, _solve)
        got = np.asarray(_solve(impose_matching(cost, m, 0.5), 0.5)[0]).reshape(-1, 2)
        assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, m.tolist()))


def test_impose_matching_refuses_pairs_that_share_a_row_or_lie_outside_the_gate():
    cost = np.array([[0.1, 0.2], [0.3, 0.9]])
    with pytest.raises(ValueError, match="disjoint"):
        impose_matching(cost, [[0, 0], [0, 1]], 0.5)
    with pytest.raises(ValueError, match="within the gate"):
        impose_matching(cost, [[1, 1]], 0.5)
    out = impose_matching(cost, [[1, 0]], 0.5)
    assert out[1, 0] == 0.3 and (np.delete(out.ravel(), 2) == 1.5).all()
