"""The compiled kernels (socialtrack_plugins/kernels.py) against their NumPy references, value for value.

Each kernel replaces a NumPy computation on the per-frame hot path; the NumPy code stays as the reference (and
runs where numba is absent). The kernels do the same floating-point operations in the same order, so the tests
ask for equal arrays (``np.array_equal``), not a tolerance: a difference in the last bit would show a kernel
that computes something else.
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import socialtrack_plugins.kernels as kernels
from socialtrack_plugins.adapters._common import build_kf
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion.vackf import VACKF
from socialtrack_plugins.social import frame_shift as fs
from socialtrack_plugins.social import gmcs

needs_numba = pytest.mark.skipif(not kernels.ENABLED, reason="numba not installed (pip install .[fast])")

#: the kernels that are close to their NumPy reference but not equal to the bit (kernels' module docstring)
CLOSE_KERNELS = ("stmp_forward", "stmp_centres", "camera_motion9", "kalman_update4", "kalman_update4_box")


def _states(kf, rng, n, acc_sd=2.0):
    """n track states of ``kf`` after a few predict / update cycles, with a non-zero acceleration state."""
    means, covs = [], []
    for i in range(n):
        z = np.array([rng.uniform(0, 1900), rng.uniform(0, 1000), rng.uniform(0.3, 0.6), rng.uniform(20, 400)])
        if kf.measurement == "xywh":
            z[2] = z[2] * z[3]
        m, P = kf.initiate(z)
        for _ in range(int(rng.integers(1, 6))):
            m, P = kf.predict(m, P)
            m, P = kf.update(m, P, m[:4] + rng.normal(0, 2, 4) * [1, 1, 1e-3 if kf.measurement == "xyah" else 1, 1])
        m[8] = rng.normal(0, acc_sd) if i % 3 else 0.0  # some inside the dead zone
        if i % 5 == 0:
            m[4:6] = 0.0  # a standing track (no heading)
        means.append(m)
        covs.append(P)
    return np.array(means), np.array(covs)


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("preset,mode", [("paper", "adaptive"), ("plus", "adaptive"), ("plus", "linear")])
def test_predict_kernel_equals_numpy(measurement, preset, mode):
    kf = build_kf(measurement, SocialTrackConfig.preset(preset), mode)
    rng = np.random.default_rng(7)
    for n in (1, 2, 17, 60):
        M, P = _states(kf, rng, n)
        got = kf._predict_closed(M, P, None)
        ref = kf._predict_closed_numpy(M, P, None)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1]), (measurement, preset, mode, n)
        # and through the public batched predict, which the adapters call
        pub = kf.multi_predict_own(M, P)
        assert np.array_equal(pub[0], ref[0]) and np.array_equal(pub[1], ref[1])


@needs_numba
def test_predict_kernel_is_not_used_where_it_does_not_apply():
    """A time step dt (continuous-time noise) stays on the NumPy path, whose result it gives (here checked against
    the literal 18-point cubature rule)."""
    rng = np.random.default_rng(3)
    M, P = _states(build_kf("xyah", SocialTrackConfig.preset("paper"), "adaptive"), rng, 8)
    kf2 = build_kf("xyah", SocialTrackConfig.preset("paper"), "adaptive")
    got = kf2._predict_closed(M, P, 0.5)
    ref = kf2._predict_points(M, P, 0.5)
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-9)


@needs_numba
def test_update_position_kernel_equals_numpy():
    kf = VACKF("xyah")
    rng = np.random.default_rng(11)
    for n in (1, 3, 40):
        M, P = _states(kf, rng, n)
        c = M[:, :2] + rng.normal(0, 4, (n, 2))
        scale = rng.uniform(0.5, 2.0, n)
        got = kf.update_position(M, P, c, scale)
        r = kf._meas_var(M, 0.0)[:, :2] * (scale * scale)[:, None]
        ref = VACKF._update_position_numpy(M, P, c, r)
        assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1]), n
        assert np.all(np.linalg.eigvalsh(got[1]) > 0)


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("fixed", [False, True])
def test_checked_update_position_kernel_equals_numpy(measurement, fixed, monkeypatch):
    """``update_position_own`` through ``kernels.update_position_checked`` gives the NumPy path's arrays, for scalar
    and per-row noise scales, host-scaled and fixed noise; bad input gets the NumPy path's errors."""
    kw = {"fixed_noise": (np.full(8, 4.0), np.full(8, 0.5), np.array([9.0, 16.0, 1.0, 4.0]))} if fixed else {}
    kf = VACKF(measurement, **kw)
    rng = np.random.default_rng(12)
    for n in (1, 4, 30):
        M, P = _states(kf, rng, n)
        c = M[:, :2] + rng.normal(0, 4, (n, 2))
        for scale in (2.0, rng.uniform(0.5, 3.0, n)):
            got = kf.update_position_own(M, P, c, scale)
            ns = np.broadcast_to(np.asarray(scale, float), (n,))
            r = kf._meas_var(M, 0.0)[:, :2] * (ns * ns)[:, None]
            ref = VACKF._update_position_numpy(M, P, c, r)
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1]), (n, np.ndim(scale))
    M, P = _states(kf, rng, 3)
    c = M[:, :2].copy()
    for bad_m, bad_c, bad_s, match in ((None, np.nan, 1.0, "centres"), (0.0, None, 1.0, "> 0|size"),
                                       (np.inf, None, 1.0, "finite|NaN"), (None, None, -1.0, "noise_scale")):
        m2, c2 = M.copy(), c.copy()
        if bad_m is not None:
            m2[1, 3] = bad_m
        if bad_c is not None:
            c2[2, 0] = bad_c
        with pytest.raises(ValueError, match=match):
            kf.update_position_own(m2, P, c2, bad_s)
        with monkeypatch.context() as mp:
            mp.setattr(kernels, "ENABLED", False)
            with pytest.raises(ValueError, match=match):
                kf.update_position_own(m2, P, c2, bad_s)


