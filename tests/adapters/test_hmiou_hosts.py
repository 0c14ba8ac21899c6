"""SocialTrack+ ``height_modulated_iou`` (Hybrid-SORT's height-modulated IoU) through the boxmot adapter, the one
that wires it (the others refuse it), and where the presets take it (``PRESET_TABLE``).

A crafted frame: two tracks (A at x = 100, B at x = 300, 60 x 80 px) stand for three frames; in frame 4 A's
detection (score 0.9) lies 5 px lower, B's (score 0.3, below ByteTrack's track_thresh) 2 px right and 10 px
lower, so A is matched in the first association and B in the second (BotSort: the same stages). Each stage's cost,
recorded around the host's ``run_association_stage``, is the unmodulated one with its IoU part times the height IoU
of the boxes the stage saw: ``1 - cost_on = (1 - cost_off) x HIoU``.
"""
from __future__ import annotations

from pathlib import Path

import importlib

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.social.cost import height_iou

HERE = Path(__file__).resolve().parent
from host_drivers import Driver, real_frames  # noqa: F401
W, H = 60.0, 80.0
OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)
ON = OFF.replace(height_modulated_iou=True)


def _row(cx: float, cy: float, score: float) -> list[float]:
    return [cx - W / 2, cy - H / 2, cx + W / 2, cy + H / 2, score, 0.0]


def _frames() -> list[np.ndarray]:
    still = [np.array([_row(100.0, 300.0, 0.9), _row(300.0, 300.0, 0.9)]) for _ in range(3)]
    return still + [np.array([_row(100.0, 305.0, 0.9), _row(302.0, 310.0, 0.3)])]


def _record_stages(monkeypatch, host: str) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """Wrap the host module's ``run_association_stage``: every stage cost it computes, with the tracks' and
    detections' boxes ``x1, y1, x2, y2`` it was computed from."""
    import dataclasses

    module = importlib.import_module("boxmot.trackers.box.bytetrack.tracker" if host == "boxmot-bytetrack"
                                     else "boxmot.trackers.box.botsort.tracker")
    original = module.run_association_stage
    seen = []

    def run(stage, tracks, detections, *args, **kwargs):
        def cost(ts, ds):
            out = np.asarray(stage.cost(ts, ds), dtype=np.float64)
            seen.append((stage.name, out, np.array([t.xyxy for t in ts]).reshape(-1, 4),
                         np.array([d.xyxy for d in ds]).reshape(-1, 4)))
            return out

        return original(dataclasses.replace(stage, cost=cost), tracks, detections, *args, **kwargs)

    monkeypatch.setattr(module, "run_association_stage", run)
    return seen


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_each_stage_cost_is_the_unmodulated_one_times_the_height_iou(host, monkeypatch, tmp_path):
    seen = _record_stages(monkeypatch, host)
    drv = Driver(host, None, tmp_path)
    runs = {}
    for name, cfg in (("off", OFF), ("on", ON)):
        seen.clear()
        t = drv.build(cfg)
        outs = [drv.feed(t, f) for f in _frames()]
        runs[name] = (list(seen), outs)
    (off, outs_off), (on, outs_on) = runs["off"], runs["on"]
    for a, b in zip(outs_off, outs_on):  # the same matches here, so the same tracks
        np.testing.assert_array_equal(a, b)
    last = [s for s in on if s[1].size and s[0].endswith(("high", "low"))][-2:]
    assert [s[0].rsplit("_", 1)[1] for s in last] == ["high", "low"]  # frame 4's first and second association
    checked = 0
    for (name_off, c_off, tr_off, de_off), (name_on, c_on, tr_on, de_on) in zip(off, on):
        assert name_off == name_on
        np.testing.assert_array_equal(tr_off, tr_on)
        np.testing.assert_array_equal(de_off, de_on)
        if not c_on.size:
            continue
        hiou = height_iou(tr_on, de_on)
        np.testing.assert_allclose(1.0 - c_on, (1.0 - c_off) * hiou, rtol=1e-6, atol=1e-6)
        checked += 1
    assert checked >= 4
    # frame 4: A's detection 5 px lower -> HIoU 75 / 85; B's 10 px lower -> 70 / 90 (the predicted boxes stand)
    high, low = last
    assert high[1].shape == (2, 1) and low[1].shape == (1, 1)
    np.testing.assert_allclose(height_iou(high[2], high[3])[0, 0], 75.0 / 85.0, atol=1e-3)
    np.testing.assert_allclose(height_iou(low[2], low[3])[0, 0], 70.0 / 90.0, atol=1e-3)


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_the_fused_first_cost_is_one_minus_iou_hiou_score(host, tmp_path):
    """``1 - IoU x HIoU x score`` on both hosts' first-association cost (their score fusion on)."""
    from boxmot.trackers.box.botsort.track import STrack as BSTrack
    from boxmot.trackers.box.bytetrack.track import STrack as BTTrack

    t = Driver(host, None, tmp_path).build(ON)
    rows = np.array([_row(100.0, 300.0, 0.9), _row(110.0, 330.0, 0.6)], dtype=np.float32)
    make = BTTrack if host == "boxmot-bytetrack" else BSTrack
    kw = dict(max_obs=t.max_obs, id_allocator=t.id_allocator)
    tracks = [make(np.append(rows[0], 0.0), **kw)]
    dets = [make(np.append(r, i), **kw) for i, r in enumerate(rows)]
    cost = t._fused_association_cost(tracks, dets) if host == "boxmot-bytetrack" \
        else t._first_association_cost(tracks, dets)
    plain = 1.0 - type(t)._st_base.association_distance(t, tracks, dets)
    hiou = height_iou(rows[:1, :4], rows[:, :4])
    np.testing.assert_allclose(cost, 1.0 - plain * hiou * rows[:, 4], rtol=1e-6, atol=1e-6)
    assert hiou[0, 0] == 1.0 and 0.0 < hiou[0, 1] < 1.0


