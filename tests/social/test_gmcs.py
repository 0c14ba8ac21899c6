"""GMCS (paper Eq. 7-9): hand-worked cases, degenerate cases, and a scalar reference implementation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from socialtrack_plugins.social.gmcs import GMCS, cosine_with_standing, group_motion_compensation


def _low(pos, vel, w, prev_pos, prev_vel):
    return dict(
        low_pos=np.atleast_2d(np.asarray(pos, float)),
        low_vel=np.atleast_2d(np.asarray(vel, float)),
        low_width=np.atleast_1d(np.asarray(w, float)),
        low_prev_pos=np.atleast_2d(np.asarray(prev_pos, float)),
        low_prev_vel=np.atleast_2d(np.asarray(prev_vel, float)),
    )


def test_hand_worked_scene_two_neighbours_one_opposite_one_far():
    # Low track T: centre (100, 100), velocity (2, 0), width 20; previous frame (98, 100), (2, 0).
    low = _low([[100, 100], [300, 300]], [[2, 0], [0, -3]], [20, 10], [[98, 100], [300, 303]], [[2, 0], [0, -3]])
    # Matched tracks:
    #  A at (110, 100), v (3, 0), previous v (2, 0):
    #     D = 10/20 = 0.5; cos = 1 -> V = 1; S = 1/(0.5*1) = 2
    #     T_p,A = (98,100) + ((2,0) - (2,0)) + (3,0) = (101, 100)
    #  B at (100, 125), v (3, 4), previous v (3, 3):
    #     D = 25/20 = 1.25; cos = (2*3 + 0*4)/(2*5) = 0.6 -> V = 1.4; S = 1/(1.25*1.4) = 1/1.75 = 4/7 > 0.5
    #     T_p,B = (98,100) + ((2,0) - (3,3)) + (3,4) = (100, 101)
    #  C at (95, 100), v (-2, 0): cos = -1 -> V = 3 >= 2 -> S = -inf (moving apart)
    #  D at (200, 100), v (2, 0): D = 100/20 = 5, V = 1 -> S = 0.2 < 0.5 (too far)
    high_pos = [[110, 100], [100, 125], [95, 100], [200, 100]]
    high_vel = [[3, 0], [3, 4], [-2, 0], [2, 0]]
    high_prev = [[2, 0], [3, 3], [-2, 0], [2, 0]]
    res = group_motion_compensation(**low, high_pos=high_pos, high_vel=high_vel, high_prev_vel=high_prev, threshold=0.5, min_speed=0.5)

    np.testing.assert_allclose(res.similarity[0, [0, 1, 3]], [2.0, 4 / 7, 0.2], rtol=1e-12)
    assert res.similarity[0, 2] == -np.inf
    np.testing.assert_array_equal(res.neighbours[0], [True, True, False, False])
    # T^c = (2 * (101, 100) + 4/7 * (100, 101)) / (2 + 4/7) = (1814/18, 1804/18)
    np.testing.assert_allclose(res.centres[0], [1814 / 18, 1804 / 18], rtol=1e-12)
    assert res.has_neighbour[0]

    # Second low track moves up (0, -3) at (300, 300), width 10: A is 200.25 px away (D ~ 20, S ~ 0.05),
    # every velocity is perpendicular (cos 0 -> V = 2 -> -inf) or at most cos(0,-3 ; 3,4) = -0.8 -> excluded.
    assert not res.has_neighbour[1]
    assert np.all(np.isnan(res.centres[1]))
    assert np.all(~res.neighbours[1])


def test_single_neighbour_centre_is_its_compensated_position():
    # One neighbour: T^c = T_p,1 = prev_pos + prev_vel - prev_vel_H + vel_H exactly, whatever S is.
    # prev (50, 60) + (1, -1) - (0.5, 0.5) + (2.5, 0.5) = (53, 59)
    low = _low([51, 59], [1, -1], 8, [50, 60], [1, -1])
    res = group_motion_compensation(**low, high_pos=[[54, 59]], high_vel=[[2.5, 0.5]], high_prev_vel=[[0.5, 0.5]], threshold=0.1)
    # D = 3/8 = 0.375; cos((1,-1),(2.5,0.5)) = (2.5-0.5)/(sqrt2*sqrt6.5) = 2/3.6056 = 0.5547 -> V = 1.4453
    cos = 2.0 / (math.sqrt(2) * math.sqrt(6.5))
    assert res.similarity[0, 0] == pytest.approx(1 / (0.375 * (2 - cos)), rel=1e-12)
    np.testing.assert_allclose(res.centres[0], [53, 59], rtol=0, atol=1e-12)


def test_threshold_is_strict():
    # D = 1, V = 1 -> S = 1 exactly; threshold 1 -> not a neighbour, threshold 0.999 -> neighbour
    low = _low([0, 0], [1, 0], 10, [-1, 0], [1, 0])
    kw = dict(high_pos=[[10, 0]], high_vel=[[1, 0]], high_prev_vel=[[1, 0]])
    assert group_motion_compensation(**low, **kw, threshold=1.0).similarity[0, 0] == 1.0
    assert not group_motion_compensation(**low, **kw, threshold=1.0).has_neighbour[0]
    assert group_motion_compensation(**low, **kw, threshold=0.999).has_neighbour[0]


def test_perpendicular_is_excluded_by_eq8():
    # cos = 0 -> V_sim = 2 -> S = -inf even when the tracks touch and the threshold is negative
    low = _low([0, 0], [0, 2], 10, [0, -2], [0, 2])
    res = group_motion_compensation(**low, high_pos=[[1, 0]], high_vel=[[3, 0]], high_prev_vel=[[3, 0]], threshold=-1e9)
    assert res.similarity[0, 0] == -np.inf and not res.has_neighbour[0]
    # slightly towards each other's direction (cos > 0) -> finite, positive S
    res = group_motion_compensation(**low, high_pos=[[1, 0]], high_vel=[[3, 0.01]], high_prev_vel=[[3, 0]], threshold=-1e9)
    assert 0 < res.similarity[0, 0] < np.inf and res.has_neighbour[0]


def test_standing_tracks_are_alike_and_standing_vs_moving_are_not():
    # low standing (speed 0.1 < 0.5); high 0 standing (0.2), high 1 moving (3, 0)
    low = _low([0, 0], [0.1, 0], 10, [0, 0], [0.1, 0])
    res = group_motion_compensation(
        **low, high_pos=[[5, 0], [5, 0]], high_vel=[[0, 0.2], [3, 0]], high_prev_vel=[[0, 0.2], [3, 0]],
        threshold=0.5, min_speed=0.5,
    )
    # standing pair: cos := 1 -> V = 1, D = 0.5 -> S = 2 (although the raw vectors are perpendicular)
    assert res.similarity[0, 0] == pytest.approx(2.0)
    # standing vs moving: cos := 0 -> V = 2 -> -inf
    assert res.similarity[0, 1] == -np.inf
    np.testing.assert_array_equal(res.neighbours[0], [True, False])
    # T^c = (0,0) + ((0.1,0) - (0,0.2)) + (0,0.2) = (0.1, 0)
    np.testing.assert_allclose(res.centres[0], [0.1, 0.0], atol=1e-12)


def test_exact_zero_velocity_with_min_speed_zero():
    # min_speed = 0 still treats an exact zero vector as standing (its direction is undefined), no NaN
    cos = cosine_with_standing(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [2.0, 0.0]]), 0.0)
    np.testing.assert_array_equal(cos, [[1.0, 0.0], [0.0, 1.0]])


def test_coincident_centres_are_floored_not_infinite():
    # D_sim = 0 -> floored at min_distance = 0.01 -> S = 1/(0.01 * 1) = 100; the co-located neighbour dominates
    low = _low([0, 0], [1, 0], 10, [-1, 0], [1, 0])
    res = group_motion_compensation(
        **low, high_pos=[[0, 0], [10, 0]], high_vel=[[2, 0], [1, 0]], high_prev_vel=[[1, 0], [1, 0]],
        threshold=0.5, min_distance=0.01,
    )
    np.testing.assert_allclose(res.similarity[0], [100.0, 1.0])
    # T_p,0 = (-1,0)+(1,0)-(1,0)+(2,0) = (1,0); T_p,1 = (0,0); T^c = (100*1 + 1*0)/101
    np.testing.assert_allclose(res.centres[0], [100 / 101, 0.0], rtol=1e-12)
    assert np.all(np.isfinite(res.similarity))


def test_no_matched_tracks_and_no_low_tracks():
    low = _low([[0, 0], [5, 5]], [[1, 0], [1, 0]], [10, 10], [[0, 0], [5, 5]], [[1, 0], [1, 0]])
    res = group_motion_compensation(**low, high_pos=np.zeros((0, 2)), high_vel=np.zeros((0, 2)), high_prev_vel=np.zeros((0, 2)))
    assert res.centres.shape == (2, 2) and np.all(np.isnan(res.centres))
    assert res.similarity.shape == (2, 0) and res.neighbours.shape == (2, 0)
    assert not res.has_neighbour.any()
    z = np.zeros((0, 2))
    res = group_motion_compensation(z, z, np.zeros(0), z, z, [[0, 0]], [[1, 0]], [[1, 0]])
    assert res.centres.shape == (0, 2) and res.similarity.shape == (0, 1)


@pytest.mark.parametrize(
    "change, word",
    [
        ({"low_width": [0.0]}, "low_width"),
        ({"low_pos": [[np.nan, 0.0]]}, "low_pos"),
        ({"low_vel": [[1.0, 0.0], [1.0, 0.0]]}, "low_vel"),
        ({"high_prev_vel": [[1.0, 0.0], [0.0, 1.0]]}, "high_prev_vel"),
        ({"high_vel": [[1.0, 0.0, 0.0]]}, "high_vel"),
        ({"threshold": float("nan")}, "threshold"),
        ({"min_distance": 0.0}, "min_distance"),
        ({"min_speed": -1.0}, "min_speed"),
    ],
)
def test_bad_input_names_the_argument(change, word):
    kw = dict(**_low([0, 0], [1, 0], 10, [0, 0], [1, 0]), high_pos=[[1, 0]], high_vel=[[1, 0]], high_prev_vel=[[1, 0]])
    kw.update(change)
    with pytest.raises(ValueError, match=word):
        group_motion_compensation(**kw)


def _reference(low_pos, low_vel, low_width, low_prev_pos, low_prev_vel, high_pos, high_vel, high_prev_vel,
               threshold, min_speed, min_distance):
    """Scalar loop transcription of Eq. 7-9 with the documented degenerate rules."""
    n, m = len(low_pos), len(high_pos)
    S = np.full((n, m), -np.inf)
    out = np.full((n, 2), np.nan)
    for i in range(n):
        num = np.zeros(2)
        den = 0.0
        for j in range(m):
            d = max(math.dist(low_pos[i], high_pos[j]) / low_width[i], min_distance)
            a, b = low_vel[i], high_vel[j]
            na, nb = math.hypot(*a), math.hypot(*b)
            sa, sb = na < min_speed or na == 0, nb < min_speed or nb == 0
            if sa and sb:
                c = 1.0
            elif sa or sb:
                c = 0.0
            else:
                c = max(-1.0, min(1.0, (a[0] * b[0] + a[1] * b[1]) / (na * nb)))
            v = 2 - c
            S[i, j] = -math.inf if v >= 2 else 1 / (d * v)
            if S[i, j] > threshold:
                tp = low_prev_pos[i] + (low_prev_vel[i] - high_prev_vel[j]) + high_vel[j]
                num += S[i, j] * tp
                den += S[i, j]
        if den > 0:
            out[i] = num / den
    return S, out


def test_vectorised_matches_scalar_reference_on_random_scenes():
    rng = np.random.default_rng(7)
    for _ in range(20):
        n, m = rng.integers(0, 9), rng.integers(0, 12)
        args = dict(
            low_pos=rng.uniform(0, 200, (n, 2)), low_vel=rng.normal(0, 2, (n, 2)), low_width=rng.uniform(5, 60, n),
            low_prev_pos=rng.uniform(0, 200, (n, 2)), low_prev_vel=rng.normal(0, 2, (n, 2)),
            high_pos=rng.uniform(0, 200, (m, 2)), high_vel=rng.normal(0, 2, (m, 2)),
            high_prev_vel=rng.normal(0, 2, (m, 2)),
        )
        args["low_vel"][rng.random(n) < 0.2] = 0.0  # some standing tracks
        kw = dict(threshold=0.3, min_speed=0.5, min_distance=0.01)
        res = group_motion_compensation(**args, **kw)
        S, centres = _reference(**args, **kw)
        np.testing.assert_allclose(res.similarity, S, rtol=1e-12)
        np.testing.assert_allclose(res.centres, centres, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(res.has_neighbour, ~np.isnan(centres[:, 0]))


def test_gmcs_is_a_deprecated_alias():
    low = dict(low_pos=[[0.0, 0.0]], low_vel=[[1.0, 0.0]], low_width=[10.0], low_prev_pos=[[-1.0, 0.0]],
               low_prev_vel=[[1.0, 0.0]])
    kw = dict(high_pos=[[5.0, 0.0]], high_vel=[[2.0, 0.0]], high_prev_vel=[[1.0, 0.0]], threshold=0.5)
    with pytest.warns(DeprecationWarning, match="group_motion_compensation"):
        old = GMCS(**low, **kw)
    new = group_motion_compensation(**low, **kw)
    for a, b in zip(old, new):
        np.testing.assert_array_equal(a, b)