def _gmcs_case(rng, n, m):
    lp = rng.uniform(0, 800, (n, 2))
    lv = rng.normal(0, 2, (n, 2)) * (rng.uniform(size=(n, 1)) < 0.8)  # some standing
    hp = rng.uniform(0, 800, (m, 2))
    hv = rng.normal(0, 2, (m, 2)) * (rng.uniform(size=(m, 1)) < 0.8)
    if m > 1:
        hv[1] = 2.5 * lv[0]  # exactly parallel: cosine 1
        hp[1] = lp[0] + 1e-3  # closer than the distance floor
    return (lp, lv, rng.uniform(10, 100, n), lp - lv, lv + rng.normal(0, 0.3, (n, 2)), hp, hv,
            hv + rng.normal(0, 0.3, (m, 2)))


@needs_numba
def test_gmcs_kernel_equals_numpy(monkeypatch):
    rng = np.random.default_rng(5)
    fired = 0
    for n, m in [(1, 1), (3, 7), (2, 8), (5, 9), (4, 130), (2, 300)]:  # the weight sums: < 8, blocks, halves
        args = _gmcs_case(rng, n, m)
        for params in [(0.5, 0.5, 1e-2), (0.05, 0.0, 1e-2), (2.0, 1.0, 0.5)]:
            got = gmcs.compensate(*args, *params)
            with monkeypatch.context() as mp:
                mp.setattr(gmcs, "_kernel", None)
                ref = gmcs.compensate(*args, *params)
            assert np.array_equal(got.has_neighbour, ref.has_neighbour)
            assert np.array_equal(got.neighbours, ref.neighbours)
            assert np.array_equal(got.similarity, ref.similarity)
            assert np.array_equal(got.centres, ref.centres, equal_nan=True), (n, m, params)
            fired += int(got.has_neighbour.sum())
    assert fired >= 10  # the cases reach Eq. 9 (neighbours found), not only empty results


@needs_numba
def test_pairwise_sum_is_numpys_order():
    rng = np.random.default_rng(0)
    for n in [0, 1, 7, 8, 9, 15, 16, 127, 128, 129, 255, 256, 1000, 5000]:
        a = rng.uniform(0, 3, n) * (rng.uniform(size=n) < 0.5)
        assert kernels._pairwise_sum(a, 0, n) == (a.sum() if n else 0.0), n


