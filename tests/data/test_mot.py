"""MOTChallenge I/O against real data the repository ships: the bundled MOT17 halves (``benchmarks/data``) and the
full-sequence BoT-SORT camera-motion file of MOT17-04 (``tests/data/fixtures``, see its README)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from socialtrack_plugins.data import (
    iter_frames,
    read_detections,
    read_gmc,
    read_gt,
    read_seqinfo,
    split_half,
    to_tracker_input,
    val_half_offset,
)
from socialtrack_plugins.data.bundled import mot17_split

FIXTURES = Path(__file__).resolve().parent / "fixtures"
VAL, TRAIN = mot17_split("val-half"), mot17_split("train-half")


def _order(a: np.ndarray) -> np.ndarray:
    return a[np.lexsort((a[:, 1], a[:, 0]))][:, :8]


@pytest.mark.parametrize("seq", ["MOT17-05-FRCNN", "MOT17-09-FRCNN"])
def test_split_half_reproduces_the_published_halves(seq):
    """The bundled train half (frames 1..h, unchanged) and the published val half (frames h+1..N renumbered from 1,
    a separate source: the ByteTrack ``gt_val_half`` convention) joined back into the full sequence; split_half of
    that full GT must give each half again, and the half point must be val_half_offset(N)."""
    train, val = read_gt(TRAIN.gt / seq / "gt" / "gt.txt"), read_gt(VAL.gt / seq / "gt" / "gt.txt")
    h, n_val = read_seqinfo(TRAIN.gt / seq).length, read_seqinfo(VAL.gt / seq).length
    n = h + n_val
    assert val_half_offset(n) == h
    full = np.concatenate([train, val + np.r_[h, np.zeros(val.shape[1] - 1)]])
    np.testing.assert_allclose(_order(split_half(full, n, "val_half")), _order(val))
    np.testing.assert_allclose(_order(split_half(full, n, "train_half")), _order(train))


def test_gmc_ablation_file_is_the_val_half_of_the_full_file():
    full = read_gmc(FIXTURES / "GMC-MOT17-04.txt")
    val = read_gmc(VAL.gmc / "GMC-MOT17-04.txt")
    off = val_half_offset(1050)
    np.testing.assert_allclose(val[1:], full[1 + off : off + len(val)], atol=1e-6)
    np.testing.assert_allclose(val[0], np.eye(2, 3))
    np.testing.assert_allclose(read_gmc(TRAIN.gmc / "GMC-MOT17-04.txt"), full[:off], atol=1e-6)  # train half: verbatim


def test_iter_frames_yields_every_frame_including_empty_ones():
    rows = np.array([[3, 0, 1, 2, 3, 4, 0.9], [1, 0, 1, 2, 3, 4, 0.8], [3, 1, 5, 6, 7, 8, 0.7]], float)
    frames = list(iter_frames(rows, 4))
    assert [f for f, _ in frames] == [1, 2, 3, 4]
    assert [len(r) for _, r in frames] == [1, 0, 2, 0]


def test_to_tracker_input_converts_tlwh_to_xyxy():
    rows = np.array([[1, 0, 10.0, 20.0, 5.0, 8.0, 0.9]])
    np.testing.assert_allclose(to_tracker_input(rows, cls=2), [[10, 20, 15, 28, 0.9, 2]])


def test_bad_files_raise_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.txt"):
        read_detections(tmp_path / "missing.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("1,2,3\n")
    with pytest.raises(ValueError, match="at least 6"):
        read_gt(bad)
    with pytest.raises(ValueError, match="half"):
        split_half(np.zeros((0, 7)), 10, "test")
