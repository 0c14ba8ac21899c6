"""``host_own_on``: on the hosts it names a patch runs the host's own tracking (every option off), output row for
row the unpatched host's; "plus" names roboflow trackers' ByteTrackTracker (config.PRESETS, docs/plus.md)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("_socialtrack_test_plus_hosts_own", HERE / "test_plus_hosts.py")
_hosts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_hosts)
Driver = _hosts.Driver


def _stream(n: int = 12) -> list[np.ndarray]:
    """Three boxes walking apart at different speeds, one detected with a low score every third frame."""
    out = []
    for k in range(n):
        rows = []
        for i, (x, v) in enumerate(((100.0, 4.0), (300.0, -3.0), (520.0, 6.0))):
            cx = x + v * k
            score = 0.3 if (i == 2 and k % 3 == 2) else 0.9
            rows.append([cx - 20, 200 - 40 + 10 * i, cx + 20, 200 + 40 + 10 * i, score, 0.0])
        out.append(np.array(rows))
    return out


@pytest.mark.parametrize("host,name", [("trackers-bytetrack", "trackers.ByteTrackTracker"),
                                       ("boxmot-bytetrack", "boxmot.ByteTrack")])
def test_a_named_host_runs_its_own_tracking_row_for_row(host, name, tmp_path):
    drv = Driver(host, None, tmp_path)
    cfg = SocialTrackConfig.preset("plus").replace(host_own_on=name)
    patched = drv.build(cfg)
    state = patched.socialtrack
    assert state.host == name and state.mode == "host"
    assert not (state.config.vackf or state.config.gmcs or state.config.stmp or state.config.frame_shift)
    assert state.config.lost_velocity_decay == 1.0 and state.config.host_own_on == name
    plain = drv.build(None, patched=False)
    for k, f in enumerate(_stream()):
        np.testing.assert_array_equal(drv.feed(patched, f), drv.feed(plain, f), err_msg=f"frame {k}")


def test_plus_names_trackers_bytetrack_only():
    plus = SocialTrackConfig.preset("plus")
    assert plus.host_own_names == ("trackers.ByteTrackTracker",)
    pytest.importorskip("trackers")
    from trackers import BoTSORTTracker, ByteTrackTracker

    from socialtrack_plugins.adapters.trackers import patch

    assert patch(ByteTrackTracker(), config="plus").socialtrack.mode == "host"
    bs = patch(BoTSORTTracker(enable_cmc=False), config="plus").socialtrack
    assert bs.mode == "adaptive" and bs.config.frame_shift  # no CMC: the preset as chosen


def test_a_host_not_named_keeps_the_preset(tmp_path):
    drv = Driver("boxmot-bytetrack", None, tmp_path)
    state = drv.build(SocialTrackConfig.preset("plus")).socialtrack
    assert state.mode == "adaptive" and state.config.frame_shift


@pytest.mark.parametrize("bad", ["trackers", "tracker.ByteTrackTracker", "boxmot.Byte Track", 3])
def test_bad_host_names_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="host_own_on"):
        SocialTrackConfig(host_own_on=bad)


# ---- issue 31 item 12: host names are checked against the table of names the adapters give (config.HOST_NAMES) ----
official_modules = _hosts.official_modules  # fixture (freshly imported official stand-in modules)
ALL_HOSTS = ["boxmot-bytetrack", "boxmot-botsort", *_hosts.HOSTS]


def test_the_host_name_table_is_every_name_the_adapters_give(official_modules, tmp_path):
    from socialtrack_plugins.config import HOST_NAMES

    given = {Driver(h, official_modules, tmp_path).build(None).socialtrack.host for h in ALL_HOSTS}
    assert given == set(HOST_NAMES) and len(HOST_NAMES) == len(given)


@pytest.mark.parametrize("field", ["host_own_on", "mahalanobis_hosts", "std_weight_velocity_hosts", "reupdate_hosts"])
@pytest.mark.parametrize("typo, hint", [("trackers.bytetracktracker", "trackers.ByteTrackTracker"),
                                        ("boxmot.Bytetrack", "boxmot.ByteTrack"),
                                        ("ultralytics.BoTSORT", "ultralytics.BOTSORT"),
                                        ("official.MyTracker", "official.BYTETracker")])
def test_a_host_name_typo_is_refused_naming_the_field_and_the_known_names(field, typo, hint):
    other = "" if field == "host_own_on" else "boxmot,"  # (host_own_on takes host names only)
    with pytest.raises(ValueError, match=rf"{field}: '{typo}' is not a host name.*'{hint}'"):
        SocialTrackConfig(**{field: f"{other}{typo}"})
    assert SocialTrackConfig(**{field: f"{other}{hint}"}).to_dict()[field] == f"{other}{hint}"  # the right spelling
