"""SocialTrack+ ``confidence_weight`` through the boxmot adapter (the one host that wires it; the others refuse
it), and where the presets take it (``PRESET_TABLE``).

A 60 x 80 px box stands at x = 100 for 6 frames while its detection score falls by 0.05 a frame (0.95 .. 0.70), so
its expected score (the linear prediction) is 0.65. In frame 7 two detections overlap it: one 6.5 px to
the left (IoU 0.80 with the track's box) and one 7.4 px to the right (IoU 0.78). The left one has the higher IoU;
the right one's score is the one the track is expected to have. The unpatched host (IoU, score-fused on both
boxmot hosts as set here) gives the track the left one; with the confidence term the right one wins. The output
boxes are the filtered states, so each lies on the side of the detection it was updated with.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
from host_drivers import Driver, real_frames  # noqa: F401
W, H = 60.0, 80.0
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def _row(cx: float, score: float, cy: float = 300.0) -> list[float]:
    return [cx - W / 2, cy - H / 2, cx + W / 2, cy + H / 2, score, 0.0]


def _frames(left_score: float, right_score: float) -> list[np.ndarray]:
    walk = [np.array([_row(100.0, 0.95 - 0.05 * k)]) for k in range(6)]
    return walk + [np.array([_row(100.0 - 6.5, left_score), _row(100.0 + 7.4, right_score)])]


def _last_centre(drv, cfg, frames) -> tuple[float, object]:
    t = drv.build(cfg)
    outs = [drv.feed(t, f) for f in frames]
    tid = int(outs[5][0, 4])
    box = outs[6][outs[6][:, 4] == tid]
    assert len(box) == 1
    return float(box[0, 0] + box[0, 2]) / 2, t


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_the_detection_with_the_expected_score_wins_the_first_association(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    frames = _frames(left_score=0.99, right_score=0.65)
    cx_off, _ = _last_centre(drv, OFF, frames)
    cx_on, t = _last_centre(drv, OFF.replace(confidence_weight=1.0), frames)
    assert cx_off < 100.0 < cx_on
    assert t.socialtrack.stats["confidence"] >= 1


def test_a_small_weight_leaves_the_host_choice(tmp_path):
    """0.1 x 0.34 = 0.034 of cost is less than the fused cost gap (0.285) between the two detections."""
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    frames = _frames(left_score=0.99, right_score=0.65)
    cx_off, _ = _last_centre(drv, OFF, frames)
    cx_small, _ = _last_centre(drv, OFF.replace(confidence_weight=0.1), frames)
    assert cx_small == cx_off < 100.0


def test_the_second_association_takes_the_low_score_detection_the_track_expects(tmp_path):
    """Frame 7's detections are both below ByteTrack's track_thresh (0.6): the second association (plain IoU, gate
    0.5) gives the track the left one (IoU 0.80); with ``confidence_weight`` the right one (score 0.55, the
    expected 0.65 is nearer than the left one's 0.15)."""
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    frames = _frames(left_score=0.15, right_score=0.55)
    cx_off, _ = _last_centre(drv, OFF, frames)
    cx_on, t = _last_centre(drv, OFF.replace(confidence_weight=1.0), frames)
    assert cx_off < 100.0
    assert cx_on > 100.0


def test_the_presets_take_the_term_where_their_tables_say(tmp_path):
    """"crossing" on a host whose adapter does not wire the term runs with the weight resolved to 0 (and builds);
    on boxmot BotSort it keeps the weight, which "plus" leaves at 0 there."""
    other = Driver("ultralytics-bytetrack", None, tmp_path).build("crossing")
    assert other.socialtrack.config.confidence_weight == 0.0
    kept = Driver("boxmot-botsort", None, tmp_path).build("crossing")
    assert kept.socialtrack.config.confidence_weight == 0.5 and kept.socialtrack.confidences is not None
    assert Driver("boxmot-botsort", None, tmp_path).build("plus").socialtrack.config.confidence_weight == 0.0


@pytest.mark.parametrize("host", ["ultralytics-bytetrack", "trackers-bytetrack"])
@pytest.mark.parametrize("field, value", [("confidence_weight", 0.3), ("output_detection_box", True)])
def test_hosts_that_do_not_wire_it_refuse_it(host, field, value, tmp_path):
    drv = Driver(host, None, tmp_path)
    with pytest.raises(ValueError, match=field):
        drv.build(OFF.replace(**{field: value}))


def test_the_term_acts_with_host_cmc(tmp_path):
    """On a BoT-SORT given camera motion the term keeps its weight ("crossing" relies on it on boxmot BotSort)."""
    drv = Driver("boxmot-botsort", None, tmp_path)
    t = drv.build(OFF.replace(confidence_weight=0.5), warps=np.tile(np.eye(2, 3), (8, 1, 1)))
    assert t.socialtrack.config.confidence_weight == 0.5 and t.socialtrack.confidences is not None


def test_scores_outside_0_1_are_refused_before_the_host_runs(tmp_path):
    """The term reads scores as probabilities: a frame with a score above 1 is refused by name, and the tracker
    (frame count, tracks) is as it was before the call."""
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    t = drv.build(OFF.replace(confidence_weight=0.5))
    drv.feed(t, np.array([_row(100.0, 0.9)]))
    frames, ids = t.frame_count, [tr.id for tr in t.active_tracks]
    with pytest.raises(ValueError, match=r"scores in \[0, 1\]"):
        t.update(np.array([_row(100.0, 1.7)], dtype=np.float32))
    assert t.frame_count == frames and [tr.id for tr in t.active_tracks] == ids
