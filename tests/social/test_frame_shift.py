"""The image-free frame shift (social/frame_shift.py) on analytic cases: a known translation is recovered, the
gates close for incoherent, too few or insignificant offsets, rounds add up, bad input is refused."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.frame_shift import frame_shift, iou_matrix

W, H = 40.0, 80.0


def _boxes(centres) -> np.ndarray:
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([c[:, 0] - W / 2, c[:, 1] - H / 2, c[:, 0] + W / 2, c[:, 1] + H / 2])


def _grid(n: int = 12) -> np.ndarray:
    return np.array([[100.0 + 150.0 * (i % 6), 200.0 + 200.0 * (i // 6)] for i in range(n)])


def test_iou_matrix_against_hand_values():
    a = np.array([[0.0, 0.0, 10.0, 10.0]])
    b = np.array([[5.0, 0.0, 15.0, 10.0], [20.0, 20.0, 30.0, 30.0], [0.0, 0.0, 10.0, 10.0]])
    np.testing.assert_allclose(iou_matrix(a, b), [[50.0 / 150.0, 0.0, 1.0]])


def test_a_known_translation_is_recovered_exactly_as_the_median():
    rng = np.random.default_rng(0)
    c = _grid()
    e = np.array([9.0, -4.0]) + rng.normal(0, 0.5, (len(c), 2))
    res = frame_shift(_boxes(c), _boxes(c + e), min_iou=0.3, min_pairs=5, coherence=1.0, significance=3.0)
    assert res.applied and res.pairs == len(c)
    np.testing.assert_allclose(res.shift, np.median(e, axis=0), rtol=0, atol=1e-9)


def test_an_outlier_pair_does_not_move_the_median_far():
    c = _grid()
    e = np.tile([6.0, 0.0], (len(c), 1))
    e[3] = [-15.0, 10.0]  # one switched / badly detected pair
    res = frame_shift(_boxes(c), _boxes(c + e), coherence=1.0, significance=3.0)
    assert res.applied
    np.testing.assert_allclose(res.shift, [6.0, 0.0])


def test_incoherent_offsets_close_the_coherence_gate():
    c = _grid()
    rng = np.random.default_rng(1)
    ang = rng.uniform(0, 2 * np.pi, len(c))
    e = 8.0 * np.column_stack([np.cos(ang), np.sin(ang)])  # independent motions of one speed
    res = frame_shift(_boxes(c), _boxes(c + e), coherence=1.0, significance=0.0)
    assert not res.applied and np.array_equal(res.shift, [0.0, 0.0]) and res.pairs == len(c)


def test_zero_and_insignificant_offsets_are_not_applied():
    c = _grid()
    res = frame_shift(_boxes(c), _boxes(c), coherence=1.0, significance=3.0)
    assert not res.applied and np.array_equal(res.shift, [0.0, 0.0])
    rng = np.random.default_rng(2)
    e = rng.normal(0, 2.0, (len(c), 2)) + [0.3, 0.0]  # noise around a shift far below its standard error
    res = frame_shift(_boxes(c), _boxes(c + e), coherence=0.0, significance=3.0)
    assert not res.applied


def test_too_few_pairs_and_ambiguous_pairs_do_not_vote():
    c = _grid(4)
    res = frame_shift(_boxes(c), _boxes(c + [5.0, 0.0]), min_pairs=5)
    assert not res.applied and res.pairs == 4
    # two tracks whose best detection is the same one: only the mutual best pair votes
    trk = _boxes([[100.0, 100.0], [104.0, 100.0]])
    det = _boxes([[103.0, 100.0]])
    res = frame_shift(trk, det, min_pairs=1)
    assert res.pairs == 1 and res.applied and np.allclose(res.shift, [-1.0, 0.0])


def test_a_second_round_finds_the_pairs_the_first_missed():
    c = _grid()
    e = np.tile([20.0, 0.0], (len(c), 1))
    e[:6] = [33.0, 0.0]  # too far for IoU >= 0.3 at first (IoU 7 / 73), and 6 of 12 is not a majority
    one = frame_shift(_boxes(c), _boxes(c + e), min_iou=0.3, min_pairs=5, coherence=1.0, rounds=1)
    assert one.applied and one.pairs == 6 and np.allclose(one.shift, [20.0, 0.0])
    two = frame_shift(_boxes(c), _boxes(c + e), min_iou=0.3, min_pairs=5, coherence=0.0, rounds=2)
    assert two.applied and two.pairs == 12
    # round 2 sees offsets 0 (six pairs) and 13 (six pairs) around the moved boxes: its median is 6.5 in x
    np.testing.assert_allclose(two.shift, [26.5, 0.0])


def test_no_tracks_or_no_detections():
    res = frame_shift(np.zeros((0, 4)), _boxes(_grid()))
    assert not res.applied and res.pairs == 0 and np.isnan(res.spread)
    res = frame_shift(_boxes(_grid()), [])
    assert not res.applied and res.pairs == 0


@pytest.mark.parametrize("bad, match", [
    (dict(tracks_xyxy=np.zeros((3, 5))), "tracks_xyxy must have shape"),
    (dict(dets_xyxy=np.array([[0.0, 0.0, np.nan, 1.0]])), "dets_xyxy contain NaN"),
    (dict(min_iou=0.0), "min_iou"),
    (dict(rounds=0), "rounds"),
])
def test_bad_input_is_refused_by_name(bad, match):
    kw = dict(tracks_xyxy=_boxes(_grid()), dets_xyxy=_boxes(_grid()))
    kw.update(bad)
    with pytest.raises(ValueError, match=match):
        frame_shift(kw.pop("tracks_xyxy"), kw.pop("dets_xyxy"), **kw)


@pytest.mark.parametrize("field, value", [("frame_shift_min_iou", 0.0), ("frame_shift_min_iou", 1.5),
                                          ("frame_shift_rounds", 0), ("frame_shift_min_pairs", -1),
                                          ("frame_shift_coherence", -0.5), ("frame_shift_significance", float("nan")),
                                          ("frame_shift", 1)])
def test_config_refuses_bad_frame_shift_settings(field, value):
    from socialtrack_plugins.config import SocialTrackConfig

    with pytest.raises(ValueError, match=field):
        SocialTrackConfig(**{field: value})


def test_the_sort_median_equals_numpy_median_bit_for_bit():
    from socialtrack_plugins.social.frame_shift import _median_rows

    rng = np.random.default_rng(5)
    for p in (1, 2, 3, 8, 13, 40):
        x = rng.normal(0, 7, (p, 2))
        assert np.array_equal(_median_rows(x), np.median(x, axis=0))
        assert np.array_equal(_median_rows(np.abs(x)), np.median(np.abs(x), axis=0))


# ---- frame_shift(prior=...) --------------------------------------------------------------------------------------
@pytest.fixture(params=["kernel", "numpy"])
def either_round(request, monkeypatch):
    """The compiled translation round and the NumPy reference, both."""
    import socialtrack_plugins.social.frame_shift as fs

    if request.param == "numpy":
        monkeypatch.setattr(fs, "_translation_kernel", None)
    elif fs._translation_kernel is None:
        pytest.skip("numba not installed")
    return request.param


def test_a_prior_finds_a_jump_the_plain_search_cannot(either_round):
    """A pan of 52 px (more than a box width: no pair overlaps) with noise: the plain search finds no pair; started
    from the previous frame's 48 px it recovers the jump as the median of the whole offsets."""
    rng = np.random.default_rng(3)
    c = _grid()
    e = np.array([52.0, 1.0]) + rng.normal(0, 1.0, c.shape)
    kw = dict(min_iou=0.3, min_pairs=5, coherence=1.0, significance=3.0, rounds=2)
    assert not frame_shift(_boxes(c), _boxes(c + e), **kw).applied
    res = frame_shift(_boxes(c), _boxes(c + e), prior=[48.0, 0.0], **kw)
    assert res.applied and res.pairs == len(c)
    first = np.median(e, axis=0)  # the first round's whole offset (every pair kept), then a residual round
    assert np.abs(res.shift - first).max() < 0.5


