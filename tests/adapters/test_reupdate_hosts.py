"""SocialTrack+ ``reupdate`` across the adapters: the presets take it where the adapters' ``PRESET_TABLE`` says
(boxmot without camera motion); the adapters that do not wire it refuse it by name in a config of one's own."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
from host_drivers import Driver, real_frames  # noqa: F401
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def test_plus_runs_the_reupdate_on_boxmot_without_camera_motion_only():
    from socialtrack_plugins.adapters import ADAPTERS
    from socialtrack_plugins.adapters._common import for_host

    import importlib

    pytest.importorskip("boxmot"), pytest.importorskip("ultralytics"), pytest.importorskip("trackers")
    plus = SocialTrackConfig.preset("plus")
    resolved = {key: for_host(plus, table, *key).reupdate for name in ADAPTERS
                for table in [importlib.import_module(f"socialtrack_plugins.adapters.{name}").PRESET_TABLE]
                for key in table}
    assert {k for k, v in resolved.items() if v} == {("boxmot.ByteTrack", False), ("boxmot.BotSort", False)}


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "ultralytics-bytetrack", "ultralytics-botsort",
                                  "official-bytetrack", "official-botsort", "trackers-bytetrack", "trackers-botsort"])
def test_every_host_takes_plus_and_the_unwired_ones_refuse_reupdate(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    t = drv.build(SocialTrackConfig.preset("plus"))
    assert t.socialtrack.config.reupdate == (host == "boxmot-bytetrack")
    if drv.family not in ("boxmot", "ultralytics"):
        with pytest.raises(ValueError, match="reupdate"):
            Driver(host, official_modules, tmp_path).build(OFF.replace(reupdate=True))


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
    t = drv.build(OFF.replace(reupdate=True))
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
