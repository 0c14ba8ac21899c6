"""Test drivers shared by the test folders (imported by name: pytest's ``pythonpath`` holds this folder).

``Driver`` builds, feeds and reads each host through its adapter; ``standin_modules`` imports the official
ByteTrack / BoT-SORT stand-in layouts (``adapters/official_standin``); ``real_frames`` gives bundled real MOT17
frames.
"""
from __future__ import annotations

import gc
import importlib
import sys
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

STANDIN = Path(__file__).resolve().parent / "adapters" / "official_standin"
_STANDIN_MODULES = ("standin_core", "yolox", "tracker")


def drop_standin_modules() -> None:
    """Forget the stand-in modules (the next import loads them afresh, unpatched)."""
    for name in list(sys.modules):
        if name in _STANDIN_MODULES or name.startswith(("yolox.", "tracker.")):
            del sys.modules[name]


@contextmanager
def standin_modules():
    """Freshly imported official stand-in modules (``.bt``: yolox.tracker.byte_tracker, ``.bs``: tracker.bot_sort),
    unpatched; removed again afterwards."""
    drop_standin_modules()
    sys.path.insert(0, str(STANDIN))
    try:
        bt = importlib.import_module("yolox.tracker.byte_tracker")
        bs = importlib.import_module("tracker.bot_sort")
        yield SimpleNamespace(bt=bt, bs=bs)
    finally:
        gc.collect()
        sys.path.remove(str(STANDIN))
        drop_standin_modules()


IMG_SHAPE = (1080, 1920)
HOSTS = ["ultralytics-bytetrack", "ultralytics-botsort", "official-bytetrack", "official-botsort",
         "trackers-bytetrack", "trackers-botsort"]




def ultra_args(**extra):
    from ultralytics.utils import IterableSimpleNamespace

    return IterableSimpleNamespace(**{
        "track_high_thresh": 0.6, "track_low_thresh": 0.1, "new_track_thresh": 0.7, "track_buffer": 30,
        "match_thresh": 0.8, "fuse_score": True, "gmc_method": "none", "proximity_thresh": 0.5,
        "appearance_thresh": 0.8, "with_reid": False, "model": "auto", **extra})


def gmc_file(tmp_path: Path, warps: np.ndarray) -> str:
    """The warps as a BoT-SORT GMC file in the stand-in's layout (frame index, then the 2x3 matrix row-major)."""
    path = tmp_path / "gmc.txt"
    w = np.asarray(warps, dtype=np.float64).reshape(-1, 6)
    np.savetxt(path, np.column_stack([np.arange(len(w)), w]))
    return str(path)