def test_a_prior_the_pairs_do_not_support_falls_back_to_the_plain_search(either_round):
    """The camera has stopped: the previous frame's 30 px moves the boxes off their detections, the first round's
    whole offset is about 0 and fails the significance gate, and the plain search finds no shift either."""
    rng = np.random.default_rng(4)
    c = _grid()
    e = rng.normal(0, 1.0, c.shape)
    kw = dict(min_iou=0.3, min_pairs=5, coherence=1.0, significance=3.0, rounds=2)
    plain = frame_shift(_boxes(c), _boxes(c + e), **kw)
    res = frame_shift(_boxes(c), _boxes(c + e), prior=[30.0, 0.0], **kw)
    assert not res.applied and not plain.applied
    np.testing.assert_array_equal(res.shift, [0.0, 0.0])
    # a shift the plain search accepts stands whatever the prior was: the same result as without one
    e2 = np.array([9.0, -4.0]) + rng.normal(0, 0.5, c.shape)
    a = frame_shift(_boxes(c), _boxes(c + e2), **kw)
    b = frame_shift(_boxes(c), _boxes(c + e2), prior=[-80.0, 0.0], **kw)
    assert a.applied and b.applied
    np.testing.assert_array_equal(a.shift, b.shift)


def test_a_prior_that_is_exact_is_kept_though_the_residual_is_zero(either_round):
    c = _grid()
    e = np.tile([20.0, 3.0], (len(c), 1))
    e[::2] += 0.4  # a spread, so that the gates have something to read
    res = frame_shift(_boxes(c), _boxes(c + e), prior=[20.2, 3.0], coherence=1.0, significance=3.0, rounds=2)
    assert res.applied
    np.testing.assert_allclose(res.shift, np.median(e, axis=0), atol=1e-9)


@pytest.mark.parametrize("prior, match", [([1.0], "prior must be a finite"), ([np.nan, 0.0], "prior must be a finite"),
                                          ([[1.0, 2.0]], "prior must be a finite")])
def test_a_bad_prior_is_refused(prior, match):
    with pytest.raises(ValueError, match=match):
        frame_shift(_boxes(_grid()), _boxes(_grid()), prior=prior)


def test_config_refuses_a_prior_that_is_not_a_bool():
    from socialtrack_plugins.config import SocialTrackConfig

    with pytest.raises(ValueError, match="frame_shift_prior"):
        SocialTrackConfig.from_dict({"frame_shift_prior": "yes"})
