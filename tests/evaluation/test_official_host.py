"""``--host official`` in the evaluation runner (through the in-repo stand-in here) and the speed tables' presets."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.evaluation import ablation as A
from socialtrack_plugins.evaluation.datasets import load_mot17, slice_sequence
from socialtrack_plugins.evaluation.hosts import OFFICIAL_STANDIN_LABEL, Emulation, TrackerRunner, official_modules
from socialtrack_plugins.evaluation.protocols import PROTOCOLS
from socialtrack_plugins.evaluation.speed import preset_table
from socialtrack_plugins.data import iter_frames, to_tracker_input


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    (s,) = load_mot17(None, ["MOT17-05-FRCNN"], split="val-half")
    return slice_sequence(s, 40, tmp_path_factory.mktemp("gt"))


def _drive(runner, seq):
    return [runner.step(f, to_tracker_input(rows)) for f, rows in iter_frames(seq.detections, seq.length)]


def test_official_modules_fall_back_to_the_standin():
    bt, bs, source = official_modules()
    assert source == OFFICIAL_STANDIN_LABEL
    assert "official_standin" in Path(bt.__file__).parts and "official_standin" in Path(bs.__file__).parts


@pytest.mark.parametrize("tracker", ["bytetrack", "botsort"])
def test_unpatched_runner_is_the_standin_driven_by_hand(seq, tracker):
    # the runner's official tracker, fed frame by frame, gives what the stand-in gives when driven directly with
    # the same settings (ByteTrack: update(dets, img_info, img_size); BoT-SORT: update(dets, img) with file GMC)
    proto = PROTOCOLS[tracker]
    runner = TrackerRunner("official", proto, seq, A.ROWS[0], emulation=Emulation())
    got = _drive(runner, seq)
    bt, bs, _ = official_modules()
    from types import SimpleNamespace

    from socialtrack_plugins.data.gmc import FileCMC

    if tracker == "bytetrack":
        ref = bt.BYTETracker(SimpleNamespace(track_thresh=0.6, track_buffer=proto.buffer_for(seq.name),
                                             match_thresh=0.9, mot20=False))
    else:
        ref = bs.BoTSORT(SimpleNamespace(track_high_thresh=0.6, track_low_thresh=0.1, new_track_thresh=0.7,
                                         track_buffer=proto.buffer_for(seq.name), match_thresh=0.8, mot20=False,
                                         proximity_thresh=0.5, appearance_thresh=0.25, with_reid=False,
                                         cmc_method="none", name=seq.name, ablation=True))
        ref.gmc = FileCMC(seq.warps)
    shape = (seq.height, seq.width)
    n_out = 0
    first: dict = {}, {}  # ids renumbered by first appearance (the official id counter is process-global)
    for (tlwh, ids, scores), (_, rows) in zip(got, iter_frames(seq.detections, seq.length)):
        d = to_tracker_input(rows)[:, :5].astype(np.float64)
        out = ref.update(d, shape, shape) if tracker == "bytetrack" else ref.update(d, None)
        np.testing.assert_allclose(tlwh, np.array([t.tlwh for t in out]).reshape(-1, 4), rtol=0, atol=1e-9)
        assert [first[0].setdefault(i, len(first[0])) for i in ids.tolist()] == \
            [first[1].setdefault(t.track_id, len(first[1])) for t in out]
        n_out += len(out)
    assert n_out > 100


def test_patched_official_runner_runs_the_handler(seq):
    runner = TrackerRunner("official", PROTOCOLS["botsort"], seq, A.select_rows(["full"])[0], emulation=Emulation())
    _drive(runner, seq)
    stats = runner.stats()
    assert stats["frames"] == seq.length and stats["gmcs"] + stats["stmp"] > 0
    assert runner.tracker.gmc is runner.cmc and runner.cmc.index == seq.length  # one warp per frame, in order


def test_preset_table_has_both_presets_per_sequence():
    res = {"bytetrack": {
        "baseline": {"fps": 100.0, "per_sequence": {"MOT17-02-FRCNN": 120.0, "MOT17-05-FRCNN": 80.0}},
        "full": {"fps": 90.0, "per_sequence": {"MOT17-02-FRCNN": 114.0, "MOT17-05-FRCNN": 60.0}},
        "plus": {"fps": 80.0, "per_sequence": {"MOT17-02-FRCNN": 96.0, "MOT17-05-FRCNN": 56.0}},
    }}
    text = "\n".join(preset_table(res, ["bytetrack"], "boxmot"))
    assert "| full (paper) FPS | full (paper) x | plus FPS | plus x |" in text
    assert "| **all sequences** | 100 | 90 | 0.90 | 80 | 0.80 |" in text
    assert "| MOT17-05 | 80 | 60 | 0.75 | 56 | 0.70 |" in text
    assert "Worst sequence: full (paper) 0.75, plus 0.70" in text
    del res["bytetrack"]["plus"]
    assert "plus x" not in "\n".join(preset_table(res, ["bytetrack"], "boxmot"))