@needs_numba
def test_frame_shift_kernel_equals_numpy(monkeypatch):
    rng = np.random.default_rng(1)
    seen_applied = 0
    for trial in range(400):
        n, m = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        c = rng.uniform(0, 1000, (n, 2))
        h = rng.uniform(20, 200, n)
        trk = np.column_stack([c[:, 0] - 0.2 * h, c[:, 1] - h / 2, c[:, 0] + 0.2 * h, c[:, 1] + h / 2])
        if trial % 5 == 0 and n > 1:
            trk[1] = trk[0]  # tied IoUs: the first maximum wins in both
        k = min(n, m)
        jump = rng.normal(0, 12, 2) * (trial % 3 != 0)
        det = np.concatenate([trk[:k] + np.r_[jump, jump] + rng.normal(0, 1.5, (k, 4)),
                              rng.uniform(0, 1000, (m - k, 4))])
        det[:, 2:] = np.maximum(det[:, 2:], det[:, :2] + 1.0)
        kw = dict(min_iou=float(rng.choice([0.1, 0.3])), min_pairs=int(rng.integers(1, 6)),
                  coherence=float(rng.choice([0.0, 0.66])), significance=float(rng.choice([0.0, 2.4])),
                  rounds=int(rng.integers(1, 3)))
        got = fs.frame_shift(trk, det, **kw)
        with monkeypatch.context() as mp:
            mp.setattr(fs, "_translation_kernel", None)
            ref = fs.frame_shift(trk, det, **kw)
        assert np.array_equal(got.shift, ref.shift) and got.applied == ref.applied and got.pairs == ref.pairs
        assert got.spread == ref.spread or (np.isnan(got.spread) and np.isnan(ref.spread))
        seen_applied += got.applied
    assert seen_applied > 50  # the cases exercise accepted shifts, not only closed gates


