"""The camera-pan stand-in (``evaluation.camera_pan``) on a bundled MOT17 train-half sequence: the offsets stay in
their ranges, every kept box moves by its frame's offset, rows that leave the image are dropped, and the composed
warps carry a point the way the real warp and the pan together do."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.evaluation.camera_pan import PanParams, pan_offsets, pan_sequence
from socialtrack_plugins.evaluation.datasets import load_mot17
from socialtrack_plugins.evaluation.detection_stats import read_gt


@pytest.fixture(scope="module")
def seq():
    (s,) = load_mot17(sequences=["MOT17-11-FRCNN"], split="train-half")
    assert s.warps is not None
    return s


@pytest.mark.parametrize("width,fps", [(1920, 30.0), (640, 14.0)])
def test_offsets_keep_their_ranges(width, fps):
    p = PanParams(seed=3)
    U = pan_offsets(900, width, fps, p, "MOT17-05-FRCNN")
    v = np.diff(U)
    assert U[0] == 0 and U.shape == (900,)
    assert np.abs(v).max() <= p.speed[1] * width + 1e-9
    assert np.abs(v).max() >= p.speed[0] * width * 0.99  # a pan reached its peak speed
    assert np.ptp(U) <= p.displacement[1] * width + 1e-6
    # the pans go out and back: the offset returns to 0 after each pair
    assert (np.abs(U) < 1e-6).sum() > 10 and (np.abs(v) < 1e-12).sum() > 0.2 * len(v)
    assert np.array_equal(U, pan_offsets(900, width, fps, p, "MOT17-05-FRCNN"))
    assert not np.array_equal(U, pan_offsets(900, width, fps, PanParams(seed=4), "MOT17-05-FRCNN"))


def test_boxes_move_by_the_offset_and_leave_the_image(seq, tmp_path):
    p = PanParams(seed=0, displacement=(0.45, 0.5))
    U = pan_offsets(seq.length, seq.width, seq.frame_rate, p, seq.name)
    out = pan_sequence(seq, p, tmp_path)
    gt0 = np.loadtxt(seq.gt_folder / seq.name / "gt" / "gt.txt", delimiter=",", ndmin=2)
    gt1 = np.loadtxt(out.gt_folder / seq.name / "gt" / "gt.txt", delimiter=",", ndmin=2)
    moved = gt0.copy()
    moved[:, 2] += U[gt0[:, 0].astype(int) - 1]
    cx = moved[:, 2] + moved[:, 4] / 2
    inside = (cx >= 0) & (cx < seq.width)
    assert 0 < (~inside).sum() < len(gt0)  # some rows leave, most stay
    np.testing.assert_allclose(gt1, moved[inside], atol=5e-4)
    d0, d1 = seq.detections, out.detections
    dm = d0.copy()
    dm[:, 2] += U[d0[:, 0].astype(int) - 1]
    dc = dm[:, 2] + dm[:, 4] / 2
    np.testing.assert_array_equal(d1, dm[(dc >= 0) & (dc < seq.width)])
    assert len(read_gt(out.gt_folder, seq.name)) == int((inside & (gt0[:, 6] == 1) & (gt0[:, 7] == 1)).sum())
    assert out.length == seq.length and out.name == seq.name


def test_warps_compose_with_the_pan(seq, tmp_path):
    p = PanParams(seed=1)
    U = pan_offsets(seq.length, seq.width, seq.frame_rate, p, seq.name)
    out = pan_sequence(seq, p, tmp_path)
    rng = np.random.default_rng(0)
    for f in rng.integers(1, seq.length, 20):
        x_prev = rng.uniform(0, 1500, 2)  # a point in frame f (0-based index f - 1) of the real camera
        A = seq.warps[f]
        x_now = A[:, :2] @ x_prev + A[:, 2]  # its place in frame f + 1
        B = out.warps[f]
        panned = B[:, :2] @ (x_prev + [U[f - 1], 0]) + B[:, 2]
        np.testing.assert_allclose(panned, x_now + [U[f], 0], atol=1e-9)


@pytest.mark.parametrize("change,word", [({"speed": (0.0, 0.01)}, "speed"), ({"speed": (0.02, 0.01)}, "speed"),
                                         ({"displacement": (-0.1, 0.2)}, "displacement"),
                                         ({"rest_s": (1.0, float("inf"))}, "rest_s"),
                                         ({"ramp_s": float("nan")}, "ramp_s")])
def test_bad_parameters_are_refused(change, word):
    with pytest.raises(ValueError, match=word):
        PanParams(**change)
