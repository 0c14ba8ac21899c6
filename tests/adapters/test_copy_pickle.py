"""A patched tracker is an object like any other: ``copy.deepcopy`` mid-sequence gives an independent tracker that
continues exactly as the original, ``pickle`` round-trips the patch, and ``register()`` / ``unregister()`` leave
trackers patched with ``patch()`` alone. On real data: the bundled MOT17 val half (MOT17-02, 200 frames, YOLOX-X
detections, BoT-SORT GMC warps), every module on (VACKF + GMCS + shipped STMP weights), for boxmot, ultralytics
and the official stand-in layouts.

Reference for "continues identically": the original tracker's own continuation over the same frames (it runs
first; the copy runs afterwards from the copied state, so a copy that shared state with the original would give
different output). Hosts with a process-global track-id counter (ultralytics, official) have the counter put back
to its value at the copy before the copy runs.
"""
from __future__ import annotations

import copy
import importlib
import pickle
import sys
from functools import lru_cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from socialtrack_plugins.data import iter_frames, to_tracker_input
from socialtrack_plugins.data.gmc import FileCMC
from socialtrack_plugins.evaluation.datasets import BUNDLED_MOT17, load_mot17

SEQ = "MOT17-02-FRCNN"
N, CUT = 200, 100
STANDIN = Path(__file__).resolve().parent / "official_standin"


@lru_cache(maxsize=None)
def _data():
    (seq,) = load_mot17(None, [SEQ])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, N)]
    assert len(frames) == N and all(len(f) for f in frames)
    return frames, (seq.height, seq.width), seq.warps


class _Host:
    """One host flavour: ``make()`` a patched tracker, ``step(tracker, dets)`` -> (K, 6) output array, and the
    process-global id counter class (or None)."""

    def __init__(self, make, step, counter=None, adapter=None):
        self.make, self.step, self.counter, self.adapter = make, step, counter, adapter

    def count(self):
        return None if self.counter is None else self.counter._count

    def set_count(self, value):
        if self.counter is not None:
            self.counter._count = value


def _boxmot(kind: str) -> _Host:
    pytest.importorskip("boxmot")
    from boxmot import BotSort, ByteTrack

    from socialtrack_plugins.adapters import boxmot as ad

    _, _, warps = _data()

    def make():
        if kind == "bytetrack":
            t = ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1)
            return ad.patch(t, new_track_thresh=0.7, config="paper")
        t = BotSort(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7, match_thresh=0.8,
                    use_cmc=False, fuse_first_associate=True, use_embeddings=False)
        return ad.patch(t, camera_motion=FileCMC(warps), config="paper")

    def step(t, dets):
        out = np.asarray(t.update(dets), dtype=np.float64)
        return out.reshape(-1, out.shape[1] if out.ndim == 2 else 8)

    return _Host(make, step, adapter=ad)


def _ultralytics(kind: str) -> _Host:
    pytest.importorskip("ultralytics")
    from ultralytics.engine.results import Boxes
    from ultralytics.trackers.basetrack import BaseTrack
    from ultralytics.trackers.bot_sort import BOTSORT
    from ultralytics.trackers.byte_tracker import BYTETracker
    from ultralytics.utils import IterableSimpleNamespace

    from socialtrack_plugins.adapters import ultralytics as ad

    _, shape, warps = _data()
    args = IterableSimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                   track_buffer=30, match_thresh=0.8, fuse_score=True, gmc_method=None,
                                   proximity_thresh=0.5, appearance_thresh=0.25, with_reid=False, model="auto")
    img = np.zeros((1, 1, 3), dtype=np.uint8)

    def make():
        if kind == "bytetrack":
            return ad.patch(BYTETracker(args), config="paper")
        return ad.patch(BOTSORT(args), camera_motion=FileCMC(warps), config="paper")

    def step(t, dets):
        out = t.update(Boxes(dets, shape), img if kind == "botsort" else None)
        return np.asarray(out, dtype=np.float64).reshape(len(out), -1)

    return _Host(make, step, counter=BaseTrack, adapter=ad)


