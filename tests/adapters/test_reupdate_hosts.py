"""SocialTrack+ ``reupdate`` across the adapters: ``reupdate_hosts`` and ``reupdate_with_cmc`` decide at patch time
where it runs; the adapters that do not wire it accept a config whose host list leaves them out and refuse one that
does not."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.adapters._common import camera_aware
from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
from host_drivers import Driver, real_frames  # noqa: F401
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def test_reupdate_hosts_and_camera_motion_resolve_it_off():
    cfg = OFF.replace(reupdate=True, reupdate_hosts="boxmot", reupdate_with_cmc=False)
    assert camera_aware(cfg, False, "boxmot.ByteTrack").reupdate
    assert not camera_aware(cfg, False, "ultralytics.BYTETracker").reupdate
    assert not camera_aware(cfg, True, "boxmot.BotSort").reupdate  # camera motion
    assert camera_aware(cfg.replace(reupdate_with_cmc=True), True, "boxmot.BotSort").reupdate
    named = cfg.replace(reupdate_hosts="boxmot.ByteTrack")
    assert camera_aware(named, False, "boxmot.ByteTrack").reupdate
    assert not camera_aware(named, False, "boxmot.BotSort").reupdate
    assert camera_aware(cfg.replace(reupdate_hosts=""), False, "official.BYTETracker").reupdate


def test_plus_runs_the_reupdate_on_boxmot_bytetrack_only():
    plus = SocialTrackConfig.preset("plus")
    assert plus.reupdate and not plus.reupdate_with_cmc and plus.host_names("reupdate") == ("boxmot",)
    resolved = {(h, cmc): camera_aware(plus, cmc, h).reupdate
                for h in ("boxmot.ByteTrack", "boxmot.BotSort", "ultralytics.BYTETracker", "official.BYTETracker",
                          "trackers.BoTSORTTracker") for cmc in (False, True)}
    assert {k for k, v in resolved.items() if v} == {("boxmot.ByteTrack", False), ("boxmot.BotSort", False)}


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "ultralytics-bytetrack", "ultralytics-botsort",
                                  "official-bytetrack", "official-botsort", "trackers-bytetrack", "trackers-botsort"])
def test_every_host_takes_plus_and_the_unwired_ones_refuse_reupdate(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    t = drv.build(SocialTrackConfig.preset("plus"))
    assert t.socialtrack.config.reupdate == (host == "boxmot-bytetrack")
    if drv.family not in ("boxmot", "ultralytics"):
        with pytest.raises(ValueError, match="reupdate"):
            Driver(host, official_modules, tmp_path).build(OFF.replace(reupdate=True))  # reupdate_hosts "": all


@pytest.mark.parametrize("field, value, match", [
    ("reupdate_hosts", "mmtrack", "adapter"), ("reupdate_hosts", "boxmot.1x", "adapter"),
    ("reupdate_hosts", 3, "reupdate_hosts"), ("reupdate_with_cmc", 1, "True or False"),
])
def test_bad_settings_are_named(field, value, match):
    with pytest.raises(ValueError, match=match):
        SocialTrackConfig(**{field: value})


def _walker(f: int, cx0: float = 200.0, speed: float = 4.0) -> list[float]:
    cx, cy, w, h = cx0 + speed * f, 300.0, 40.0, 80.0
    return [cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, 0.9, 0.0]


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "ultralytics-bytetrack", "ultralytics-botsort"])
def test_a_refound_track_is_rebuilt_from_its_last_detection(host, official_modules, tmp_path):
    """A box walks at 4 px / frame, is missed for three frames (a far distractor keeps the frames non-empty) and
    is found again 6 px ahead of its walk. After that frame the track's state is the reference re-update: the
    snapshot of its last detection, predicted and updated along boxes interpolated to the new detection, through
    the patched filter's public predict / update."""
    drv = Driver(host, official_modules, tmp_path)
    t = drv.build(OFF.replace(reupdate=True, reupdate_hosts=""))
    far = [900.0, 60.0, 940.0, 140.0, 0.9, 0.0]
    for f in range(8):
        drv.feed(t, np.array([_walker(f), far]))
    for f in range(8, 11):
        drv.feed(t, np.array([far]))
    handler, kf = t.socialtrack.handler, t.socialtrack.kf

    def walker_track():
        pool = t.active_tracks if drv.family == "boxmot" else t.tracked_stracks
        (track,) = [x for x in pool if abs(float(x.mean[0]) - 200.0) < 150]
        return track

    ids = [k for k, (_, m, _) in handler._snapshots.items() if abs(m[0] - 228.0) < 10]
    assert len(ids) == 1
    f0, m, P = handler._snapshots[ids[0]]
    assert f0 == 8  # the frame of its last detection (the hosts count frames from 1)
    row = np.array(_walker(11)) + [6.0, 0, 6.0, 0, 0, 0]
    before = handler.stats["reupdate"]
    drv.feed(t, np.array([row, far]))
    assert handler.stats["reupdate"] == before + 1
    w, h = row[2] - row[0], row[3] - row[1]
    z1 = np.array([(row[0] + row[2]) / 2, (row[1] + row[3]) / 2, w / h if kf.measurement == "xyah" else w, h])
    z0, gap = m[:4].copy(), 4
    for k in range(1, gap + 1):
        m, P = kf.predict(m, P)
        m, P = kf.update(m, P, z1 if k == gap else z0 + (z1 - z0) * (k / gap))
    track = walker_track()
    np.testing.assert_allclose(track.mean, m, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(track.covariance, P, rtol=1e-9, atol=1e-9)
