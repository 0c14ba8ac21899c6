"""SocialTrack+ ``direction_weight`` through the boxmot adapter (the one host that wires it; others refuse it).

A 60 px wide box walks right at 5 px / frame for 6 frames. In frame 7 two detections lie on either side of where
it is heading: one 25 px behind (the higher IoU; it lies behind the track's anchor three frames back) and one
27 px ahead. The unpatched host gives the track the one behind;
with the direction bonus the one ahead (in the direction the track has been moving) wins. The output boxes are
the filtered states, so each lies between the prediction and the detection it was updated with.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_socialtrack_test_plus_hosts_dir", HERE / "test_plus_hosts.py")
_hosts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hosts)
Driver = _hosts.Driver
W, H = 60.0, 80.0


def _row(cx: float, cy: float = 300.0, score: float = 0.9) -> list[float]:
    return [cx - W / 2, cy - H / 2, cx + W / 2, cy + H / 2, score, 0.0]


def _frames() -> list[np.ndarray]:
    walk = [np.array([_row(100.0 + 5.0 * k)]) for k in range(6)]
    heading = 100.0 + 5.0 * 6
    return walk + [np.array([_row(heading - 25.0), _row(heading + 27.0)])]


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_the_detection_ahead_wins_with_the_direction_bonus(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    cfg = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)
    outs = {}
    for w in (0.0, 0.4):
        t = drv.build(cfg.replace(direction_weight=w))
        outs[w] = [drv.feed(t, f) for f in _frames()]
        if w:
            assert t.socialtrack.stats["direction"] >= 1
    tid = int(outs[0.0][5][0, 4])
    assert int(outs[0.4][5][0, 4]) == tid
    box = {w: o[6][o[6][:, 4] == tid] for w, o in outs.items()}
    assert len(box[0.0]) == 1 and len(box[0.4]) == 1
    cx = {w: float(b[0, 0] + b[0, 2]) / 2 for w, b in box.items()}
    between = 131.0  # midway between the two detections (105 and 157): the output is the filtered box
    assert cx[0.0] < between < cx[0.4]


@pytest.mark.parametrize("host", ["ultralytics-bytetrack", "trackers-bytetrack"])
def test_hosts_that_do_not_wire_it_refuse_it(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    with pytest.raises(ValueError, match="direction_weight"):
        drv.build(SocialTrackConfig(vackf=False, gmcs=False, stmp=False, direction_weight=0.2))
