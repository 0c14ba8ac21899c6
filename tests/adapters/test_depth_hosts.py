"""SocialTrack+ ``depth_levels_second`` / ``depth_thresh_second`` through the boxmot adapter (the one host that wires
them; the others refuse them).

Two 60 x 120 px tracks stand still for 5 frames: A with its bottom at y = 300 (the nearer) and B 16 px to the right
with its bottom at 298. In frame 6 only two low-score detections come (score 0.3, so ByteTrack's / BoT-SORT's second
association takes them): one where B stands (bottom 298) and one where A stands, 4 px higher (bottom 296). The host's
assignment gives each track the detection on it (costs 0.06 and 0.00). With two pseudo-depth levels the nearer
track A is matched first, among the nearer detection's level: it takes the detection on B (cost 0.44, under the
gate 0.5), and B the other one. The output boxes are the filtered states, so A's lies right of x = 100 then.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_socialtrack_test_plus_hosts_depth", HERE / "test_plus_hosts.py")
_hosts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hosts)
Driver = _hosts.Driver
W, H = 60.0, 120.0
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def _row(cx: float, bottom: float, score: float) -> list[float]:
    return [cx - W / 2, bottom - H, cx + W / 2, bottom, score, 0.0]


FRAMES = [np.array([_row(100.0, 300.0, 0.9), _row(116.0, 298.0, 0.9)])] * 5 + \
         [np.array([_row(116.0, 298.0, 0.3), _row(100.0, 296.0, 0.3)])]


def _a_centre(drv, cfg):
    t = drv.build(cfg)
    outs = [drv.feed(t, f) for f in FRAMES]
    first = outs[4]
    a = int(first[np.argmin((first[:, 0] + first[:, 2]) / 2), 4])  # A: the left one
    row = outs[5][outs[5][:, 4] == a]
    assert len(row) == 1
    return float(row[0, 0] + row[0, 2]) / 2, t


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_the_nearer_track_is_matched_first_in_the_second_association(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    cx_host, _ = _a_centre(drv, OFF)
    assert cx_host < 100.5  # the detection on A
    cx_depth, t = _a_centre(drv, OFF.replace(depth_levels_second=2))
    assert cx_depth > 104.0  # pulled towards the detection on B
    assert t.socialtrack.stats["depth_cascade"] >= 1
    # one level and the host's gate: the host's own assignment, to the bit
    cx_one, _ = _a_centre(drv, OFF.replace(depth_thresh_second=0.5))
    assert cx_one == cx_host


def test_the_second_association_gate(tmp_path):
    """Under a gate of 0.3 the cascade cannot take the 0.44 pair: A keeps the detection on it."""
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    cx, _ = _a_centre(drv, OFF.replace(depth_levels_second=2, depth_thresh_second=0.3))
    assert cx < 100.5


def test_camera_motion_switch_and_refusals(tmp_path):
    drv = Driver("boxmot-botsort", None, tmp_path)
    t = drv.build(OFF.replace(depth_levels_second=8, depth_with_cmc=False), warps=np.tile(np.eye(2, 3), (6, 1, 1)))
    assert t.socialtrack.config.depth_levels_second == 1
    for host in ("ultralytics-bytetrack", "trackers-bytetrack"):
        with pytest.raises(ValueError, match="depth_levels_second"):
            Driver(host, None, tmp_path).build(OFF.replace(depth_levels_second=8))
    for bad in (0, 65):
        with pytest.raises(ValueError, match="depth_levels_second"):
            SocialTrackConfig(depth_levels_second=bad)
    with pytest.raises(ValueError, match="depth_thresh_second"):
        SocialTrackConfig(depth_thresh_second=1.5)