@pytest.mark.parametrize("host", ["boxmot-bytetrack", "boxmot-botsort"])
def test_off_by_default_the_host_output_bit_for_bit_on_bundled_data(host, tmp_path):
    """MOT17-05 val half (bundled detections), 200 frames: a patch with every module off and the option at its
    default gives the unpatched host's output bit for bit; with the option on the output changes."""
    frames, _ = real_frames(200)
    drv = Driver(host, None, tmp_path)
    assert SocialTrackConfig().height_modulated_iou is False
    base, off, on = drv.build(None, patched=False), drv.build(OFF), drv.build(ON)
    outs = {k: [drv.feed(t, f, raw=True) for f in frames] for k, t in (("base", base), ("off", off), ("on", on))}
    for a, b in zip(outs["base"], outs["off"]):
        np.testing.assert_array_equal(a, b)
    assert any(a.shape != b.shape or not np.array_equal(a, b) for a, b in zip(outs["base"], outs["on"]))


def test_config_validation_and_where_the_presets_take_it(tmp_path):
    with pytest.raises(ValueError, match="height_modulated_iou"):
        SocialTrackConfig(height_modulated_iou="true")
    with pytest.raises(ValueError, match="height_modulated_iou"):
        SocialTrackConfig(height_modulated_iou=1)
    assert SocialTrackConfig.from_dict({"height_modulated_iou": True}).height_modulated_iou is True
    # "plus" takes it on boxmot ByteTrack, not on BotSort ("crossing" does), nor on the hosts that do not wire it
    assert Driver("boxmot-bytetrack", None, tmp_path).build("plus").socialtrack.config.height_modulated_iou is True
    assert Driver("boxmot-botsort", None, tmp_path).build("plus").socialtrack.config.height_modulated_iou is False
    assert Driver("boxmot-botsort", None, tmp_path).build("crossing").socialtrack.config.height_modulated_iou is True
    elsewhere = Driver("ultralytics-bytetrack", None, tmp_path).build("crossing")
    assert elsewhere.socialtrack.config.height_modulated_iou is False


@pytest.mark.parametrize("host", ["ultralytics-bytetrack", "ultralytics-botsort", "official-bytetrack",
                                  "trackers-bytetrack", "trackers-botsort"])
def test_hosts_that_do_not_wire_it_refuse_it_by_name(host, official_modules, tmp_path):
    drv = Driver(host, official_modules, tmp_path)
    with pytest.raises(ValueError, match="height_modulated_iou"):
        drv.build(ON)