@pytest.fixture
def standin():
    """The official stand-in modules, freshly imported for the test and removed afterwards."""
    names = ("standin_core", "yolox", "tracker")

    def drop():
        for name in list(sys.modules):
            if name in names or name.startswith(("yolox.", "tracker.")):
                del sys.modules[name]

    drop()
    sys.path.insert(0, str(STANDIN))
    try:
        yield SimpleNamespace(bt=importlib.import_module("yolox.tracker.byte_tracker"),
                              bs=importlib.import_module("tracker.bot_sort"))
    finally:
        sys.path.remove(str(STANDIN))
        drop()


def _official(kind: str, mods) -> _Host:
    from socialtrack_plugins.adapters import official as ad

    _, shape, _ = _data()
    gmc_file = str(BUNDLED_MOT17 / "gmc" / "MOT17_ablation" / f"GMC-{SEQ[:8]}.txt")
    if kind == "bytetrack":
        module = mods.bt
        args = SimpleNamespace(track_thresh=0.6, track_buffer=30, match_thresh=0.9, mot20=False)
    else:
        module = mods.bs
        args = SimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7, track_buffer=30,
                               match_thresh=0.8, mot20=False, proximity_thresh=0.5, appearance_thresh=0.25,
                               with_reid=False, cmc_method="file", name=gmc_file, ablation=True)
    cls = module.BYTETracker if kind == "bytetrack" else module.BoTSORT

    def make():
        return ad.patch(cls(args), config="paper")

    def step(t, dets):
        d = dets[:, :5].astype(np.float64)
        out = t.update(d, shape, shape) if kind == "bytetrack" else t.update(d, None)
        return np.array([[*x.tlwh, x.track_id, x.score] for x in out], dtype=np.float64).reshape(-1, 6)

    counter = importlib.import_module(module.__name__.rsplit(".", 1)[0] + ".basetrack").BaseTrack
    return _Host(make, step, counter=counter, adapter=ad)


def _host(name: str, request) -> _Host:
    family, kind = name.split("-")
    if family == "boxmot":
        return _boxmot(kind)
    if family == "ultralytics":
        return _ultralytics(kind)
    return _official(kind, request.getfixturevalue("standin"))


HOSTS = ["boxmot-bytetrack", "boxmot-botsort", "ultralytics-bytetrack", "ultralytics-botsort",
         "official-bytetrack", "official-botsort"]


def _run(host: _Host, tracker, frames) -> list[np.ndarray]:
    return [host.step(tracker, f) for f in frames]


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        assert x.shape == y.shape and np.array_equal(x, y), f"frame {k}: outputs differ"


def _stats(t) -> dict:
    return dict(t.socialtrack.stats)


@pytest.mark.parametrize("name", HOSTS)
def test_deepcopy_and_pickle_mid_sequence_continue_identically(name, request):
    host = _host(name, request)
    frames, _, _ = _data()
    a = host.make()
    _run(host, a, frames[:CUT])
    b = copy.deepcopy(a)
    c = pickle.loads(pickle.dumps(a))
    for other in (b, c):
        assert type(other) is type(a) and host.adapter.is_patched(other)
        assert other.socialtrack is not a.socialtrack and other.socialtrack.handler is not a.socialtrack.handler
        assert other.kalman_filter is other.socialtrack.kf and other.kalman_filter is not a.kalman_filter
    count = host.count()
    rest = _run(host, a, frames[CUT:])
    stats = _stats(a)
    assert stats["gmcs"] > 0 and stats["stmp"] > 0  # the handler really ran on these frames
    for other in (b, c):
        host.set_count(count)
        _same(rest, _run(host, other, frames[CUT:]))
        assert _stats(other) == stats


@pytest.mark.parametrize("name", HOSTS)
def test_register_unregister_leave_patched_trackers_alone(name, request):
    host = _host(name, request)
    frames, _, _ = _data()
    count0 = host.count()
    ref = _run(host, host.make(), frames)
    host.set_count(count0)
    t = host.make()
    cls = type(t)
    first = _run(host, t, frames[:CUT])
    host.adapter.register()
    mid = _run(host, t, frames[CUT:CUT + 20])
    host.adapter.unregister()
    last = _run(host, t, frames[CUT + 20:])
    assert type(t) is cls and host.adapter.is_patched(t)
    _same(ref, first + mid + last)
