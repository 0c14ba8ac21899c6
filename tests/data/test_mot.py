"""MOTChallenge I/O against the staged, independently verified data in ../shared/data."""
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

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "MOT17"
needs_shared = pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data not present")


@needs_shared
@pytest.mark.parametrize("seq", ["MOT17-05-FRCNN", "MOT17-09-FRCNN"])
def test_split_half_reproduces_the_published_val_half_gt(seq):
    full = read_gt(SHARED / "train" / seq / "gt" / "gt.txt")
    n = read_seqinfo(SHARED / "train" / seq).length
    ours = split_half(full, n, "val_half")
    ref = read_gt(SHARED / "val_half" / seq / "gt" / "gt.txt")
    key = lambda a: a[np.lexsort((a[:, 1], a[:, 0]))][:, :8]  # noqa: E731
    np.testing.assert_allclose(key(ours), key(ref))
    assert read_seqinfo(SHARED / "val_half" / seq).length == n - val_half_offset(n)


@needs_shared
def test_gmc_ablation_file_is_the_val_half_of_the_full_file():
    full = read_gmc(SHARED / "gmc" / "MOTChallenge" / "GMC-MOT17-04.txt")
    val = read_gmc(SHARED / "gmc" / "MOT17_ablation" / "GMC-MOT17-04.txt")
    off = val_half_offset(1050)
    np.testing.assert_allclose(val[1:], full[1 + off : off + len(val)], atol=1e-6)
    np.testing.assert_allclose(val[0], np.eye(2, 3))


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