def test_kernels_can_be_switched_off():
    """SOCIALTRACK_KERNELS=0 keeps every computation on its NumPy reference."""
    code = ("from socialtrack_plugins import kernels; from socialtrack_plugins.social import gmcs, frame_shift;"
            "print(kernels.ENABLED, gmcs._kernel is None, frame_shift._translation_kernel is None);"
            "print(kernels.describe())")
    env = dict(os.environ, SOCIALTRACK_KERNELS="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert lines[0].split() == ["False", "True", "True"]
    assert lines[1] == "compiled kernels off"
    if kernels.ENABLED:
        assert kernels.describe().startswith("compiled kernels on (numba ")


@needs_numba
def test_history_kernels_equal_numpy(monkeypatch):
    """``TrackHistory.at`` / ``window`` / ``observed_run`` / ``missed`` over a stream with gaps, unobserved
    frames, unknown ids and pruned tracks: the compiled gathers return the NumPy ones' arrays."""
    from socialtrack_plugins.social.history import TrackHistory

    rng = np.random.default_rng(4)
    h = TrackHistory(capacity=12, prune_after=6)
    checked = 0
    for frame in range(1, 120):
        ids = np.flatnonzero(rng.uniform(size=40) < 0.7).astype(np.int64) + 1  # tracks skip frames: gaps
        values = rng.normal(0, 50, (ids.size, 6))
        h.record(ids, frame, values[:, 0:2], values[:, 2:4], values[:, 4:6], rng.uniform(size=ids.size) < 0.75)
        query = np.concatenate([rng.choice(np.arange(1, 45), 9, replace=False), [999]]).astype(np.int64)
        for length in (1, 8, 12):
            got = h.window(query, frame + 1, length), h.at(query, frame), h.at(query, frame - 3)
            run = h.observed_run(query, frame + 1)
            missed = h.missed(query, frame + 1)
            with monkeypatch.context() as mp:
                mp.setattr(kernels, "ENABLED", False)
                ref = h.window(query, frame + 1, length), h.at(query, frame), h.at(query, frame - 3)
                ref_run = h.observed_run(query, frame + 1)
                ref_missed = h.missed(query, frame + 1)
            for g, r in zip(got, ref):
                for a, b in zip(g, r):
                    assert np.array_equal(a, b, equal_nan=True), (frame, length)
            assert np.array_equal(run, ref_run) and np.array_equal(missed, ref_missed)
            checked += int(got[0].complete.sum()) + int((run > 0).sum())
    assert checked > 100  # complete windows and live runs occur, not only empty answers


@needs_numba
def test_history_write_kernel_equals_numpy(monkeypatch):
    """``TrackHistory.record`` over a stream with births, gaps, unobserved frames and pruning: two histories, one
    written by the compiled kernel and one by NumPy, hold the same arrays after every frame."""
    from socialtrack_plugins.social.history import TrackHistory

    rng = np.random.default_rng(7)
    fast, ref = TrackHistory(capacity=12, prune_after=5), TrackHistory(capacity=12, prune_after=5)
    fields = ("_ids", "_used", "_frames", "_data", "_observed", "_last_frame", "_last_observed", "_run",
              "_segment_start")
    runs = 0
    for frame in range(1, 150):
        ids = np.flatnonzero(rng.uniform(size=90) < 0.6).astype(np.int64) + 1 + 3 * frame // 10  # births, deaths
        rng.shuffle(ids)
        v = rng.normal(0, 50, (ids.size, 6))
        obs = rng.uniform(size=ids.size) < 0.7
        fast.record(ids, frame, v[:, 0:2], v[:, 2:4], v[:, 4:6], obs)
        with monkeypatch.context() as mp:
            mp.setattr(kernels, "ENABLED", False)
            ref.record(ids, frame, v[:, 0:2], v[:, 2:4], v[:, 4:6], obs)
        for name in fields:
            assert np.array_equal(getattr(fast, name), getattr(ref, name)), (frame, name)
        runs += int((fast._run >= 3).sum())
    assert runs > 100 and fast._ids.size > 64  # long observed runs occurred, and the store grew


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_handler_record_kernel_equals_numpy(measurement, monkeypatch):
    """``LowQualityHandler.record`` (``kernels.history_record_held`` on frames where every id is held) leaves the
    history arrays of the NumPy path, over a stream with births, deaths and unobserved frames; a repeated frame
    is refused by both, with nothing written."""
    from socialtrack_plugins.social.handler import LowQualityHandler

    class Track:
        def __init__(self, tid, mean):
            self.track_id, self.mean, self.covariance = tid, mean, np.eye(9)

    rng = np.random.default_rng(8)
    handlers = [LowQualityHandler(VACKF(measurement), SocialTrackConfig(stmp=False)) for _ in range(2)]
    fields = ("_ids", "_used", "_frames", "_data", "_observed", "_last_frame", "_last_observed", "_run",
              "_segment_start")
    tracks = [Track(i + 1, np.r_[rng.uniform(50, 900, 2), 0.4 if measurement == "xyah" else 40.0,
                                 rng.uniform(50, 200), rng.normal(0, 2, 2), 0, 0, 0]) for i in range(30)]
    next_id, held_frames = 31, 0
    for f in range(1, 120):
        if f % 7 == 0:  # a death and a birth
            tracks.pop(int(rng.integers(len(tracks))))
            tracks.append(Track(next_id, tracks[0].mean.copy()))
            next_id += 1
        for t in tracks:
            t.mean = t.mean.copy()
            t.mean[0:2] += t.mean[4:6]
        obs = rng.uniform(size=len(tracks)) < 0.7
        handlers[0].record(tracks, f, obs)
        with monkeypatch.context() as mp:
            mp.setattr(kernels, "ENABLED", False)
            handlers[1].record(tracks, f, obs)
        for name in fields:
            assert np.array_equal(getattr(handlers[0].history, name), getattr(handlers[1].history, name)), (f, name)
        held_frames += f % 7 != 0
    before = [getattr(handlers[0].history, k).copy() for k in fields]
    with pytest.raises(ValueError, match="not after the last recorded frame"):
        handlers[0].record(tracks, 119, np.ones(len(tracks), bool))
    assert all(np.array_equal(a, getattr(handlers[0].history, k)) for a, k in zip(before, fields))
    assert held_frames > 90


@needs_numba
def test_history_camera_motion_kernel_equals_numpy(monkeypatch):
    from socialtrack_plugins.social.history import TrackHistory

    rng = np.random.default_rng(9)
    hs = [TrackHistory(capacity=10), TrackHistory(capacity=10)]
    for frame in range(1, 40):
        ids = np.flatnonzero(rng.uniform(size=30) < 0.8).astype(np.int64) + 1
        values = rng.normal(0, 300, (ids.size, 6))
        obs = rng.uniform(size=ids.size) < 0.7
        theta, s = rng.normal(0, 0.01), 1 + rng.normal(0, 0.01)
        warp = np.array([[s * np.cos(theta), -s * np.sin(theta), rng.normal(0, 5)],
                         [s * np.sin(theta), s * np.cos(theta), rng.normal(0, 5)]])
        for k, h in enumerate(hs):
            h.record(ids, frame, values[:, 0:2], values[:, 2:4], values[:, 4:6], obs)
            with monkeypatch.context() as mp:
                if k:
                    mp.setattr(kernels, "ENABLED", False)
                h.apply_camera_motion(warp)
        assert np.array_equal(hs[0]._data, hs[1]._data)
    # a pure translation moves centres only
    before = hs[0]._data.copy()
    hs[0].apply_camera_motion(np.array([[1.0, 0.0, 3.0], [0.0, 1.0, -2.0]]))
    used = hs[0]._used
    np.testing.assert_array_equal(hs[0]._data[used][..., 0], before[used][..., 0] + 3.0)
    np.testing.assert_array_equal(hs[0]._data[used][..., 4:6], before[used][..., 4:6])


def _e2e_rows(out_path) -> None:
    """Track 200 frames of the bundled MOT17-05 (val half) with the paper's full set and with ``plus`` on boxmot's
    ByteTrack and BoT-SORT (its GMC warps); save each run's output rows to ``out_path`` (.npz)."""
    from pathlib import Path

    from socialtrack_plugins.evaluation import ablation as A
    from socialtrack_plugins.evaluation.datasets import load_mot17, slice_sequence
    from socialtrack_plugins.evaluation.hosts import Emulation
    from socialtrack_plugins.evaluation.protocols import PROTOCOLS
    from socialtrack_plugins.evaluation.runner import make_jobs, track_sequence

    work = Path(out_path).parent
    (seq,) = load_mot17(None, ["MOT17-05-FRCNN"])
    seq = slice_sequence(seq, 200, work / "gt")
    rows = {}
    for tracker in ("bytetrack", "botsort"):
        for key in ("full", "plus"):
            row = A.select_rows([key])[0]
            (job,) = make_jobs("boxmot", PROTOCOLS[tracker], [row], [seq], work, emulation=Emulation(),
                               config_for=lambda r: A.row_config(r, None))
            rows[f"{tracker}_{key}"] = track_sequence(job)[0]
    np.savez(out_path, **rows)


@needs_numba
def test_tracking_output_is_the_same_with_kernels_off(tmp_path, monkeypatch):
    """End to end: the rows a patched tracker outputs on real data are the same numbers with the bit-exact kernels
    on (this process, the ``CLOSE_KERNELS`` off) and every kernel off (a fresh process with
    ``SOCIALTRACK_KERNELS=0``)."""
    on, off = tmp_path / "on" / "rows.npz", tmp_path / "off" / "rows.npz"
    on.parent.mkdir()
    off.parent.mkdir()
    for name in CLOSE_KERNELS:
        monkeypatch.setattr(kernels, name, None)
    _e2e_rows(on)
    code = "import sys; sys.path.insert(0, 'tests'); from test_kernels import _e2e_rows; _e2e_rows(sys.argv[1])"
    env = dict(os.environ, SOCIALTRACK_KERNELS="0")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    subprocess.run([sys.executable, "-c", code, str(off)], env=env, cwd=root, check=True, capture_output=True)
    a, b = np.load(on), np.load(off)
    assert sorted(a.files) == sorted(b.files) == ["botsort_full", "botsort_plus", "bytetrack_full", "bytetrack_plus"]
    for k in a.files:
        assert len(a[k]) > 500, k  # tracks were output
        assert np.array_equal(a[k], b[k]), k


# ---- STMP's compiled forward (close, not bit-equal: see kernels' docstring) ---------------------------------------
@needs_numba
def test_kernel_tanh_is_within_2e7_of_the_exact_value():
    x = np.concatenate([np.linspace(-12, 12, 400_001), [0.0, -0.0, 1e-30, -1e-30, 1e-7, 9.0, -9.0, 1e4, -1e4, 88.0]])
    x = x.astype(np.float32)
    out = np.empty_like(x)
    bits = np.empty(x.size, np.int32)
    kernels._tanh_into(x, out, np.empty_like(x), bits, bits.view(np.float32))
    exact = np.tanh(x.astype(np.float64))
    assert np.abs(out - exact).max() <= 2e-7
    assert np.abs(np.tanh(x).astype(np.float64) - exact).max() <= 1e-7  # (NumPy's float32 tanh, for scale)
    # never the wrong sign (tiny |x| give +-0: the accuracy is absolute)
    assert (np.sign(out) * np.sign(exact) >= 0).all() and np.isfinite(out).all()
    assert (np.abs(out) <= 1.0).all()


@needs_numba
@pytest.mark.parametrize("batch", [1, 4, 17, 32])
def test_stmp_kernel_is_close_to_numpy(batch):
    from socialtrack_plugins.social import stmp as S

    pred = S.STMP.pretrained("mot17")
    rng = np.random.default_rng(batch)
    c = np.cumsum(rng.normal(0, 4, (batch, 8, 2)), axis=1) + rng.uniform(100, 1500, (batch, 1, 2))
    f = S.normalise(c, rng.uniform(30, 300, batch))
    ref = pred._predict_normalised_numpy(f)
    out = pred.predict_normalised(f)  # the kernel: batch <= KERNEL_MAX_BATCH
    assert batch <= S.KERNEL_MAX_BATCH
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-6)
    assert np.abs(ref - f[:, -1, 2:4]).max() > 1e-3  # the network's correction is not trivially small


