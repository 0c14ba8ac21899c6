"""Offline interpolation: analytic linear fills, gap rule, GSI against a straight line and against boxmot's GSI."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.postprocess import gsi_length_scale, interpolate


def _track(tid, frames, x0=100.0, vx=2.0, y0=50.0, vy=-1.0, w0=40.0, vw=0.5, h0=90.0, vh=0.25, score=None):
    f = np.asarray(frames, dtype=float)
    sc = np.full(len(f), 0.9) if score is None else np.asarray(score, dtype=float)
    return np.column_stack([f, np.full(len(f), tid), x0 + vx * f, y0 + vy * f, w0 + vw * f, h0 + vh * f, sc,
                            np.full(len(f), -1.0), np.full(len(f), -1.0), np.full(len(f), -1.0)])


def test_three_frame_gap_is_filled_with_the_analytic_line():
    # track 7 at frames 1..4 and 8..10 (5, 6, 7 missing); box and score linear in the frame number
    frames = [1, 2, 3, 4, 8, 9, 10]
    rows = _track(7, frames, score=[0.5, 0.6, 0.7, 0.8, 0.4, 0.3, 0.2])
    out, filled = interpolate(rows, max_gap=3, return_filled=True)
    assert out.shape == (10, rows.shape[1])
    np.testing.assert_array_equal(out[:, 0], np.arange(1, 11))
    assert np.flatnonzero(filled).tolist() == [4, 5, 6]
    full = _track(7, range(1, 11))
    for f in (5, 6, 7):  # x = 100 + 2f etc. exactly, since the box is linear in f
        np.testing.assert_allclose(out[f - 1, 2:6], full[f - 1, 2:6], rtol=0, atol=1e-12)
    # score: linear between 0.8 (frame 4) and 0.4 (frame 8)
    np.testing.assert_allclose(out[4:7, 6], [0.7, 0.6, 0.5], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out[4:7, 1], 7)
    np.testing.assert_array_equal(out[4:7, 7:], -1)
    # the existing rows are unchanged
    np.testing.assert_array_equal(out[~filled], rows)


def test_gaps_longer_than_max_gap_are_left():
    rows = np.concatenate([_track(1, [1, 2, 6, 7]), _track(2, [1, 5, 6])])  # id 1: gap 3, id 2: gap 3
    assert len(interpolate(rows, max_gap=2)) == len(rows)
    assert len(interpolate(rows, max_gap=3)) == len(rows) + 6
    rows = np.concatenate([_track(1, [1, 2, 6, 7]), _track(2, [1, 4])])  # id 1: gap 3, id 2: gap 2
    out = interpolate(rows, max_gap=2)
    assert sorted(map(tuple, out[:, :2].astype(int).tolist())) == sorted(
        [(1, 1), (2, 1), (6, 1), (7, 1), (1, 2), (2, 2), (3, 2), (4, 2)])


def test_interleaved_ids_are_filled_per_track_and_sorted_by_frame_then_id():
    a = _track(3, [1, 2, 5, 6], x0=10)
    b = _track(1, [2, 4, 5], x0=500, vx=-3)
    c = _track(2, [1, 3, 4, 5], x0=900, vx=0)
    rows = np.concatenate([a, b, c])[np.random.default_rng(1).permutation(11)]
    out = interpolate(rows, max_gap=5)
    key = out[:, 0] * 100 + out[:, 1]
    assert (np.diff(key) > 0).all()
    ref = np.concatenate([_track(3, range(1, 7), x0=10), _track(1, range(2, 6), x0=500, vx=-3),
                          _track(2, range(1, 6), x0=900, vx=0)])
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    np.testing.assert_allclose(out[:, :6], ref[:, :6], rtol=0, atol=1e-12)


def test_no_gaps_returns_the_rows_unchanged_and_sorted():
    rows = np.concatenate([_track(2, range(1, 6)), _track(1, range(3, 9))])
    out, filled = interpolate(rows, return_filled=True)
    assert not filled.any()
    np.testing.assert_array_equal(out, rows[np.lexsort((rows[:, 1], rows[:, 0]))])
    empty = interpolate(np.zeros((0, 7)))
    assert empty.shape == (0, 7)


def test_gsi_returns_a_straight_line():
    # A zero-mean GP with noise variance 1e-10 returns, at the inputs, y - 1e-10 (K + 1e-10 I)^-1 y: a line lies
    # (numerically) in the span of the kernel's large eigenvectors, so it comes back to well under 1e-3 px. A
    # larger noise or a wrong (too long) length scale would pull the track towards 0 and fail this.
    for n in (3, 25, 120, 1500):
        rows = _track(4, range(1, n + 1))
        rows[:, 5] = 90.0
        out = interpolate(rows, method="gsi")
        np.testing.assert_allclose(out[:, 2:6], rows[:, 2:6], rtol=0, atol=1e-3)
    # gaps are filled before smoothing, so the filled rows are on the line too
    rows = _track(4, [1, 2, 3, 9, 10, 11, 12, 20, 21])
    out = interpolate(rows, max_gap=10, method="gsi")
    np.testing.assert_allclose(out[:, 2:6], _track(4, range(1, 22))[:, 2:6], rtol=0, atol=1e-3)


def test_gsi_smooths_a_noisy_track_towards_the_truth():
    rng = np.random.default_rng(0)
    truth = _track(1, range(1, 151))
    noisy = truth.copy()
    noisy[:, 2:4] += rng.normal(0.0, 3.0, (150, 2))
    out = interpolate(noisy, method="gsi")
    err_in = np.sqrt(np.mean((noisy[:, 2:4] - truth[:, 2:4]) ** 2))
    err_out = np.sqrt(np.mean((out[:, 2:4] - truth[:, 2:4]) ** 2))
    assert err_out < 0.7 * err_in


def test_length_scale_rule():
    assert gsi_length_scale(1000) == pytest.approx(0.1)  # log(1) = 0 -> clipped to 1/tau
    assert gsi_length_scale(5000) == pytest.approx(0.1)
    assert gsi_length_scale(1) == pytest.approx(10 * np.log(1000))  # 69.08, below tau^2
    assert gsi_length_scale(1, tau=3) == pytest.approx(9.0)  # 3 * log(27) = 9.89 -> clipped to tau^2 = 9
    assert gsi_length_scale(100) == pytest.approx(10 * np.log(10))


def _boxmot_like_input(seed=0):
    rng = np.random.default_rng(seed)
    parts = []
    for tid, (n, x0, vx, holes) in enumerate(
        [(140, 100, 2.0, [5, 6, 7, 40]), (90, 700, -1.5, list(range(20, 38))), (60, 300, 0.0, list(range(10, 29))),
         (12, 50, 0.3, [3])], start=1):
        f = np.setdiff1d(np.arange(1, n + 1), holes)  # track 2: an 18-frame gap, track 3: a 19-frame gap
        x = x0 + vx * f + rng.normal(0, 2, len(f))
        y = 200 + 0.5 * f + rng.normal(0, 2, len(f))
        parts.append(np.column_stack([f, np.full(len(f), tid), x, y, 40 + rng.normal(0, 1, len(f)),
                                      90 + rng.normal(0, 1, len(f)), rng.uniform(0.5, 1.0, len(f)),
                                      np.full(len(f), -1.0), np.full(len(f), -1.0), np.full(len(f), -1.0)]))
    return np.concatenate(parts)


def test_against_boxmot_gsi():
    gsi = pytest.importorskip("boxmot.postprocessing.gsi")
    rows = _boxmot_like_input()
    # boxmot (like StrongSORT) fills a gap between frames f0 < f1 when f0 + 1 < f1 < f0 + interval, i.e. at most
    # interval - 2 missing frames: interval=20 <-> max_gap=18. The input has an 18-frame gap (filled by both) and a
    # 19-frame gap (left by both). Its linear step interpolates every column; with constant -1 columns beyond the
    # score that equals our copy of the earlier row. Its GSI output has 9 columns (the 9th set to -1).
    ref_lin = gsi.linear_interpolation(rows, 20)
    ref_lin = ref_lin[np.lexsort((ref_lin[:, 1], ref_lin[:, 0]))]
    ours_lin = interpolate(rows, max_gap=18)
    assert ours_lin.shape == ref_lin.shape
    np.testing.assert_allclose(ours_lin, ref_lin, rtol=0, atol=1e-9)

    ref = gsi.gaussian_smooth(gsi.linear_interpolation(rows, 20), 10)
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    ours = interpolate(rows, max_gap=18, method="gsi")
    assert len(ours) == len(ref)
    np.testing.assert_array_equal(ours[:, :2], ref[:, :2])
    np.testing.assert_array_equal(ours[:, 6], ref[:, 6])
    # Both solve the same ill-conditioned system (K + 1e-10 I, condition number up to ~1e11) by Cholesky in float64,
    # scikit-learn with its own triangular solves; the results differ by rounding only. 1e-3 px is far below the
    # 1-px precision boxmot writes its GSI results with (%d).
    np.testing.assert_allclose(ours[:, 2:6], ref[:, 2:6], rtol=0, atol=1e-3)
    assert np.abs(ours[:, 2:6] - ours_lin[:, 2:6]).max() > 1.0  # and the smoothing did change the boxes


@pytest.mark.parametrize(
    "rows, kwargs, match",
    [
        (np.zeros((3, 6)), {}, r"\(N, >=7\)"),
        (np.zeros(7), {}, r"2-D"),
        (np.array([[1, 1, 0, 0, np.nan, 1, 1]]), {}, r"finite; row 0, column 4"),
        (_track(1, [1, 3]), {"max_gap": 0}, "max_gap"),
        (_track(1, [1, 3]), {"max_gap": 2.0}, "max_gap"),
        (_track(1, [1, 3]), {"max_gap": True}, "max_gap"),
        (_track(1, [1, 3]), {"method": "spline"}, "method"),
        (_track(1, [1, 3]), {"method": "gsi", "tau": 0.0}, "tau"),
        (_track(1, [1, 3]), {"method": "gsi", "noise": -1.0}, "noise"),
        (np.array([[1.5, 1, 0, 0, 1, 1, 1]]), {}, "frame and id must be integers"),
        (np.concatenate([_track(1, [1, 2]), _track(1, [2])]), {}, r"duplicate \(frame, id\) = \(2, 1\)"),
        (np.array([[1, 1, 0, 0, 0, 1, 1]]), {}, "width and height"),
    ],
)
def test_bad_input_is_refused_with_a_clear_message(rows, kwargs, match):
    with pytest.raises(ValueError, match=match):
        interpolate(rows, **kwargs)


# ---- issue 31 item 12 -------------------------------------------------------------------------------------------
def _line_track(n=40, gap=(10, 13)):
    f = np.array([k for k in range(1, n + 1) if not gap[0] <= k <= gap[1]], float)
    return np.c_[f, np.ones_like(f), 100 + 2 * f, 50 + f, 40 + 0 * f, 80 + 0 * f, 0.9 + 0 * f]


@pytest.mark.parametrize("noise", [0.0, -1e-10])
def test_gsi_noise_must_be_positive(noise):
    with pytest.raises(ValueError, match="noise must be a finite number > 0"):
        interpolate(_line_track(), method="gsi", noise=noise)


def test_gsi_with_a_tiny_noise_stays_finite_and_straight():
    out = interpolate(_line_track(), method="gsi", noise=1e-300)
    assert np.isfinite(out).all()
    np.testing.assert_allclose(out[:, 2], 100 + 2 * out[:, 0], atol=1e-3)


@pytest.mark.parametrize("tau", [1e-300, 0.5, 0.0, 1e300])
def test_gsi_tau_out_of_range_is_refused(tau):
    with pytest.raises(ValueError, match=r"tau must be in \[1, 10000\]"):
        interpolate(_line_track(), method="gsi", tau=tau)
    with pytest.raises(ValueError, match=r"tau must be in \[1, 10000\]"):
        gsi_length_scale(10, tau)


@pytest.mark.parametrize("tau", [1.0, 10.0, 1e4])
def test_gsi_tau_in_range_gives_finite_boxes(tau):
    out = interpolate(_line_track(), method="gsi", tau=tau)
    assert np.isfinite(out).all() and len(out) == 40


@pytest.mark.parametrize("text", ["1,1,10,20,30,40,0.9,-1,-1,-1\n", ""])
def test_the_docs_loadtxt_example_reads_one_row_and_empty_files(tmp_path, text):
    import re
    import warnings
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "postprocess.md").read_text()
    calls = re.findall(r"np\.loadtxt\(([^)]*)\)", doc)
    assert calls and all("ndmin=2" in c for c in calls), calls
    path = tmp_path / "res.txt"
    path.write_text(text)
    args = calls[0].replace('"MOT17-02-FRCNN.txt"', repr(str(path)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # numpy: "input contained no data"
        rows = eval(f"np.loadtxt({args})")
    out = interpolate(rows, max_gap=20, method="gsi")
    assert out.ndim == 2 and len(out) == (1 if text else 0)


def test_the_doc_says_postprocess_is_wired_into_the_ablation():
    from pathlib import Path

    from socialtrack_plugins.evaluation.commands import register
    from socialtrack_plugins.cmdline import ArgumentParser

    parser = ArgumentParser(prog="socialtrack")
    register(parser.add_subparsers())
    args = parser.parse_args(["ablation", "--postprocess", "gsi"])
    assert args.postprocess == "gsi"
    doc = (Path(__file__).resolve().parents[1] / "docs" / "postprocess.md").read_text()
    assert "not yet wired" not in doc and "planned" not in doc
    assert "socialtrack ablation --postprocess linear" in doc and "offline" in doc