class Driver:
    """Builds, feeds and reads one host through its adapter."""

    def __init__(self, host: str, modules=None, tmp_path: Path | None = None) -> None:
        self.host = host
        self.family, self.kind = host.split("-")
        self.modules, self.tmp_path = modules, tmp_path

    def adapter(self):
        return importlib.import_module(f"socialtrack_plugins.adapters.{self.family}")

    def build(self, config, warps=None, adaptive=None, cmc_on=False, patched=True):
        """A patched tracker (``patched=False``: the host's own); ``warps`` (F, 2, 3): camera motion from these
        warps (BoT-SORT hosts)."""
        if not patched:
            return self.adapter().unpatch(self.build(None, warps=warps, cmc_on=cmc_on))
        ad = self.adapter()
        kw = {} if adaptive is None else {"adaptive": adaptive}
        if self.family == "boxmot":
            pytest.importorskip("boxmot")
            from boxmot import BotSort, ByteTrack

            if self.kind == "bytetrack":
                return ad.patch(ByteTrack(track_thresh=0.6, match_thresh=0.9, track_buffer=30, min_conf=0.1),
                                config=config, **kw)
            t = BotSort(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7, match_thresh=0.8,
                        use_cmc=False, fuse_first_associate=True, use_embeddings=False)
            if warps is not None:
                kw["camera_motion"] = np.asarray(warps)
            return ad.patch(t, config=config, **kw)
        if self.family == "ultralytics":
            pytest.importorskip("ultralytics")
            from ultralytics.trackers.bot_sort import BOTSORT
            from ultralytics.trackers.byte_tracker import BYTETracker

            if self.kind == "bytetrack":
                return ad.patch(BYTETracker(ultra_args()), config=config, **kw)
            t = BOTSORT(ultra_args(gmc_method="sparseOptFlow" if cmc_on else "none"))
            if warps is not None:
                from socialtrack_plugins.data.gmc import FileCMC

                kw["camera_motion"] = FileCMC(np.asarray(warps))
            return ad.patch(t, config=config, **kw)
        if self.family == "official":
            if self.kind == "bytetrack":
                args = SimpleNamespace(track_thresh=0.6, track_buffer=30, match_thresh=0.9, mot20=False)
                return ad.patch(self.modules.bt.BYTETracker(args), config=config, **kw)
            on = warps is not None or cmc_on
            name = gmc_file(self.tmp_path, warps if warps is not None else np.eye(2, 3)[None]) if on else "x"
            args = SimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                   track_buffer=30, match_thresh=0.8, mot20=False, proximity_thresh=0.5,
                                   appearance_thresh=0.25, with_reid=False, cmc_method="file" if on else "none",
                                   name=name, ablation=True)
            return ad.patch(self.modules.bs.BoTSORT(args), config=config, **kw)
        pytest.importorskip("trackers")
        from trackers import BoTSORTTracker, ByteTrackTracker

        if self.kind == "bytetrack":
            return ad.patch(ByteTrackTracker(), config=config, **kw)
        t = BoTSORTTracker(enable_cmc=cmc_on)
        if warps is not None:
            kw["camera_motion"] = np.asarray(warps)
        return ad.patch(t, config=config, **kw)

    def feed(self, tracker, rows: np.ndarray, raw: bool = False):
        """One frame of (N, 6) rows; returns (K, 5) ``[x1, y1, x2, y2, id]`` of the output tracks (``raw``: boxmot
        and ultralytics, the host's whole (K, 8) output, its last column the detection row index)."""
        rows = np.asarray(rows, dtype=np.float32).reshape(-1, 6)
        if self.family == "boxmot":
            out = np.asarray(tracker.update(rows), dtype=np.float64).reshape(-1, 8)
            return out if raw else out[:, :5]
        if self.family == "ultralytics":
            from ultralytics.engine.results import Boxes

            img = np.zeros((2, 2, 3), np.uint8) if self.kind == "botsort" else None
            out = np.asarray(tracker.update(Boxes(rows, IMG_SHAPE), img), dtype=np.float64).reshape(-1, 8)
            return out if raw else out[:, :5]
        if self.family == "official":
            r = rows[:, :5].astype(np.float64)
            out = tracker.update(r, IMG_SHAPE, IMG_SHAPE) if self.kind == "bytetrack" else tracker.update(r, None)
            return np.array([[*t.tlbr, t.track_id] for t in out], dtype=np.float64).reshape(-1, 5)
        import supervision as sv

        dets = sv.Detections(xyxy=np.nan_to_num(rows[:, :4].astype(np.float64)),
                             confidence=rows[:, 4].astype(np.float64), class_id=rows[:, 5].astype(int))
        dets.xyxy[:] = rows[:, :4]  # sv.Detections refuses non-finite boxes when built, not after
        frame = np.zeros((2, 2, 3), np.uint8) if self.kind == "botsort" else None
        out = tracker.update(dets, frame)
        ids = np.asarray(out.tracker_id, dtype=np.float64).reshape(-1, 1)
        res = np.hstack([np.asarray(out.xyxy, dtype=np.float64).reshape(-1, 4), ids])
        return res[res[:, 4] >= 0]  # -1: not confirmed / unmatched low-score rows

    def counter(self):
        """The official hosts' process-global id counter class (``BaseTrack._count``), else None."""
        if self.family != "official":
            return None
        module = self.modules.bt if self.kind == "bytetrack" else self.modules.bs
        return importlib.import_module(module.__name__.rsplit(".", 1)[0] + ".basetrack").BaseTrack


#: every host the drivers know
ALL_HOSTS = ["boxmot-bytetrack", "boxmot-botsort", *HOSTS]


def real_frames(n: int = 200):
    """The first ``n`` frames of MOT17-05's val half (bundled real detections, (N, 6) float32 rows) and its GMC
    warps."""
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, n)]
    return frames, np.asarray(seq.warps)[:n]
