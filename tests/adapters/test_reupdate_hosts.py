"""SocialTrack+ ``reupdate`` across the adapters: ``reupdate_hosts`` and ``reupdate_with_cmc`` decide at patch time
where it runs; the adapters that do not wire it accept a config whose host list leaves them out and refuse one that
does not."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from socialtrack_plugins.adapters._common import camera_aware
from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_socialtrack_test_plus_hosts_ru", HERE / "test_plus_hosts.py")
_hosts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hosts)
Driver = _hosts.Driver
official_modules = _hosts.official_modules  # fixture: the official stand-in modules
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
    assert plus.reupdate and not plus.reupdate_with_cmc and plus.reupdate_host_names == ("boxmot",)
    resolved = {(h, cmc): camera_aware(plus, cmc, h).reupdate
                for h in ("boxmot.ByteTrack", "boxmot.BotSort", "ultralytics.BYTETracker", "official.BYTETracker",
                          "trackers.BoTSORTTracker") for cmc in (False, True)}
    assert {k for k, v in resolved.items() if v} == {("boxmot.ByteTrack", False), ("boxmot.BotSort", False)}


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "ultralytics-bytetrack", "ultralytics-botsort",
                                  "official-bytetrack", "official-botsort", "trackers-bytetrack", "trackers-botsort"])
def test_every_host_takes_plus_and_the_unwired_ones_refuse_reupdate_everywhere(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    t = drv.build(SocialTrackConfig.preset("plus"))
    assert t.socialtrack.config.reupdate == (host == "boxmot-bytetrack")
    if drv.family != "boxmot":
        with pytest.raises(ValueError, match="reupdate"):
            Driver(host, official_modules, tmp_path).build(OFF.replace(reupdate=True))  # reupdate_hosts "": all


@pytest.mark.parametrize("field, value, match", [
    ("reupdate_hosts", "mmtrack", "adapter"), ("reupdate_hosts", "boxmot.1x", "adapter"),
    ("reupdate_hosts", 3, "reupdate_hosts"), ("reupdate_with_cmc", 1, "True or False"),
])
def test_bad_settings_are_named(field, value, match):
    with pytest.raises(ValueError, match=match):
        SocialTrackConfig(**{field: value})