@needs_numba
def test_stmp_batches_past_the_kernel_limit_take_numpy():
    from socialtrack_plugins.social import stmp as S

    pred = S.STMP.pretrained("mot17")
    rng = np.random.default_rng(0)
    n = S.KERNEL_MAX_BATCH + 1
    f = S.normalise(np.cumsum(rng.normal(0, 4, (n, 8, 2)), axis=1) + 500, rng.uniform(30, 300, n))
    assert np.array_equal(pred.predict_normalised(f), pred._predict_normalised_numpy(f))


@needs_numba
def test_tracking_output_with_the_close_kernels(tmp_path, monkeypatch):
    """End to end on real data: with the ``CLOSE_KERNELS`` (STMP's network, the 9-state camera motion, the one-track
    Kalman update) the trackers output the same tracks (frames, ids, scores) as with their NumPy references, the
    boxes within 1e-3 px."""
    with_k, without = tmp_path / "k" / "rows.npz", tmp_path / "np" / "rows.npz"
    with_k.parent.mkdir()
    without.parent.mkdir()
    calls = {"stmp_centres": 0, "kalman_update4": 0, "kalman_update4_box": 0}
    for name in calls:
        real = getattr(kernels, name)

        def counted(*a, _real=real, _name=name):
            calls[_name] += 1
            return _real(*a)

        monkeypatch.setattr(kernels, name, counted)
    _e2e_rows(with_k)
    assert calls["stmp_centres"] > 20 and calls["kalman_update4"] + calls["kalman_update4_box"] > 1000  # they ran
    for name in CLOSE_KERNELS:
        monkeypatch.setattr(kernels, name, None)
    _e2e_rows(without)
    a, b = np.load(with_k), np.load(without)
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        assert a[k].shape == b[k].shape and len(a[k]) > 500, k
        # columns: frame, id, x, y, w, h, score
        assert np.array_equal(a[k][:, [0, 1, 6]], b[k][:, [0, 1, 6]]), k
        np.testing.assert_allclose(a[k][:, 2:6], b[k][:, 2:6], rtol=0, atol=1e-3, err_msg=k)


