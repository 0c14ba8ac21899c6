"""Official protocol settings, the output filter, FileCMC, the batched official camera motion and +1-pixel IoU,
and the bundled data (also against the full ../shared data, an extra check, where it is present)."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.data.mot import MOT17_VAL_SEQUENCES, read_detections, read_seqinfo, split_half
from socialtrack_plugins.evaluation.datasets import BUNDLED_MOT17, load_mot17
from socialtrack_plugins.evaluation.hosts import Emulation, FileCMC, iou_plus_one, official_camera_motion
from socialtrack_plugins.evaluation.protocols import BOTSORT_MOT17, BYTETRACK_MOT17

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "MOT17"


def test_official_settings():
    b, s = BYTETRACK_MOT17, BOTSORT_MOT17
    assert (b.track_high_thresh, b.new_track_thresh, b.match_thresh, b.min_box_area) == (0.6, 0.7, 0.9, 100)
    assert (s.track_high_thresh, s.track_low_thresh, s.new_track_thresh, s.match_thresh, s.min_box_area) == (
        0.6, 0.1, 0.7, 0.8, 10)
    assert s.camera_motion and not b.camera_motion and b.skip_empty_frames
    assert [b.buffer_for(n) for n in ("MOT17-02-FRCNN", "MOT17-05-FRCNN", "MOT17-13-FRCNN")] == [30, 14, 25]


def test_output_filter():
    tlwh = np.array([[0, 0, 10, 10.0],   # area 100: not > 100 -> dropped
                     [0, 0, 10, 10.1],   # kept
                     [0, 0, 17, 10.5],   # w/h 1.619 > 1.6 -> dropped
                     [0, 0, 16, 10.0],   # w/h = 1.6: kept (official drops only > 1.6)
                     [0, 0, 5, 0.0]])    # zero height -> dropped (area)
    assert BYTETRACK_MOT17.filter_output(tlwh).tolist() == [False, True, False, True, False]
    assert BOTSORT_MOT17.filter_output(np.array([[0, 0, 3, 4.0]])).tolist() == [True]  # area 12 > 10


def test_file_cmc_order_and_errors():
    w = np.tile(np.eye(2, 3), (3, 1, 1))
    w[:, 0, 2] = [0.0, 1.0, 2.0]
    c = FileCMC(w)
    assert [c.apply(None, None)[0, 2] for _ in range(3)] == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match="has 3 lines"):
        c.apply()
    c.seek(1)
    assert c.apply()[0, 2] == 1.0
    c.reset()
    assert c.apply()[0, 2] == 0.0
    with pytest.raises(ValueError, match=r"\(F, 2, 3\)"):
        FileCMC(np.eye(3))


class _T:
    def __init__(self, m, c):
        self.mean, self.covariance = m, c


def test_official_camera_motion_matches_per_track_formula():
    rng = np.random.default_rng(0)
    warp = np.array([[0.99, -0.02, 3.0], [0.02, 0.99, -1.5]])
    tracks, refs = [], []
    for _ in range(5):
        m = rng.normal(size=8) * 50
        a = rng.normal(size=(8, 8))
        c = a @ a.T
        tracks.append(_T(m.copy(), c.copy()))
        R8 = np.zeros((8, 8))
        for k in range(4):  # the official loop-free kron written out block by block
            R8[2 * k:2 * k + 2, 2 * k:2 * k + 2] = warp[:, :2]
        mm = R8 @ m
        mm[:2] += warp[:, 2]
        refs.append((mm, R8 @ c @ R8.T))
    official_camera_motion(tracks, warp)
    for t, (m, c) in zip(tracks, refs):
        np.testing.assert_allclose(t.mean, m, rtol=1e-12)
        np.testing.assert_allclose(t.covariance, c, rtol=1e-12)


def test_iou_plus_one():
    a = np.array([[0, 0, 9, 9.0]])           # 10x10 pixels in the +1 convention
    b = np.array([[5, 0, 14, 9.0], [20, 20, 30, 30.0]])
    np.testing.assert_allclose(iou_plus_one(a, b), [[50 / 150, 0.0]])


def test_emulation_validation():
    with pytest.raises(ValueError, match="Emulation.cmc"):
        Emulation(cmc="x")


def test_bundle_manifest_and_size():
    root = BUNDLED_MOT17.parent
    lines = (root / "MANIFEST.sha256").read_text().split("\n")
    files = [ln.split("  ", 1) for ln in lines if ln]
    # the MOT17 val-half part of the bundle (the bundle also carries train-half, UAVDT and DanceTrack subsets,
    # pinned by tests/data/test_bundled.py)
    val_parts = ("MOT17/val_half/", "MOT17/detections/yolox_x_ablation_valhalf/", "MOT17/gmc/MOT17_ablation/",
                 "MOT17/seqmaps/MOT17-val_half.txt")
    files = [(d, rel) for d, rel in files if rel.startswith(val_parts)]
    assert len(files) == 29
    total = 0
    for digest, rel in files:
        p = root / rel
        assert hashlib.sha256(p.read_bytes()).hexdigest() == digest, rel
        total += p.stat().st_size
    assert total < 15 * 2**20
    assert (root / "README.md").read_text().count("CC BY-NC-SA 3.0") >= 1


def test_bundle_loads_and_keeps_every_used_detection():
    seqs = load_mot17()
    assert [s.name for s in seqs] == list(MOT17_VAL_SEQUENCES)
    for s in seqs:
        assert s.detections[:, 6].min() >= 0.1 and s.warps.shape == (s.length, 2, 3)
        assert set(np.unique(s.detections[:, 0]).astype(int)) == set(range(1, s.length + 1))


@pytest.mark.skipif(not SHARED.is_dir(), reason="extra: needs the full ../shared data (the full-sequence "
                    "detections, to check the bundle was cut from them)")
def test_bundle_equals_split_of_full_detections():
    """The bundled val-half detections = the full-sequence file split with the half rule, score >= 0.1."""
    for name in MOT17_VAL_SEQUENCES:
        full = read_seqinfo(SHARED / "train" / name)
        ref = split_half(read_detections(SHARED / "detections" / "yolox_x_ablation" / f"{name[:8]}.txt"),
                         full.length, "val_half")
        ref = ref[ref[:, 6] >= 0.1]
        ours = read_detections(BUNDLED_MOT17 / "detections" / "yolox_x_ablation_valhalf" / f"{name[:8]}.txt")
        np.testing.assert_array_equal(ours, ref)
    a = load_mot17(SHARED, ["MOT17-05-FRCNN"])[0]  # the full layout is accepted too
    b = load_mot17(None, ["MOT17-05-FRCNN"])[0]
    assert len(a.detections) > len(b.detections)  # it keeps scores < 0.1
    np.testing.assert_array_equal(a.detections[a.detections[:, 6] >= 0.1], b.detections)


def test_profile_paths_are_made_relative():
    from socialtrack_plugins.evaluation.speed import _relative_paths

    root = str(Path(__file__).resolve().parents[2])
    t = f"1 0.1 {root}/.venv/lib/python3.11/site-packages/boxmot/x.py:3(f)\n2 0.2 {root}/socialtrack_plugins/a.py:1(g)"
    out = _relative_paths(t)
    assert "site-packages/boxmot/x.py:3(f)" in out and " socialtrack_plugins/a.py:1(g)" in out and root not in out


@pytest.mark.parametrize("cmc", ["host", "official"])
def test_patched_rows_use_the_baselines_camera_motion_formula(cmc):
    pytest.importorskip("boxmot")
    from socialtrack_plugins.adapters._common import get_options
    from socialtrack_plugins.evaluation.hosts import RowSpec, TrackerRunner

    (seq,) = load_mot17(sequences=["MOT17-09-FRCNN"])
    for row in (RowSpec("vackf", "BoT-SORT+VACKF", vackf=True, patched=True), RowSpec("baseline", "BoT-SORT")):
        runner = TrackerRunner("boxmot", BOTSORT_MOT17, seq, row, emulation=Emulation(cmc=cmc))
        assert get_options(runner.tracker).cmc == cmc
        assert runner.tracker.cmc is runner.cmc  # the runner's FileCMC, installed by the adapter
