"""The shipped presets on every host: what each adapter's ``PRESET_TABLE`` resolves a preset to, decided at patch
time from the host class and its camera motion, and the "plus" preset on bundled real data.
"""
from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from host_drivers import ALL_HOSTS, HOSTS, real_frames, ultra_args
from socialtrack_plugins.adapters._common import HOST_MOTION, for_host
from socialtrack_plugins.config import SocialTrackConfig


# ------------------------------------------------------------------------------------------------------------------
# presets resolved per host at patch time
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("driver", ALL_HOSTS, indirect=True)
def test_a_preset_runs_as_its_hosts_table_says_and_any_other_config_as_given(driver):
    ad = driver.adapter()
    for name in ("paper", "plus", "crossing"):
        t = driver.build(name)
        want = for_host(SocialTrackConfig.preset(name), ad.PRESET_TABLE, t.socialtrack.host, False)
        assert t.socialtrack.config == want == ad.effective_config(driver.build(None, patched=False), name), name
    assert driver.build(None).socialtrack.config == driver.build("plus").socialtrack.config  # the default
    own = SocialTrackConfig.preset("plus").replace(reupdate=False, mahalanobis_weight=0.0, confidence_weight=0.0,
                                                   output_detection_box=False, height_modulated_iou=False)
    assert driver.build(own).socialtrack.config == own  # no preset: as given
    if driver.kind == "bytetrack":
        return
    for source in (dict(cmc_on=True), dict(warps=np.repeat(np.eye(2, 3)[None], 3, axis=0))):
        if driver.family == "boxmot" and "cmc_on" in source:
            continue  # the boxmot driver's BotSort takes camera motion from a source only
        st = driver.build("plus", **source).socialtrack
        assert all(getattr(st.config, k) == v for k, v in HOST_MOTION.items()), source
        assert st.mode == "linear" and not st.kf.adaptive, source  # the host's motion model (VACKF's CV case)
        crossing = driver.build("crossing", **source).socialtrack
        assert crossing.mode == "linear" and crossing.config.measurement_noise_scale == 0.1, source


def test_ultralytics_constructor_resolves_the_preset_from_gmc_method():
    pytest.importorskip("ultralytics")
    from socialtrack_plugins.adapters.ultralytics import SocialBOTSORT

    assert SocialBOTSORT(ultra_args(gmc_method="sparseOptFlow"), config="plus").socialtrack.mode == "linear"
    t = SocialBOTSORT(ultra_args(gmc_method="none"), config="plus")
    assert t.socialtrack.mode == "adaptive" and t.socialtrack.config.frame_shift


# ------------------------------------------------------------------------------------------------------------------
# the plus preset on bundled real data (MOT17-05 val half, 200 frames; BoT-SORT hosts with its GMC warps)
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("all_parts", [False, True], ids=["plus", "plus_all_parts"])
@pytest.mark.parametrize("driver", HOSTS, indirect=True)
def test_plus_preset_on_real_data_finite_unique_ids_copy_pickle(driver, all_parts):
    frames, warps = real_frames()
    cfg = SocialTrackConfig.preset("plus")
    if all_parts:  # its STMP on too (a config of its own: as given on every host)
        cfg = cfg.replace(stmp=True)
        if driver.family in ("ultralytics", "official", "trackers"):  # the options these adapters do not wire
            cfg = cfg.replace(confidence_weight=0.0, output_detection_box=False, height_modulated_iou=False,
                              reupdate=driver.family == "ultralytics")
        if driver.family == "trackers":  # (and its BoTSORTTracker refuses the frame shift with camera motion)
            cfg = cfg.replace(mahalanobis_weight=0.0, frame_shift=driver.kind == "bytetrack")
    t = driver.build(cfg, warps=warps if driver.kind == "botsort" else None)

    def run(tr, fs):
        return [driver.feed(tr, f) for f in fs]

    counter = driver.counter()
    head = run(t, frames[:100])
    b, c = copy.deepcopy(t), pickle.loads(pickle.dumps(t))
    count = None if counter is None else counter._count
    rest = run(t, frames[100:])
    outs = head + rest
    assert sum(len(o) for o in outs) > 0
    for o in outs:
        assert np.isfinite(o).all()
        assert len(np.unique(o[:, 4])) == len(o), "duplicate ids in one frame"
    # the decay runs where the resolved config has one (not on a camera-motion host: PRESET_TABLE)
    assert (t.socialtrack.stats.get("decayed", 0) > 0) == (t.socialtrack.config.lost_velocity_decay < 1.0)
    for other in (b, c):
        if counter is not None:
            counter._count = count  # the copies continue from the same global id counter
        again = run(other, frames[100:])
        assert all(np.array_equal(x, y) for x, y in zip(rest, again))