@needs_numba
@pytest.mark.parametrize("residual", [True, False])
def test_stmp_pixel_kernel_equals_the_forward_kernel_path(residual):
    """``kernels.stmp_centres`` (features, network and pixels in one call) gives to the bit what ``normalise``, the
    forward kernel and the pixel arithmetic give one after another."""
    import torch

    from socialtrack_plugins.social import stmp as S

    torch.manual_seed(1)
    pred = S.STMP.from_module(S.build_module(16, residual=residual).eval())
    rng = np.random.default_rng(3)
    for b in (1, 5, S.KERNEL_MAX_BATCH):
        c = np.cumsum(rng.normal(0, 4, (b, 8, 2)), axis=1) + rng.uniform(100, 1500, (b, 1, 2))
        s = np.c_[rng.uniform(10, 80, b), rng.uniform(30, 300, b)]
        steps = c[:, -1, :] + pred.predict_normalised(S.normalise(c, s[:, 1])) * s[:, 1:2]
        assert np.array_equal(pred._predict_screened(c, s), steps)
        np.testing.assert_array_equal(pred.predict(c, s), steps)


@needs_numba
@pytest.mark.parametrize("sizes", ["rotate", "abs", "keep"])
def test_camera_motion_kernel_is_close_to_numpy(sizes, monkeypatch):
    """9-state ``camera_motion`` through ``kernels.camera_motion9`` (T's block structure) against the NumPy
    products: equal to 1e-14 relative, covariances exactly symmetric and positive definite; standing tracks take
    ``sqrt|det R|``."""
    from socialtrack_plugins.motion.cmc import camera_motion

    kf = VACKF("xywh")
    rng = np.random.default_rng(21)
    M, P = _states(kf, rng, 40)
    assert (np.hypot(M[:, 4], M[:, 5]) == 0).any()  # standing tracks included
    for th, scale in ((0.0, 1.0), (0.02, 1.0), (-0.05, 1.03)):
        R = scale * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        W = np.c_[R, rng.normal(0, 5, 2)]
        got = camera_motion(M, P, W, sizes=sizes)
        with monkeypatch.context() as mp:
            mp.setattr(kernels, "ENABLED", False)
            ref = camera_motion(M, P, W, sizes=sizes)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-13, atol=1e-12 * np.abs(ref[1]).max())
        assert np.array_equal(got[1], np.swapaxes(got[1], 1, 2))
        assert np.all(np.linalg.eigvalsh(got[1]) > 0)
        still = np.hypot(M[:, 4], M[:, 5]) == 0
        np.testing.assert_allclose(got[0][still, 8], np.sqrt(abs(np.linalg.det(R))) * M[still, 8], rtol=1e-15)


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_one_track_update_kernel_is_close_to_lapack(measurement, monkeypatch):
    """``VACKF.update`` through the compiled kernels (an ``own_states`` filter's: ``kernels.kalman_update4_box``,
    which calls ``kalman_update4``) against the LAPACK path: equal to 1e-12 relative, symmetric, positive definite,
    for host-scaled and fixed noise and a detection confidence."""
    calls = {"n": 0}
    real = kernels.kalman_update4_box

    def counted(*a):
        calls["n"] += 1
        return real(*a)

    monkeypatch.setattr(kernels, "kalman_update4_box", counted)
    rng = np.random.default_rng(31)
    for kw in ({}, {"fixed_noise": (np.full(8, 4.0), np.full(8, 0.5), np.array([9.0, 16.0, 1.0, 4.0]))}):
        kf = VACKF(measurement, own_states=True, **kw)
        M, P = _states(kf, rng, 60)
        for m, C in zip(M, P):
            z = m[:4] + rng.normal(0, 3, 4) * [1, 1, 1e-3 if measurement == "xyah" else 1, 1]
            for conf in (0.0, 0.7):
                before = calls["n"]
                got = kf.update(m, C, z, conf)
                assert calls["n"] == before + 1  # through the checked kernel
                with monkeypatch.context() as mp:
                    mp.setattr(kernels, "ENABLED", False)
                    ref = kf.update(m, C, z, conf)
                np.testing.assert_allclose(got[0], ref[0], rtol=1e-12, atol=1e-12 * np.abs(ref[0]).max())
                np.testing.assert_allclose(got[1], ref[1], rtol=0, atol=1e-12 * np.abs(ref[1]).max())
                assert np.array_equal(got[1], got[1].T) and np.all(np.linalg.eigvalsh(got[1]) > 0)


