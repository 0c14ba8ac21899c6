"""Bad detections at the boundary of every patched host (issue 11): a row with a NaN, an inf or zero width among
real detections is dropped before the filter (``stats["dropped_detections"]``, one ``RuntimeWarning`` per
tracker); everything else runs exactly as on the same frames without the bad rows.

What the hosts themselves do with such rows (unpatched, checked below): boxmot refuses the frame
(``ValueError``); ultralytics drops zero / NaN widths itself but turns an inf into NaN output; the official
layouts give NaN output (BoT-SORT's filter fails on a zero width); roboflow trackers raise on a non-finite box.
So a patched tracker drops them in every mode, all modules off included: all-off equals the host on every frame
without bad rows, and on the bad frames equals the host fed the same frames without them.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.adapters._common import valid_detection_mask
from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent
from host_drivers import HOSTS, Driver, real_frames  # noqa: F401

HOSTS = ["boxmot-bytetrack", "boxmot-botsort"] + HOSTS
BAD = np.array([[np.nan, 300.0, 340.0, 380.0, 0.9, 0.0],     # NaN corner
                [500.0, 300.0, np.inf, 380.0, 0.9, 0.0],     # inf corner
                [700.0, 300.0, 700.0, 380.0, 0.9, 0.0]],     # zero width
               dtype=np.float32)
BAD_FRAMES = (3, 4, 11)
ALL_OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)


def _with_bad(frames):
    """The frames with the three bad rows spread through frames ``BAD_FRAMES`` (first, middle and last rows);
    returns the frames and, per frame, the positions of the good rows."""
    out, good = [], []
    for i, f in enumerate(frames):
        if i not in BAD_FRAMES:
            out.append(f)
            good.append(np.arange(len(f)))
            continue
        mid = len(f) // 2
        g = np.concatenate([BAD[:1], f[:mid], BAD[1:2], f[mid:], BAD[2:]])
        out.append(g)
        good.append(np.concatenate([np.arange(1, mid + 1), np.arange(mid + 2, len(f) + 2)]))
    return out, good


def test_valid_detection_mask():
    boxes = np.array([[0, 0, 1, 1], [0, 0, 0, 1], [0, 0, 1, -1], [np.nan, 0, 1, 1], [0, 0, np.inf, 1], [0, 0, 2, 2]])
    np.testing.assert_array_equal(valid_detection_mask(boxes), [True, False, False, False, False, True])
    scores = np.array([[0.9, 0], [0.9, 0], [0.9, 0], [0.9, 0], [0.9, 0], [np.nan, 0]])
    np.testing.assert_array_equal(valid_detection_mask(boxes, scores), [True, False, False, False, False, False])
    assert valid_detection_mask(np.zeros((0, 4))).shape == (0,)


@pytest.mark.parametrize("config", ["plus", "all_off"])
@pytest.mark.parametrize("driver", HOSTS, indirect=True)
def test_bad_rows_are_dropped_counted_and_warned_once(driver, config):
    frames, warps = real_frames(30)
    bad_frames, good = _with_bad(frames)
    cfg = ALL_OFF if config == "all_off" else config
    w = warps if driver.kind == "botsort" else None
    bad_t, clean_t = driver.build(cfg, warps=w), driver.build(cfg, warps=w)
    counter = driver.counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outs = []
        for f in bad_frames:
            outs.append(driver.feed(bad_t, f, raw=driver.family in ("boxmot", "ultralytics")))
    dropped = [c for c in caught if issubclass(c.category, RuntimeWarning) and "dropped" in str(c.message)]
    assert len(dropped) == 1, [str(c.message) for c in dropped]
    assert bad_t.socialtrack.stats["dropped_detections"] == len(BAD) * len(BAD_FRAMES)
    if counter is not None:
        counter._count = 0  # official hosts: a process-global id counter
    for f, g, out in zip(frames, good, outs):
        ref = driver.feed(clean_t, f, raw=out.shape[1] == 8)
        assert np.isfinite(out).all()
        if out.shape[1] == 8:  # the detection-index column indexes the caller's rows (with the bad ones)
            np.testing.assert_array_equal(g[ref[:, -1].astype(int)], out[:, -1])
            ref, out = ref[:, :-1], out[:, :-1]
        np.testing.assert_array_equal(out, ref)
    assert clean_t.socialtrack.stats["dropped_detections"] == 0


@pytest.mark.parametrize("driver", HOSTS, indirect=True)
def test_all_off_equals_the_host_on_the_frames_without_the_bad_rows(driver):
    frames, warps = real_frames(30)
    bad_frames, _ = _with_bad(frames)
    w = warps if driver.kind == "botsort" else None
    patched, host = driver.build(ALL_OFF, warps=w), driver.build(None, warps=w, patched=False)
    assert patched.socialtrack.mode == "host"
    counter = driver.counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        outs = [driver.feed(patched, f) for f in bad_frames]
    if counter is not None:
        counter._count = 0
    for f, out in zip(frames, outs):
        np.testing.assert_array_equal(out, driver.feed(host, f))


@pytest.mark.parametrize("driver", ["boxmot-bytetrack", "ultralytics-bytetrack", "trackers-bytetrack"],
                         indirect=True)
def test_what_the_unpatched_host_does_with_a_bad_row(driver):
    """The reason all-off drops too: boxmot and trackers refuse the frame, ultralytics returns NaN for an inf."""
    frames, _ = real_frames(6)
    host = driver.build(None, patched=False)
    bad = np.vstack([frames[0], BAD[1:2]])
    if driver.family == "ultralytics":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            outs = [driver.feed(host, np.vstack([f, BAD[1:2]])) for f in frames]
        assert not all(np.isfinite(o).all() for o in outs)
    else:
        with pytest.raises(ValueError):
            driver.feed(host, bad)
