"""``socialtrack ablation --postprocess``: offline rows beside the online ones, scored after interpolation."""
from __future__ import annotations

import json

import numpy as np
import pytest

from socialtrack_plugins.evaluation import ablation as A


def test_offline_rows_copy_the_selected_sources_only():
    rows = A.select_rows(["baseline", "vackf", "full"])
    off = A.offline_rows(rows, "gsi")
    assert [r.key for r in off] == ["baseline_gsi", "full_gsi"]
    assert all(r.postprocess == "gsi" and "(offline)" in r.label for r in off)
    assert (off[1].vackf, off[1].gmcs, off[1].stmp) == (rows[2].vackf, rows[2].gmcs, rows[2].stmp)
    with pytest.raises(ValueError, match="postprocess must be"):
        A.offline_rows(rows, "spline")


def test_offline_row_interpolates_the_online_rows_output(tmp_path):
    pytest.importorskip("boxmot")
    pytest.importorskip("trackeval")
    from socialtrack_plugins.cli import main
    from socialtrack_plugins.postprocess import interpolate

    work = tmp_path / "work"
    assert main(["ablation", "--split", "train-half", "--sequences", "MOT17-10-FRCNN", "--frames", "120",
                 "--trackers", "bytetrack", "--rows", "baseline", "--postprocess", "linear", "--workers", "1",
                 "--no-progress", "--no-idsw-analysis", "--out", str(tmp_path / "o"), "--work-dir", str(work)]) == 0
    online = np.loadtxt(work / "boxmot-bytetrack-baseline" / "data" / "MOT17-10-FRCNN.txt", delimiter=",", ndmin=2)
    offline = np.loadtxt(work / "boxmot-bytetrack-baseline_linear" / "data" / "MOT17-10-FRCNN.txt", delimiter=",",
                         ndmin=2)
    expect = interpolate(online[:, :7], max_gap=20, method="linear")
    assert len(offline) > len(online)  # MOT17-10 has gaps to fill
    # both files round to 0.01: the online input by up to 0.005, the offline output by up to 0.005 more
    np.testing.assert_allclose(offline[:, :7], expect, atol=0.0101)
    doc = json.loads((tmp_path / "o" / "mot17_ablation_trainhalf.json").read_text())
    keys = [r["row"]["key"] for r in doc["trackers"]["bytetrack"]]
    assert keys == ["baseline", "baseline_linear"]