@needs_numba
def test_one_track_update_kernel_declines_an_indefinite_system():
    cov = np.eye(9)
    cov[0, 1] = cov[1, 0] = 3.0  # S = P[:4, :4] + R indefinite for small R
    ok, m, P, nis = kernels.kalman_update4(np.ones(9), cov, np.ones(4), np.full(4, 1e-3), 1e-4)
    assert not ok and m is not None


@needs_numba
def test_each_close_kernel_can_be_switched_off_alone(monkeypatch):
    """With one of the ``CLOSE_KERNELS`` set to None (as the end-to-end tests do) its caller runs the NumPy
    reference: the 9-state camera motion, the one-track update and STMP give the kernels-off arrays exactly."""
    from socialtrack_plugins.motion.cmc import camera_motion
    from socialtrack_plugins.social import stmp as S

    kf = VACKF("xywh", own_states=True)
    rng = np.random.default_rng(5)
    M, P = _states(kf, rng, 6)
    W = np.array([[1.0, 0.01, 3.0], [-0.01, 1.0, -2.0]])
    z = M[0, :4] + 1.0
    pred = S.STMP.pretrained("mot17")
    c = np.cumsum(rng.normal(0, 3, (3, 8, 2)), axis=1) + 500
    s = np.c_[rng.uniform(20, 60, 3), rng.uniform(60, 200, 3)]
    with monkeypatch.context() as mp:
        mp.setattr(kernels, "ENABLED", False)
        ref = camera_motion(M, P, W, sizes="abs"), kf.update(M[0], P[0], z), pred.predict(c, s)
    for name in CLOSE_KERNELS:
        monkeypatch.setattr(kernels, name, None)
    got = camera_motion(M, P, W, sizes="abs"), kf.update(M[0], P[0], z), pred.predict(c, s)
    for g, r in zip(got[:2], ref[:2]):
        assert np.array_equal(g[0], r[0]) and np.array_equal(g[1], r[1])
    assert np.array_equal(got[2], ref[2])


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("adaptive", [True, False])
def test_process_variances_kernel_equals_numpy(measurement, adaptive):
    """``kernels.process_var_disc`` against ``VACKF._base_process_var * _q_disc`` (with boxmot noise scales too),
    standing and moving tracks."""
    from types import SimpleNamespace

    rng = np.random.default_rng(12)
    fixed = (np.full(8, 4.0), np.array([0.5, 0.6, 0.7, 0.8, 0.1, 0.2, 0.3, 0.4]), np.array([9.0, 16.0, 1.0, 4.0]))
    for kw in ({}, {"noise_config": SimpleNamespace(process_position_scale=2.0, process_velocity_scale=0.5)},
               {"fixed_noise": fixed}):
        kf = VACKF(measurement, adaptive, config=SocialTrackConfig.preset("plus"), **kw)
        M, _ = _states(kf, rng, 40)
        got = kernels.process_var_disc(M, kf._xyah, kf.adaptive, kf.fixed_noise is not None, kf._qc_h, kf._qc_w,
                                       kf._qc_0, kf._fixed_q9, kf._q_disc, kf._std_weight_acceleration)
        assert np.array_equal(got, kf._base_process_var(M) * kf._q_disc), kw


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_checked_update_kernel_refuses_bad_input(measurement):
    """``kernels.kalman_update4_box`` (its results: ``test_one_track_update_kernel_is_close_to_lapack``) returns
    status 2 (nothing computed) for a NaN, an inf or a size <= 0 in the mean, the covariance or the box, which
    ``VACKF.update`` then names."""
    rng = np.random.default_rng(21)
    kf = VACKF(measurement, own_states=True)
    M, P = _states(kf, rng, 3)
    sp, a_var, no_fixed = kf._std_weight_position, 1e-1**2, np.zeros(9)
    m, C = M[1], P[1]
    z = m[:4].copy()
    for where, idx in (("mean", 0), ("mean", 3), ("cov", (4, 4)), ("z", 1)):
        for bad in (np.nan, np.inf):
            mm, cc, zz = m.copy(), C.copy(), z.copy()
            {"mean": mm, "cov": cc, "z": zz}[where][idx] = bad
            status, _, _, _ = kernels.kalman_update4_box(mm, cc, zz, measurement == "xyah", False, no_fixed, sp, 1.0,
                                                         a_var, 1e-4)
            assert status == 2
            with pytest.raises(ValueError, match="NaN|inf|finite"):
                kf.update(mm, cc, zz)
    for where, idx in (("mean", 3), ("z", 2), ("z", 3)):
        mm, zz = m.copy(), z.copy()
        {"mean": mm, "z": zz}[where][idx] = 0.0
        assert kernels.kalman_update4_box(mm, C, zz, measurement == "xyah", False, no_fixed, sp, 1.0, a_var,
                                          1e-4)[0] == 2
        with pytest.raises(ValueError):
            kf.update(mm, C, zz)


