"""evaluation.detection_stats (detections against the ground truth, per object over time) and the correlated
degradation it is the evidence for (simulator.DegradeParams.preset("correlated"))."""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.evaluation.datasets import degrade_sequences, load_mot17
from socialtrack_plugins.evaluation.detection_stats import error_stats, match_sequence, read_gt
from socialtrack_plugins.evaluation.simulator import DegradeParams, _ar1, _markov_drops, degrade


def _scene():
    """Two objects over frames 1..10; object 1 missed at frames 2-4 and 7, object 2 found every frame with a fixed
    offset of +2 px in x (box 20 x 40) and a box 10 % wider; one false positive in frame 5."""
    gt, dets = [], []
    for f in range(1, 11):
        gt.append([f, 1, 100.0 + 3 * f, 50.0, 30.0, 60.0])
        gt.append([f, 2, 400.0, 200.0 - f, 20.0, 40.0])
        if f not in (2, 3, 4, 7):
            dets.append([f, 1, 100.0 + 3 * f, 50.0, 30.0, 60.0, 0.9])
        dets.append([f, 2, 400.0 + 2 - 1, 200.0 - f, 22.0, 40.0, 0.8])  # centre +2 px: x - 1 with w + 2
    dets.append([5, 3, 800.0, 300.0, 25.0, 50.0, 0.7])
    return np.array(gt), np.array(dets)


def test_matching_and_statistics_of_an_analytic_scene():
    gt, dets = _scene()
    m = match_sequence(gt, dets)
    assert m.n_dets == len(dets) == 17
    by_id = {i: m.det_of_gt[m.gt[:, 1] == i] for i in (1, 2)}
    assert (by_id[1] >= 0).tolist() == [f not in (2, 3, 4, 7) for f in range(1, 11)]
    assert (by_id[2] >= 0).all()
    assert (m.gt_of_det >= 0).sum() == 16 and m.gt_of_det[-1] == -1  # the false positive matched nothing
    st = error_stats([(m, dets)])
    assert st["recall"] == pytest.approx(16 / 20) and st["precision"] == pytest.approx(16 / 17)
    # object 1's misses: runs (2, 3, 4) and (7) -> mean run 2; after a miss: 3 -> miss, 4 -> miss, 5 -> found,
    # 8 -> found -> P(miss after miss) = 2 / 4
    assert st["miss_run"] == pytest.approx(2.0) and st["miss_persistence"] == pytest.approx(0.5)
    # half the found rows (object 2's 10 of 16) err by +2 / 20 = 0.1 in cx and log(1.1) in log w, the others by 0
    # -> the medians are the larger value, the MADs 0
    assert st["cx_sd"] == 0.0 and st["logw_sd"] == 0.0 and st["cy_sd"] == 0.0


def test_match_refuses_bad_shapes():
    with pytest.raises(ValueError, match="gt must be"):
        match_sequence(np.zeros((3, 4)), np.zeros((2, 7)))


def test_ar1_and_markov_chains_have_their_moments():
    rng = np.random.default_rng(0)
    n = 200_000
    new = np.zeros(n, bool)
    new[0] = True
    e = _ar1(rng, n, new, 0.9)
    assert abs(e.var() - 1.0) < 0.03 and abs(np.corrcoef(e[:-1], e[1:])[0, 1] - 0.9) < 0.01
    new[::2] = True  # a restart every other step: neighbours across a restart are independent
    e = _ar1(rng, n, new, 0.9)
    assert abs(np.corrcoef(e[0::2], e[1::2])[0, 1] - 0.9) < 0.01
    assert abs(np.corrcoef(e[1:-1:2], e[2::2])[0, 1]) < 0.02
    new[:] = False
    new[0] = True
    d = _markov_drops(rng, n, new, 0.1, 0.8)
    assert abs(d.mean() - 0.1) < 0.01
    assert abs(d[1:][d[:-1]].mean() - (0.1 + 0.8 * 0.9)) < 0.02  # P(drop | dropped before)


