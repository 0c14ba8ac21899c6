"""SocialTrack+ on the ultralytics, official and trackers adapters (docs/plus.md): the camera-aware switches
decided at patch time and the "plus" preset on bundled real data. ``Driver`` builds, feeds and reads each host
(the other host test files use it too).
"""
from __future__ import annotations

import copy
import importlib
import importlib.util
import pickle
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from socialtrack_plugins.config import SocialTrackConfig

HERE = Path(__file__).resolve().parent

IMG_SHAPE = (1080, 1920)
HOSTS = ["ultralytics-bytetrack", "ultralytics-botsort", "official-bytetrack", "official-botsort",
         "trackers-bytetrack", "trackers-botsort"]


# ------------------------------------------------------------------------------------------------------------------
# one driver per host: build (patched), feed (N, 6) [x1, y1, x2, y2, score, cls] rows
# ------------------------------------------------------------------------------------------------------------------
_ospec = importlib.util.spec_from_file_location("_socialtrack_test_official", HERE / "test_official.py")
_official = importlib.util.module_from_spec(_ospec)
_ospec.loader.exec_module(_official)
official_modules = _official.hosts  # fixture: freshly imported official stand-in modules (.bt, .bs)


def _ultra_args(**extra):
    from ultralytics.utils import IterableSimpleNamespace

    return IterableSimpleNamespace(**{
        "track_high_thresh": 0.6, "track_low_thresh": 0.1, "new_track_thresh": 0.7, "track_buffer": 30,
        "match_thresh": 0.8, "fuse_score": True, "gmc_method": "none", "proximity_thresh": 0.5,
        "appearance_thresh": 0.8, "with_reid": False, "model": "auto", **extra})


def _gmc_file(tmp_path: Path, warps: np.ndarray) -> str:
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
                return ad.patch(BYTETracker(_ultra_args()), config=config, **kw)
            t = BOTSORT(_ultra_args(gmc_method="sparseOptFlow" if cmc_on else "none"))
            if warps is not None:
                from socialtrack_plugins.data.gmc import FileCMC

                kw["camera_motion"] = FileCMC(np.asarray(warps))
            return ad.patch(t, config=config, **kw)
        if self.family == "official":
            if self.kind == "bytetrack":
                args = SimpleNamespace(track_thresh=0.6, track_buffer=30, match_thresh=0.9, mot20=False)
                return ad.patch(self.modules.bt.BYTETracker(args), config=config, **kw)
            on = warps is not None or cmc_on
            name = _gmc_file(self.tmp_path, warps if warps is not None else np.eye(2, 3)[None]) if on else "x"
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


@pytest.fixture
def driver(request, official_modules, tmp_path):
    return Driver(request.param, official_modules, tmp_path)


# ------------------------------------------------------------------------------------------------------------------
# the camera-aware switches
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("driver", HOSTS, indirect=True)
def test_camera_aware_switches_decided_at_patch_time(driver):
    # STMP on, so that its camera switch shows; host_own_on cleared: the preset's options on every host
    plus = SocialTrackConfig.preset("plus").replace(stmp=True, host_own_on="")
    plain = driver.build(plus)
    assert plain.socialtrack.mode == "adaptive" and plain.socialtrack.config.stmp
    decay = plus.replace(lost_velocity_decay_with_cmc=0.9)
    assert driver.build(decay).socialtrack.config.lost_velocity_decay == plus.lost_velocity_decay
    noise = plus.replace(std_weight_velocity=1 / 160, std_weight_velocity_with_cmc=1 / 480)
    kept = driver.build(noise).socialtrack
    assert kept.config.std_weight_velocity == kept.kf._std_weight_velocity == 1 / 160
    assert driver.build(SocialTrackConfig(vackf=False, gmcs=False, stmp=False,
                                          std_weight_velocity_with_cmc=1 / 480)).socialtrack.mode == "host"
    # std_weight_velocity_hosts: the weight on the hosts it names (by adapter or host name), 1/160 elsewhere
    here = driver.build(plus).socialtrack.host
    for hosts, weight in ((here, 1 / 640), (here.partition(".")[0], 1 / 640), ("", 1 / 640),
                          ("ultralytics.BOTSORT" if not here.startswith("ultralytics.") else "boxmot", 1 / 160)):
        cfg = plus.replace(std_weight_velocity=1 / 640, std_weight_velocity_hosts=hosts,
                           std_weight_velocity_with_cmc=0.0)
        st = driver.build(cfg).socialtrack
        assert st.config.std_weight_velocity == st.kf._std_weight_velocity == weight, hosts
    if driver.kind == "bytetrack":
        return
    for source in (dict(cmc_on=True), dict(warps=np.repeat(np.eye(2, 3)[None], 3, axis=0))):
        cmc = driver.build(plus, **source)
        assert cmc.socialtrack.mode == "linear" and not cmc.socialtrack.config.stmp, source
        assert driver.build(decay, **source).socialtrack.config.lost_velocity_decay == pytest.approx(0.9)
        st = driver.build(noise, **source).socialtrack
        assert st.config.std_weight_velocity == st.kf._std_weight_velocity == 1 / 480, source
        assert st.config.std_weight_velocity_with_cmc == 0.0
        # with every module off the weight still reaches a filter: the host's own would ignore it
        bare = driver.build(SocialTrackConfig(vackf=False, gmcs=False, stmp=False,
                                              std_weight_velocity_with_cmc=1 / 480), **source).socialtrack
        assert bare.mode == "linear" and bare.kf._std_weight_velocity == 1 / 480, source


def test_ultralytics_constructor_decides_the_camera_switches_from_gmc_method():
    pytest.importorskip("ultralytics")
    from socialtrack_plugins.adapters.ultralytics import SocialBOTSORT

    plus = SocialTrackConfig.preset("plus").replace(stmp=True)
    assert SocialBOTSORT(_ultra_args(gmc_method="sparseOptFlow"), config=plus).socialtrack.mode == "linear"
    t = SocialBOTSORT(_ultra_args(gmc_method="none"), config=plus)
    assert t.socialtrack.mode == "adaptive" and t.socialtrack.config.stmp


# ------------------------------------------------------------------------------------------------------------------
# the plus preset on bundled real data (MOT17-05 val half, 200 frames; BoT-SORT hosts with its GMC warps)
# ------------------------------------------------------------------------------------------------------------------
def _real(n: int = 200):
    from socialtrack_plugins.data import iter_frames, to_tracker_input
    from socialtrack_plugins.evaluation.datasets import load_mot17

    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    frames = [to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(seq.detections, n)]
    return frames, np.asarray(seq.warps)[:n]


@pytest.mark.parametrize("all_parts", [False, True], ids=["plus", "plus_all_parts"])
@pytest.mark.parametrize("driver", HOSTS, indirect=True)
def test_plus_preset_on_real_data_finite_unique_ids_copy_pickle(driver, all_parts):
    frames, warps = _real()
    cfg = SocialTrackConfig.preset("plus")
    if all_parts:  # its STMP on too, on every host (host_own_on cleared)
        cfg = cfg.replace(stmp=True, host_own_on="")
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
    # the decay runs where the resolved config has one (not on a camera-motion host: PRESETS["plus"])
    assert (t.socialtrack.stats.get("decayed", 0) > 0) == (t.socialtrack.config.lost_velocity_decay < 1.0)
    for other in (b, c):
        if counter is not None:
            counter._count = count  # the copies continue from the same global id counter
        again = run(other, frames[100:])
        assert all(np.array_equal(x, y) for x, y in zip(rest, again))
