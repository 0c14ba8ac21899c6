"""The adapters' ``PRESET_TABLE``: what each shipped preset means on each host class, with and without camera
motion; the table in docs/adapters.md is the one the code declares; and where a preset resolves to the host's own
tracking or motion, the output is the unpatched host's, row for row."""
from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

from host_drivers import ALL_HOSTS, Driver, real_frames
from socialtrack_plugins.adapters import ADAPTERS
from socialtrack_plugins.adapters._common import for_host
from socialtrack_plugins.config import PRESETS, SocialTrackConfig

REPO = Path(__file__).resolve().parents[2]
FIELDS = set(SocialTrackConfig().to_dict())


def _tables():
    pytest.importorskip("boxmot")
    pytest.importorskip("ultralytics")
    pytest.importorskip("trackers")
    return {name: importlib.import_module(f"socialtrack_plugins.adapters.{name}").PRESET_TABLE for name in ADAPTERS}


def test_every_table_covers_its_hosts_with_and_without_camera_motion_and_names_real_fields():
    for name, table in _tables().items():
        hosts = {h for h, _ in table}
        assert all(h.startswith(f"{name}.") for h in hosts) and len(hosts) == 2, name
        assert set(table) == {(h, cmc) for h in hosts for cmc in (False, True)}, name
        for key, by_preset in table.items():
            assert set(by_preset) <= set(PRESETS) - {"paper"}, key  # the paper's preset is the same everywhere
            for settings in by_preset.values():
                assert set(settings) <= FIELDS, key


def test_resolving_a_resolved_preset_changes_nothing():
    """The runner resolves a preset, then patches with the result: that must not resolve it a second time."""
    for table in _tables().values():
        for (host, cmc) in table:
            for name in PRESETS:
                once = for_host(SocialTrackConfig.preset(name), table, host, cmc)
                assert for_host(once, table, host, cmc) == once, (host, cmc, name)
                assert once.preset_name in (None, name), (host, cmc, name)


def test_docs_adapters_page_holds_the_table_the_code_declares():
    _tables()
    from socialtrack_plugins.adapters import preset_table_markdown

    assert preset_table_markdown() in (REPO / "docs" / "adapters.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("driver", ALL_HOSTS, indirect=True)
def test_every_host_a_driver_builds_has_its_table_entries(driver):
    host = driver.build("paper").socialtrack.host
    assert (host, False) in driver.adapter().PRESET_TABLE and (host, True) in driver.adapter().PRESET_TABLE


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


def test_plus_on_trackers_bytetrack_is_the_hosts_own_tracking_row_for_row(tmp_path):
    drv = Driver("trackers-bytetrack", None, tmp_path)
    patched = drv.build("plus")
    state = patched.socialtrack
    assert state.host == "trackers.ByteTrackTracker" and state.mode == "host"
    assert not (state.config.vackf or state.config.gmcs or state.config.stmp or state.config.frame_shift)
    plain = drv.build(None, patched=False)
    for k, f in enumerate(_stream()):
        np.testing.assert_array_equal(drv.feed(patched, f), drv.feed(plain, f), err_msg=f"frame {k}")


@pytest.mark.parametrize("driver", ["boxmot-botsort", "ultralytics-botsort", "official-botsort", "trackers-botsort"],
                         indirect=True)
def test_plus_on_a_camera_motion_botsort_is_the_hosts_own_tracking_on_real_data(driver):
    """HOST_MOTION: VACKF's constant-velocity case, numerically the host's filter: the same ids and, to float
    precision, the same boxes as the unpatched host with the same camera motion."""
    frames, warps = real_frames(120)
    patched = driver.build("plus", warps=warps)
    assert patched.socialtrack.mode == "linear"
    plain = driver.build(None, warps=warps, patched=False)
    counter = driver.counter()
    outs = []
    for tracker in (patched, plain):
        if counter is not None:
            counter._count = 0  # the official hosts' process-global id counter: both runs start from 0
        outs.append([driver.feed(tracker, f) for f in frames])
    assert sum(len(o) for o in outs[0]) > 0
    for k, (a, b) in enumerate(zip(*outs)):
        assert a.shape == b.shape, f"frame {k}"
        np.testing.assert_array_equal(a[:, 4], b[:, 4], err_msg=f"frame {k}")  # the ids
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=0, atol=1e-6, err_msg=f"frame {k}")
