"""The UAVDT detection simulator: seeded, size-dependent misses, jitter, false positives, score range."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.evaluation.uavdt import SimulatorParams, load_uavdt_simulated, simulate

def _tracks(n_ids=200, frames=50, size=20.0, seed=1):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_ids):
        x, y = rng.uniform(50, 900), rng.uniform(50, 450)
        for f in range(1, frames + 1):
            rows.append([f, i + 1, x + f, y, size, size])
    return np.array(rows)


def test_seeded_and_deterministic():
    gt = _tracks(20, 20)
    p = SimulatorParams(seed=3)
    a, b = simulate(gt, None, 20, p, "X"), simulate(gt, None, 20, p, "X")
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, simulate(gt, None, 20, p.replace(seed=4), "X"))
    assert a.shape[1] == 7 and np.all(a[:, 6] >= 0.1) and np.all(a[:, 6] <= 1.0)
    assert np.all(np.diff(a[:, 0]) >= 0) and np.all(a[:, 4:6] > 1)


def test_miss_rate_depends_on_size_and_matches_model():
    p = SimulatorParams(fp_rate=0.0, clutter_per_seq=0, min_score=0.0, rho=0.0)
    for size in (8.0, 18.0, 60.0):
        gt = _tracks(300, 30, size)
        d = simulate(gt, None, 30, p, f"s{size}")
        expected = p.p_min + (p.p_max - p.p_min) / (1 + np.exp((size - p.s_half) / p.s_scale))
        assert 1 - len(d) / len(gt) == pytest.approx(expected, abs=0.02)


def test_misses_are_bursty_with_persistence():
    """Same marginal miss rate, longer gaps with persistence rho (the Markov chain of the module docstring)."""
    gt = _tracks(300, 60, 14.0)
    base = SimulatorParams(fp_rate=0.0, clutter_per_seq=0, min_score=0.0, jitter_centre=0.0, jitter_size=0.0)

    def misses_and_run(rho):
        d = simulate(gt, None, 60, base.replace(rho=rho), "g")
        seen = {(int(f), round(x, 3), round(y, 3)) for f, x, y in d[:, [0, 2, 3]]}
        miss = np.array([(int(f), round(x, 3), round(y, 3)) not in seen for f, x, y in gt[:, [0, 2, 3]]])
        m = miss.reshape(300, 60)
        starts = m[:, 0].sum() + (m[:, 1:] & ~m[:, :-1]).sum()
        return m.mean(), m.sum() / max(starts, 1)

    p0, run0 = misses_and_run(0.0)
    p1, run1 = misses_and_run(0.8)
    assert p1 == pytest.approx(p0, abs=0.04)
    assert run1 > 2.5 * run0


def test_false_positive_rate_and_scores():
    p = SimulatorParams(fp_rate=5.0, clutter_per_seq=0, min_score=0.0)
    d = simulate(np.zeros((0, 6)), None, 400, p, "fp")
    assert len(d) / 400 == pytest.approx(5.0, rel=0.1)
    assert np.median(d[:, 6]) < 0.4  # false positives mostly score low


def test_loader_on_real_gt(tmp_path):
    """The bundled UAVDT subset (real UAVDT-M GT, frames 1..300) through the loader and the simulator."""
    seqs = load_uavdt_simulated(None, tmp_path, params=SimulatorParams(max_frames=30), sequences=["M0203"])
    s = seqs[0]
    assert s.length == 30 and (tmp_path / "M0203" / "gt" / "gt.txt").is_file()
    gt = np.loadtxt(tmp_path / "M0203" / "gt" / "gt.txt", delimiter=",")
    assert gt[:, 0].max() <= 30 and np.all(gt[:, 6:9] == 1)
    # recall at IoU 0.5 of the simulated boxes against the real GT
    hit = 0
    for f in range(1, 31):
        g, d = gt[gt[:, 0] == f, 2:6], s.detections[s.detections[:, 0] == f, 2:6]
        if not len(g) or not len(d):
            continue
        x1 = np.maximum(g[:, None, 0], d[None, :, 0])
        y1 = np.maximum(g[:, None, 1], d[None, :, 1])
        x2 = np.minimum(g[:, None, 0] + g[:, None, 2], d[None, :, 0] + d[None, :, 2])
        y2 = np.minimum(g[:, None, 1] + g[:, None, 3], d[None, :, 1] + d[None, :, 3])
        inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
        iou = inter / (g[:, None, 2] * g[:, None, 3] + d[None, :, 2] * d[None, :, 3] - inter)
        hit += int((iou.max(axis=1) > 0.5).sum())
    assert 0.8 < hit / len(gt) <= 1.0  # large cars here (median sqrt(wh) ~ 60 px): p_min misses only
    assert len(s.detections) > hit  # plus false positives
