"""SocialTrack+ ``observation_recovery`` through the boxmot adapter (the one host that wires it; the others refuse
it).

A 40 x 80 px box walks right at 10 px / frame for 12 frames, is not detected for the next 6 and is detected again
where it was last seen: it stopped behind an occluder. The host's lost track has gone on at 10 px / frame, so its
predicted box no longer overlaps the detection (70 px on) and the host starts a new id. With the recovery the
detection overlaps the track's last observed box, and the id is kept.

On BotSort with camera motion the camera pans by 15 px / frame while the box is hidden: the box is detected again
105 px from where it was last seen in the image, and only a memory that follows the warps finds it.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_socialtrack_test_plus_hosts_rec", HERE / "test_plus_hosts.py")
_hosts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hosts)
Driver = _hosts.Driver
W, H = 40.0, 80.0
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)
ON = OFF.replace(observation_recovery=True)
WALK, HIDDEN = 12, 6


def _row(cx: float, cy: float = 300.0, score: float = 0.9) -> list[float]:
    return [cx - W / 2, cy - H / 2, cx + W / 2, cy + H / 2, score, 0.0]


def _frames(pan: float = 0.0) -> list[np.ndarray]:
    walk = [np.array([_row(100.0 + 10.0 * k)]) for k in range(WALK)]
    last = 100.0 + 10.0 * (WALK - 1)
    return walk + [np.zeros((0, 6))] * HIDDEN + [np.array([_row(last + pan * (HIDDEN + 1))])]


def _warps(pan: float) -> np.ndarray:
    w = np.tile(np.eye(2, 3), (WALK + HIDDEN + 1, 1, 1))
    w[WALK:, 0, 2] = pan  # the camera pans from the first hidden frame on
    return w


def _ids(drv, cfg, frames, **kw):
    t = drv.build(cfg, **kw)
    outs = [drv.feed(t, f) for f in frames]
    return int(outs[WALK - 1][0, 4]), outs[-1][:, 4].astype(int).tolist(), t


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_a_track_that_stopped_while_hidden_keeps_its_id(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    before, after, _ = _ids(drv, OFF, _frames())
    assert len(after) in (0, 1) and before not in after  # the host: a new id (or none yet)
    before, after, t = _ids(drv, ON, _frames())
    assert after == [before]
    assert t.socialtrack.stats["observation_recovery"] >= 1


def test_the_last_box_too_old_for_max_gap_is_not_used(tmp_path):
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    before, after, _ = _ids(drv, ON.replace(observation_recovery_max_gap=HIDDEN), _frames())
    assert before not in after  # last seen HIDDEN + 1 frames before
    before, after, _ = _ids(drv, ON.replace(observation_recovery_max_gap=HIDDEN + 1), _frames())
    assert after == [before]


def test_on_botsort_with_camera_motion_the_last_box_follows_the_warps(tmp_path):
    drv = Driver("boxmot-botsort", None, tmp_path)
    cfg = ON.replace(vackf=True)  # the 9-state filter (adaptive=False: numerically the host's)
    frames, warps = _frames(pan=15.0), _warps(15.0)
    before, after, t = _ids(drv, cfg, frames, warps=warps, adaptive=False)
    assert after == [before]
    assert t.socialtrack.stats["observation_recovery"] >= 1
    # the same frames without the warps: the memory stays where the box was, 105 px away, and finds nothing
    before, after, _ = _ids(drv, cfg, frames, adaptive=False)
    assert before not in after
    # observation_recovery_with_cmc False: off on this host
    t = drv.build(cfg.replace(observation_recovery_with_cmc=False), warps=warps, adaptive=False)
    assert t.socialtrack.config.observation_recovery is False and t.socialtrack.recovery is None


def test_botsort_with_its_own_camera_motion_step_refuses_it(tmp_path):
    drv = Driver("boxmot-botsort", None, tmp_path)
    with pytest.raises(ValueError, match="observation_recovery on BotSort with camera motion"):
        drv.build(ON, warps=_warps(0.0))


@pytest.mark.parametrize("host", ["ultralytics-bytetrack", "trackers-bytetrack"])
def test_other_adapters_refuse_it_by_name(host, tmp_path):
    drv = Driver(host, None, tmp_path)
    with pytest.raises(ValueError, match="observation_recovery"):
        drv.build(ON)


def test_config_refuses_an_unknown_mode_and_a_negative_gap():
    with pytest.raises(ValueError, match="observation_recovery_mode"):
        SocialTrackConfig(observation_recovery_mode="nearest")
    with pytest.raises(ValueError, match="observation_recovery_max_gap"):
        SocialTrackConfig(observation_recovery_max_gap=-1)


@pytest.mark.parametrize("model", ["translation", "similarity"])
def test_the_frame_shift_moves_the_last_observed_boxes_with_the_pool(model):
    """``shift_pool`` (every frame shift): the stored boxes move as the tracks' centres do."""
    from types import SimpleNamespace

    from socialtrack_plugins.adapters._common import SocialTrackState

    centres = np.array([[100.0 + 150.0 * i, 300.0 + 40.0 * (i % 2)] for i in range(8)])
    boxes = np.array([_row(cx, cy)[:4] for cx, cy in centres])
    cfg = ON.replace(frame_shift=True, frame_shift_model=model, frame_shift_prior=False)
    state = SocialTrackState(config=cfg, mode="linear", host="test")
    state.remember([SimpleNamespace(id=i) for i in range(8)], 1, np.ones(8, bool), boxes, id_attr="id")
    tracks = [SimpleNamespace(mean=np.array([*c, W / H, H, 0, 0, 0, 0, 0])) for c in centres]
    zoom = 1.0 if model == "translation" else 1.01  # (a similarity: every track moves its own way)
    seen = zoom * (centres - centres.mean(axis=0)) + centres.mean(axis=0) + [9.0, -4.0]
    dets = np.array([_row(cx, cy)[:4] for cx, cy in seen])
    assert state.shift_pool(tracks, boxes, np.ones(8, bool), dets) is not None
    assert state.similarity_frames == (model == "similarity")
    moved = np.array([t.mean[:2] for t in tracks])
    _, stored = state.recovery.query(list(range(8)), 3)
    np.testing.assert_allclose((stored[:, :2] + stored[:, 2:]) / 2, moved, atol=1e-9)
    np.testing.assert_allclose(moved, seen, atol=0.5)