@needs_numba
def test_boxes_valid_kernel_is_the_mask_all():
    from socialtrack_plugins.adapters._common import _NO_EXTRA, valid_detection_mask

    rng = np.random.default_rng(17)
    for trial in range(300):
        n = int(rng.integers(1, 9))
        xy = rng.uniform(0, 500, (n, 2))
        boxes = np.hstack([xy, xy + rng.uniform(1, 80, (n, 2))])
        scores = rng.uniform(0, 1, (n, 2))
        k = int(rng.integers(0, 6))
        i = int(rng.integers(n))
        if k == 1:
            boxes[i, rng.integers(4)] = np.nan
        elif k == 2:
            boxes[i, rng.integers(4)] = -np.inf
        elif k == 3:
            boxes[i, 2] = boxes[i, 0]  # zero width
        elif k == 4:
            scores[i, rng.integers(2)] = np.nan
        elif k == 5:
            boxes[i, 1], boxes[i, 3] = boxes[i, 3], boxes[i, 1]  # y2 < y1
        assert kernels.boxes_valid(boxes, scores) == bool(valid_detection_mask(boxes, scores).all()), (trial, k)
        assert kernels.boxes_valid(boxes, _NO_EXTRA) == bool(valid_detection_mask(boxes).all()), (trial, k)