def test_the_iid_preset_is_the_defaults_and_needs_no_ground_truth():
    assert DegradeParams.preset("iid") == DegradeParams() and not DegradeParams().correlated
    c = DegradeParams.preset("correlated", seed=2)
    assert c.correlated and c.seed == 2
    (seq,) = load_mot17(sequences=["MOT17-09-FRCNN"], split="train-half")
    with pytest.raises(ValueError, match="pass the sequence's ground truth"):
        degrade(seq.detections, c, seq.name, seq.width, seq.height)
    with pytest.raises(ValueError, match="unknown degradation preset"):
        DegradeParams.preset("bursty")
    with pytest.raises(ValueError, match="jitter_rho must be in"):
        DegradeParams(jitter_rho=1.0)


def test_correlated_degradation_makes_misses_persistent_and_errors_autocorrelated():
    """On real train-half detections: the iid degradation shortens the miss runs and whitens the box errors (the
    opposite of unseen frames); the correlated one lengthens the runs and keeps the errors autocorrelated, at the
    same recall and error spread within a few points."""
    seqs = load_mot17(sequences=["MOT17-02-FRCNN", "MOT17-09-FRCNN"], split="train-half")

    def stats(ss):
        return error_stats((match_sequence(read_gt(s.gt_folder, s.name), s.detections, 0.5, 0.1), s.detections)
                           for s in ss)

    clean, iid, cor = stats(seqs), stats(degrade_sequences(seqs, 0, "iid")), stats(degrade_sequences(seqs, 0, "correlated"))
    assert iid["miss_run"] < clean["miss_run"] < cor["miss_run"]
    assert cor["miss_persistence"] > clean["miss_persistence"] + 0.1 > iid["miss_persistence"] + 0.2
    assert abs(cor["recall"] - iid["recall"]) < 0.03 and cor["recall"] < clean["recall"] - 0.05
    for k in ("cx", "cy", "logw", "logh"):
        assert cor[f"{k}_ac1"] > iid[f"{k}_ac1"] + 0.05, k
        assert cor[f"{k}_sd"] > clean[f"{k}_sd"], k
    again = degrade_sequences(seqs, 0, "correlated")
    assert all(np.array_equal(a.detections, b.detections) for a, b in zip(again, degrade_sequences(seqs, 0, "correlated")))


def test_simulator_persistence_gives_the_asked_autocorrelations(tmp_path):
    """``SimulatorParams.jitter_rho`` / ``score_rho``: the simulated errors and score logits of the bundled DanceTrack
    subset have lag-1 autocorrelations near the asked values (independent frames: near 0), spreads unchanged."""
    from socialtrack_plugins.evaluation.dataset_select import DataOptions, load_dataset
    from socialtrack_plugins.evaluation.simulator import PERSISTENT, SimulatorParams

    def stats(overrides):
        seqs = load_dataset("dancetrack", "train-half", ["bytetrack"], DataOptions(sim_overrides=overrides),
                            tmp_path / str(bool(overrides))).sequences
        return error_stats((match_sequence(read_gt(s.gt_folder, s.name), s.detections, 0.5, 0.1), s.detections)
                           for s in seqs)

    iid, per = stats(None), stats(PERSISTENT)
    for k in ("cx", "cy", "logw", "logh"):
        assert abs(iid[f"{k}_ac1"]) < 0.05 and abs(per[f"{k}_ac1"] - PERSISTENT["jitter_rho"]) < 0.05, k
        assert per[f"{k}_sd"] == pytest.approx(iid[f"{k}_sd"], rel=0.1), k
    assert abs(iid["score_ac1"]) < 0.05 and abs(per["score_ac1"] - PERSISTENT["score_rho"]) < 0.05
    with pytest.raises(ValueError, match="jitter_rho must be in"):
        SimulatorParams(jitter_rho=1.0)
    with pytest.raises(ValueError, match="score_rho must be in"):
        SimulatorParams(score_rho=-0.1)
