"""boxmot 25.0.0 adapter: equivalence with the host, seams, isolation, registration, errors.

Reference for "identical" is always the *unpatched* boxmot tracker run on the same real detections (MOT17 val half,
YOLOX-X ablation detections, the bundled benchmarks/data) — an independent implementation of the same maths.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

boxmot = pytest.importorskip("boxmot")

from boxmot import BotSort, ByteTrack  # noqa: E402

from socialtrack_plugins.adapters import boxmot as ad  # noqa: E402
from socialtrack_plugins.adapters._common import get_options  # noqa: E402
from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402
from socialtrack_plugins.data import (  # noqa: E402
    MOT17_VAL_SEQUENCES,
    iter_frames,
    read_detections,
    read_gmc,
    read_seqinfo,
    to_tracker_input,
    val_half_offset,
)
from socialtrack_plugins.data.bundled import mot17_split  # noqa: E402
from socialtrack_plugins.motion import VACKF  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
VAL = mot17_split("val-half")  # the bundled MOT17 val half (benchmarks/data, package data)
FIXTURES = Path(__file__).resolve().parents[1] / "data" / "fixtures"


# ---------------------------------------------------------------------------------------------------------------
# data and driving helpers
# ---------------------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _frames(seq: str, n: int) -> tuple:
    """First ``n`` val-half frames of ``seq`` as boxmot input arrays (N, 6) float32."""
    dets = read_detections(VAL.detections / f"{seq[:8]}.txt")
    return tuple(to_tracker_input(rows).astype(np.float32) for _, rows in iter_frames(dets, n))


def _gmc(seq: str) -> Path:
    return VAL.gmc / f"GMC-{seq[:8]}.txt"


def _run(tracker, frames) -> list[np.ndarray]:
    return [tracker.update(f) for f in frames]


def _sorted(out: np.ndarray) -> np.ndarray:
    return out[np.argsort(out[:, 4], kind="stable")] if len(out) else out


def _assert_same(a: list[np.ndarray], b: list[np.ndarray], atol: float = 0.0) -> None:
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b)):
        x, y = _sorted(x), _sorted(y)
        assert x.shape == y.shape, f"frame {k + 1}: {x.shape} vs {y.shape}"
        np.testing.assert_array_equal(x[:, 4], y[:, 4], err_msg=f"frame {k + 1}: ids differ")
        np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=f"frame {k + 1}")


def _assert_valid(outs: list[np.ndarray]) -> int:
    rows = 0
    for k, o in enumerate(outs):
        assert o.ndim == 2 and o.shape[1] == 8, f"frame {k + 1}: shape {o.shape}"
        assert np.isfinite(o).all(), f"frame {k + 1}: non-finite output"
        assert (o[:, 2] > o[:, 0]).all() and (o[:, 3] > o[:, 1]).all(), f"frame {k + 1}: w or h <= 0"
        assert len(np.unique(o[:, 4])) == len(o), f"frame {k + 1}: duplicate ids"
        rows += len(o)
    return rows


class CVPredictor:
    """Test double for STMP (no trained weights needed): constant-velocity extrapolation of the last centres."""

    history_length = 8

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, centres, sizes):
        self.calls += 1
        c = np.asarray(centres, float)
        return c[:, -1] + (c[:, -1] - c[:, -2])


def _host(name: str, seq: str = "MOT17-09-FRCNN", **kw):
    """Unpatched host with the official settings (BotSort with the file CMC of ``seq``)."""
    kwargs = ad.official_host_kwargs(name, seq)
    if name == "bytetrack":
        t = ByteTrack(**kwargs)
        t.det_thresh = t.track_thresh + 0.1
        return t
    t = BotSort(use_cmc=False, **kwargs, **kw)
    ad.install_file_cmc(t, _gmc(seq))
    return t


def _make(name: str, seq: str = "MOT17-09-FRCNN", **kw):
    gmc = {"gmc_file": _gmc(seq)} if name == "botsort" else {}
    return ad.make_tracker(name, sequence=seq, **gmc, **{"config": "paper", **kw})


HOSTS = ["bytetrack", "botsort"]


# ---------------------------------------------------------------------------------------------------------------
# equivalence with the host
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", HOSTS)
def test_all_modules_off_equals_unpatched(host):
    frames = _frames("MOT17-09-FRCNN", 100)
    ref = _run(_host(host), frames)
    t = _make(host, vackf=False, gmcs=False, stmp=False)
    assert t.socialtrack.mode == "host" and t.socialtrack.handler is None
    assert type(t.kalman_filter).__module__.startswith("boxmot.")
    out = _run(t, frames)
    _assert_same(ref, out)
    assert sum(len(o) for o in ref) > 500  # the slice really tracks people


@pytest.mark.parametrize("host", HOSTS)
def test_linear_vackf_equals_unpatched(host):
    """VACKF with adaptive=False (9 states, cubature rule, boxmot CMC on 9 states) reproduces the host."""
    frames = _frames("MOT17-09-FRCNN", 100)
    ref = _run(_host(host), frames)
    t = _make(host, vackf=False, gmcs=False, stmp=False, adaptive=False)
    assert isinstance(t.kalman_filter, VACKF) and t.kalman_filter.adaptive is False
    assert t.kalman_filter.measurement == ("xyah" if host == "bytetrack" else "xywh")
    out = _run(t, frames)
    assert all(tr.mean.shape == (9,) for tr in t.active_tracks + t.lost_stracks)
    _assert_same(ref, out, atol=1e-3)  # outputs are float32 pixels


def test_file_cmc_changes_botsort_and_is_indexed_per_update():
    frames = _frames("MOT17-13-FRCNN", 60)  # MOT17-13: moving camera
    with_cmc = _host("botsort", "MOT17-13-FRCNN")
    no_cmc = BotSort(use_cmc=False, **ad.official_host_kwargs("botsort", "MOT17-13-FRCNN"))
    a, b = _run(with_cmc, frames), _run(no_cmc, frames)
    assert with_cmc.cmc.index == 60
    assert any(x.shape != y.shape or np.abs(_sorted(x) - _sorted(y)).max() > 1.0 for x, y in zip(a, b))
    with_cmc.reset()
    assert with_cmc.cmc.index == 0


# ---------------------------------------------------------------------------------------------------------------
# camera motion on 9-state means
# ---------------------------------------------------------------------------------------------------------------
def test_aabb_camera_motion_matches_boxmot_transform():
    from boxmot.trackers.common.geometry import xywh2xyxy, xyxy2xywh
    from boxmot.trackers.common.geometry.obb import transform_aabb_kalman_state

    rng = np.random.default_rng(1)
    n = 12
    means = np.c_[rng.uniform(100, 1800, (n, 2)), rng.uniform(20, 300, (n, 2)), rng.normal(0, 3, (n, 4))]
    a = rng.normal(size=(n, 8, 8))
    covs = a @ a.transpose(0, 2, 1) + np.eye(8)
    warps = [
        read_gmc(_gmc("MOT17-13-FRCNN"))[50],
        np.array([[0.97, 0.06, 12.0], [-0.05, 1.03, -8.0]]),
        np.array([[1.0, 0.01, 3.0], [0.002, 0.99, 2.0], [1e-5, -2e-5, 1.0]]),  # homography
    ]
    for warp in warps:
        m, P = ad.aabb_camera_motion(means, covs, warp)
        for i in range(n):
            rm, rP = transform_aabb_kalman_state(
                means[i], covs[i], warp,
                measurement_to_box=lambda v: xywh2xyxy(v[:4]),
                box_to_measurement=lambda b: xyxy2xywh(b[:4]),
                velocity_measurement_indices=(0, 1, 2, 3),
            )
            np.testing.assert_allclose(m[i], rm, rtol=1e-8, atol=1e-7)
            np.testing.assert_allclose(P[i], rP, rtol=1e-7, atol=1e-7 * np.abs(rP).max())
    # 9 states: host block as for 8 states; acceleration scaled by the speed factor |A u| of the affine part
    m9 = np.c_[means, rng.normal(size=n)]
    P9 = np.zeros((n, 9, 9))
    P9[:, :8, :8] = covs
    P9[:, 8, 8] = 2.0
    P9[:, 8, :8] = P9[:, :8, 8] = 0.1
    o9, Q9 = ad.aabb_camera_motion(m9, P9, warps[1])
    o8, Q8 = ad.aabb_camera_motion(means, covs, warps[1])
    np.testing.assert_allclose(o9[:, :8], o8, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Q9[:, :8, :8], Q8, rtol=0, atol=1e-9)
    A = warps[1][:, :2]
    u = means[:, 4:6] / np.linalg.norm(means[:, 4:6], axis=1, keepdims=True)
    c = np.linalg.norm(u @ A.T, axis=1)
    assert np.abs(c - 1).max() > 1e-3  # the check below can fail
    np.testing.assert_allclose(o9[:, 8], c * m9[:, 8], rtol=1e-12)
    np.testing.assert_allclose(Q9[:, 8, 8], c**2 * P9[:, 8, 8], rtol=1e-12)
    # a rotation + translation leaves the acceleration unchanged
    th = 0.01
    rot = np.array([[np.cos(th), -np.sin(th), 4.0], [np.sin(th), np.cos(th), -2.0]])
    np.testing.assert_allclose(ad.aabb_camera_motion(m9, P9, rot)[0][:, 8], m9[:, 8], rtol=1e-12)
    # identity warp: unchanged
    o, Q = ad.aabb_camera_motion(m9, P9, np.eye(2, 3))
    np.testing.assert_array_equal(o, m9)
    np.testing.assert_array_equal(Q, P9)
    with pytest.raises(ValueError, match="2x3 affine or 3x3"):
        ad.aabb_camera_motion(m9, P9, np.eye(2))
    with pytest.raises(ValueError, match=r"\(N, 8\|9\)"):
        ad.aabb_camera_motion(m9[:, :7], P9[:, :7, :7], np.eye(2, 3))


def _official_multi_gmc(tracks, warp):
    """BoT-SORT's multi_gmc (tracker/bot_sort.py:67-83) for 8-state tracks, written out as the reference."""
    R, t = warp[:, :2], warp[:, 2]
    M = np.kron(np.eye(4), R)
    for tr in tracks:
        m = M @ tr.mean
        m[:2] += t
        tr.mean, tr.covariance = m, M @ tr.covariance @ M.T


def test_cmc_official_formula_matches_botsort_reference():
    import types

    seq = "MOT17-13-FRCNN"
    frames = _frames(seq, 60)
    ref_t = _host("botsort", seq)
    ref_t._apply_aabb_camera_motion_compensation = types.MethodType(
        lambda self, dets, img, pool, unc: _official_multi_gmc(list(pool) + list(unc), self.cmc.apply(img)), ref_t
    )
    ref = _run(ref_t, frames)
    out = _run(_make("botsort", seq, vackf=False, gmcs=False, stmp=False, adaptive=False, cmc="official"), frames)
    _assert_same(ref, out, atol=1e-3)
    host_cmc = _run(_host("botsort", seq), frames)  # boxmot's own formula gives different boxes
    assert any(x.shape != y.shape or np.abs(_sorted(x) - _sorted(y)).max() > 1e-3 for x, y in zip(ref, host_cmc))
    with pytest.raises(ValueError, match="cmc must be"):
        ad.patch(BotSort(use_embeddings=False, use_cmc=False), cmc="kron", config="paper")
    # an instance override would shadow the generated subclass's method: patch() refuses it
    ref_t.reset()
    with pytest.raises(ValueError, match="shadow"):
        ad.patch(ref_t, stmp=False, config="paper")
    assert not ad.is_patched(ref_t) and type(ref_t) is BotSort


def test_file_cmc_indexing_follows_official_applyfile():
    path = _gmc("MOT17-04-FRCNN")
    warps = read_gmc(path)
    cmc = ad.FileCMC(path)
    assert len(cmc) == 524 == read_seqinfo(VAL.gt / "MOT17-04-FRCNN").length
    np.testing.assert_array_equal(cmc.apply(None), np.eye(2, 3))  # first update -> line 0 (identity)
    np.testing.assert_array_equal(cmc.apply(None), warps[1])
    # line k of the ablation file = 0-based val frame k = line k + N//2 + 1 of the full-sequence file
    full = read_gmc(FIXTURES / "GMC-MOT17-04.txt")
    off = val_half_offset(1050)
    np.testing.assert_allclose(cmc.apply(None), full[2 + off], atol=1e-6)
    cmc.seek(523)
    cmc.apply(None)
    with pytest.raises(ValueError, match="524 lines"):
        cmc.apply(None)
    cmc.reset()
    assert cmc.index == 0
    with pytest.raises(ValueError, match=r"\(F, 2, 3\)"):
        ad.FileCMC(np.zeros((3, 3, 3)))
    with pytest.raises(FileNotFoundError):
        ad.FileCMC(VAL.gmc / "nope.txt")


# ---------------------------------------------------------------------------------------------------------------
# modules on: valid outputs on every val-half sequence, seams fed correctly
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", HOSTS)
def test_modules_on_valid_on_all_val_sequences(host):
    total = {"gmcs": 0, "stmp": 0}
    for seq in MOT17_VAL_SEQUENCES:
        pred = CVPredictor()
        t = _make(host, seq, stmp_model=pred)
        assert isinstance(t.kalman_filter, VACKF) and t.kalman_filter.adaptive
        rows = _assert_valid(_run(t, _frames(seq, 40)))
        assert rows > 0, seq
        stats = t.socialtrack.stats
        assert stats["frames"] == 40
        total["gmcs"] += stats["gmcs"]
        total["stmp"] += stats["stmp"]
        assert stats["stmp"] == 0 or pred.calls > 0
    assert total["gmcs"] > 0 and total["stmp"] > 0, total


class _Spy:
    """Wraps a handler, checking what the adapter passes at the seam and to record()."""

    def __init__(self, handler, tracker):
        self.h, self.t = handler, tracker
        self.steps = self.records = 0
        self.warps = []

    def apply_camera_motion(self, warp):
        assert self.steps == self.t.frame_count - 1  # before this frame's step
        self.warps.append((self.t.frame_count, np.asarray(warp).copy()))
        return self.h.apply_camera_motion(warp)

    def __getattr__(self, name):
        return getattr(self.h, name)

    def step(self, low, high, frame_id):
        t = self.t
        assert frame_id == t.frame_count
        low_t = [v.track for v in low]
        high_t = [v.track for v in high]
        assert all(tr.frame_id == frame_id for tr in high_t)  # matched: already updated this frame
        assert all(tr.frame_id < frame_id for tr in low_t)  # unmatched: not updated this frame
        assert not ({id(x) for x in low_t} & {id(x) for x in high_t})
        assert len({v.track_id for v in low + high}) == len(low) + len(high)
        pool = [tr for tr in t.active_tracks if tr.is_activated] + list(t.lost_stracks)
        assert {id(x) for x in low_t + high_t} == {id(x) for x in pool}
        self.steps += 1
        return self.h.step(low, high, frame_id)

    def record(self, tracks, frame_id, observed):
        t = self.t
        trs = [v.track for v in tracks]
        assert frame_id == t.frame_count
        assert {id(x) for x in trs} == {id(x) for x in t.active_tracks + t.lost_stracks}
        # independent invariant: after a boxmot update every track left in active_tracks was matched or
        # created this frame, and every lost track was not
        obs = dict(zip(map(id, trs), np.asarray(observed)))
        assert all(obs[id(x)] for x in t.active_tracks)
        assert not any(obs[id(x)] for x in t.lost_stracks)
        self.records += 1
        return self.h.record(tracks, frame_id, observed)


@pytest.mark.parametrize("host", HOSTS)
def test_seam_inputs_and_record(host):
    t = _make(host, "MOT17-04-FRCNN", stmp_model=CVPredictor())
    spy = _Spy(t.socialtrack.handler, t)
    t.socialtrack.handler = spy
    _run(t, _frames("MOT17-04-FRCNN", 25))
    assert spy.steps == 25 and spy.records == 25
    if host == "botsort":  # history warped with the GMC file line of every non-identity frame, in order
        lines = read_gmc(_gmc("MOT17-04-FRCNN"))[:25]
        keep = [k for k in range(25) if not np.array_equal(lines[k], np.eye(2, 3))]
        assert [f for f, _ in spy.warps] == [k + 1 for k in keep] and len(keep) >= 20
        np.testing.assert_array_equal(np.stack([w for _, w in spy.warps]), lines[keep])
    else:
        assert spy.warps == []


def test_per_class_vackf_only_equals_host():
    """per_class=True: VACKF alone is supported (one shared filter, class-local collections); linear = host."""
    frames = [f.copy() for f in _frames("MOT17-09-FRCNN", 40)]
    for f in frames:
        f[1::2, 5] = 1.0  # two classes
    ref = _run(ByteTrack(per_class=True, track_thresh=0.6), frames)
    lin = _run(ad.patch(ByteTrack(per_class=True, track_thresh=0.6), vackf=False, gmcs=False, stmp=False,
                        adaptive=False, config="paper"), frames)
    _assert_same(ref, lin, atol=1e-3)
    _assert_valid(_run(ad.patch(ByteTrack(per_class=True, track_thresh=0.6), gmcs=False, stmp=False, config="paper"), frames))


# ---------------------------------------------------------------------------------------------------------------
# isolation, unpatch, reset
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("host", HOSTS)
def test_two_patched_and_one_unpatched_do_not_interfere(host):
    frames = _frames("MOT17-02-FRCNN", 30)

    def fresh():
        return (
            _make(host, "MOT17-02-FRCNN", stmp_model=CVPredictor()),
            _make(host, "MOT17-02-FRCNN", config={"gmcs_noise_scale": 1.0}, stmp=False),
            _host(host, "MOT17-02-FRCNN"),
        )

    alone = [_run(t, frames) for t in fresh()]
    trio = fresh()
    together = [[], [], []]
    for f in frames:  # interleaved, frame by frame
        for i, t in enumerate(trio):
            together[i].append(t.update(f))
    for a, b in zip(alone, together):
        _assert_same(a, b)
    # and the patched trackers really differ from the host
    assert any(x.shape != y.shape or np.abs(_sorted(x) - _sorted(y)).max() > 1e-3
               for x, y in zip(alone[0], alone[2]))
    assert not ad.is_patched(trio[2]) and "reset" not in trio[2].__dict__


@pytest.mark.parametrize("host", HOSTS)
def test_unpatch_restores_host_behaviour(host):
    frames = _frames("MOT17-10-FRCNN", 40)
    ref = _run(_host(host, "MOT17-10-FRCNN"), frames)
    t = _host(host, "MOT17-10-FRCNN")
    host_kf = t.kalman_filter
    ad.patch(t, stmp_model=CVPredictor(), config="paper")
    _run(t, frames[:10])
    ad.unpatch(t)
    # the host's reset() (run by unpatch because frames were seen) rebuilds its own linear filter
    assert type(t.kalman_filter) is type(host_kf) and not hasattr(t, "socialtrack")
    assert not {"reset", "_track_detections", "_second_association", "_socialtrack_seam",
                "_apply_aabb_camera_motion_compensation"} & set(t.__dict__)
    assert t.frame_count == 0  # unpatch resets a tracker that ran frames
    _assert_same(ref, _run(t, frames))
    with pytest.raises(ValueError, match="not patched"):
        ad.unpatch(t)


@pytest.mark.parametrize("host", HOSTS)
def test_reset_keeps_patch(host):
    frames = _frames("MOT17-11-FRCNN", 30)
    t = _make(host, "MOT17-11-FRCNN", stmp_model=CVPredictor())
    kf = t.kalman_filter
    first = _run(t, frames)
    t.reset()
    assert t.kalman_filter is kf and t.socialtrack.kf is kf and t.frame_count == 0
    if host == "botsort":
        assert t.cmc.index == 0
    second = _run(t, frames)
    _assert_same(first, second)  # same sequence after reset -> same output (history was cleared)
    fresh = _run(_make(host, "MOT17-11-FRCNN", stmp_model=CVPredictor()), frames)
    _assert_same(first, fresh)


# ---------------------------------------------------------------------------------------------------------------
# subclasses, registration, workers
# ---------------------------------------------------------------------------------------------------------------
def test_subclasses_and_register_unregister(tmp_path):
    from boxmot import create_tracker
    from boxmot.trackers.specs import TrackerSpec

    t = ad.SocialByteTrack(track_thresh=0.6, socialtrack={"gmcs": False}, stmp=False)
    assert isinstance(t, ByteTrack) and isinstance(t.kalman_filter, VACKF) and t.socialtrack.handler is None
    b = ad.SocialBotSort(use_embeddings=False, use_cmc=False, vackf=False, gmcs=False, stmp=False, socialtrack="paper")
    assert b.socialtrack.mode == "host"
    cfg = tmp_path / "st.yaml"
    SocialTrackConfig(stmp=False, lowq_max_missed=5).to_yaml(cfg)
    try:
        ad.register(cfg)
        bt = create_tracker(TrackerSpec("bytetrack"))
        bs = create_tracker(TrackerSpec("botsort", options=(("use_embeddings", False),)))
        assert isinstance(bt, ad.SocialByteTrack) and isinstance(bs, ad.SocialBotSort)
        assert bt.socialtrack.config.lowq_max_missed == 5 and not bt.socialtrack.config.stmp
        assert bt.track_thresh == 0.6  # boxmot's YAML defaults still apply
        assert isinstance(bs.kalman_filter, VACKF) and bs.kalman_filter.measurement == "xywh"
    finally:
        ad.unregister()
    plain = create_tracker(TrackerSpec("bytetrack"))
    assert type(plain) is ByteTrack and not ad.is_patched(plain)
    assert not hasattr(boxmot.trackers.box.bytetrack.tracker.run_association_stage, "__socialtrack_wrapped__")


def _cached_build(root: Path, seqs: tuple[str, ...], n: int) -> Path:
    """A boxmot cached-detection build (Parquet) of the first ``n`` val-half frames of ``seqs``."""
    from boxmot.datasets.schema import INSTANCES_ARTIFACT, SAMPLES_ARTIFACT
    from boxmot.datasets.storage import ParquetShardWriter
    from boxmot.engine.materialization import BuildPlan, PublishOptions, StagePlan, finalize_build, fingerprint

    detect = StagePlan.create("detect", component={"id": "yolox-x-ablation-cached"})
    final = StagePlan.create("finalize", depends_on=("detect",), upstream_fingerprints=(detect.fingerprint,))
    plan = BuildPlan.create(
        build_root=root, dataset_name="mot17-valhalf-slice", box_type="aabb",
        source_fingerprint=fingerprint({"sequences": list(seqs), "frames": n}),
        publish=PublishOptions(image_references=False), stages=(detect, final),
        metadata={"dataset_id": "mot17-valhalf-slice", "split": "val"},
    )
    plan.staging_root.mkdir(parents=True)
    samples, instances = [], []
    for seq in seqs:
        for i, dets in enumerate(_frames(seq, n)):
            sid = f"{seq}/{i:04d}"
            samples.append(dict(sample_id=sid, split="val", sequence_id=seq, frame_index=i, timestamp_s=i / 30.0,
                                image_ref=None, height=1080, width=1920))
            instances += [
                dict(instance_id=f"{plan.build_id}:{sid}:{j}", sample_id=sid, detection_index=j, x1=float(d[0]),
                     y1=float(d[1]), x2=float(d[2]), y2=float(d[3]), score=float(d[4]), class_id=0)
                for j, d in enumerate(dets)
            ]
    writer = ParquetShardWriter(plan.staging_root, box_type="aabb")
    writer.write(SAMPLES_ARTIFACT, samples, shard_index=0)
    writer.write(INSTANCES_ARTIFACT, instances, shard_index=0)
    return finalize_build(plan)


_REPLAY_SEQS = ("MOT17-09-FRCNN", "MOT17-02-FRCNN")


@pytest.fixture(scope="module")
def cached_build(tmp_path_factory):
    return _cached_build(tmp_path_factory.mktemp("builds"), _REPLAY_SEQS, 20)


def _read_results(folder: Path) -> dict[str, np.ndarray]:
    return {seq: np.loadtxt(folder / f"{seq}.txt", delimiter=",", ndmin=2) for seq in _REPLAY_SEQS}


def test_boxmot_replay_with_injected_patched_tracker(cached_build, tmp_path):
    """boxmot's own cached replay (serial injected-tracker path, reset() between sequences) runs the patched
    tracker; its result files equal a fresh patched tracker run per sequence."""
    from boxmot.engine.eval.replay import replay_build
    from boxmot.trackers.specs import TrackerSpec

    t = ad.make_tracker("bytetrack", stmp_model=CVPredictor(), config="paper")
    result = replay_build(cached_build, TrackerSpec("bytetrack"), split="val", output_dir=tmp_path, tracker=t)
    assert result.frames == 40
    assert t.socialtrack.stats["frames"] == 40 and t.socialtrack.stats["gmcs"] > 0
    files = _read_results(tmp_path)
    for seq in _REPLAY_SEQS:
        direct = _run(ad.make_tracker("bytetrack", stmp_model=CVPredictor(), config="paper"), _frames(seq, 20))
        rows = np.concatenate([np.c_[np.full(len(o), k + 1), o[:, 4], o[:, 0:2], o[:, 2:4] - o[:, 0:2]]
                               for k, o in enumerate(direct)])
        np.testing.assert_allclose(files[seq][:, :6], rows, atol=1e-3)


def test_spawned_replay_workers_use_registered_class_via_env_hook(cached_build, tmp_path):
    """boxmot's default replay spawns one worker per sequence; the env-gated sitecustomize hook makes each worker's
    create_tracker build SocialByteTrack. Its files must equal an in-process patched run and differ from the host."""
    from boxmot import create_tracker
    from boxmot.engine.eval.replay import replay_build
    from boxmot.trackers.specs import TrackerSpec

    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text("import socialtrack_plugins.adapters.boxmot as m\nm.register_from_env()\n")
    cfg = SocialTrackConfig(stmp=False)  # the workers cannot be handed a test STMP; GMCS + VACKF only
    cfg.to_yaml(tmp_path / "cfg.yaml")
    (tmp_path / "main.py").write_text(textwrap.dedent(
        """
        import sys
        from boxmot.engine.eval.replay import replay_build
        from boxmot.trackers.specs import TrackerSpec

        if __name__ == "__main__":
            replay_build(sys.argv[1], TrackerSpec("bytetrack"), split="val", output_dir=sys.argv[2], workers=1)
        """
    ))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(hook), os.environ.get("PYTHONPATH", "")]))
    env.update(SOCIALTRACK_BOXMOT="1", SOCIALTRACK_CONFIG=str(tmp_path / "cfg.yaml"))
    out = subprocess.run([sys.executable, str(tmp_path / "main.py"), str(cached_build), str(tmp_path / "spawned")],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    spawned = _read_results(tmp_path / "spawned")

    inproc = ad.patch(create_tracker(TrackerSpec("bytetrack")), config=cfg)
    replay_build(cached_build, TrackerSpec("bytetrack"), split="val", output_dir=tmp_path / "inproc", tracker=inproc)
    host = create_tracker(TrackerSpec("bytetrack"))
    replay_build(cached_build, TrackerSpec("bytetrack"), split="val", output_dir=tmp_path / "host", tracker=host)
    expected, plain = _read_results(tmp_path / "inproc"), _read_results(tmp_path / "host")
    for seq in _REPLAY_SEQS:
        np.testing.assert_array_equal(spawned[seq], expected[seq])
    assert any(spawned[s].shape != plain[s].shape or np.abs(spawned[s] - plain[s]).max() > 1e-3 for s in _REPLAY_SEQS)
    assert ad.register_from_env({}) is False  # without the variable the hook does nothing
    with pytest.raises(ValueError, match="SOCIALTRACK_CONFIG"):
        ad.register_from_env({"SOCIALTRACK_BOXMOT": "1", "SOCIALTRACK_CONFIG": str(tmp_path / "missing.yaml")})


# ---------------------------------------------------------------------------------------------------------------
# errors and config
# ---------------------------------------------------------------------------------------------------------------
def test_errors():
    from boxmot.trackers.box.bytetrack.native import NativeByteTrackTracker

    with pytest.raises(TypeError, match="supports boxmot ByteTrack and BotSort"):
        ad.patch(object(), config="paper")
    from boxmot import OcSort

    with pytest.raises(TypeError):
        ad.patch(OcSort(), config="paper")
    native = object.__new__(NativeByteTrackTracker)  # no C++ build needed to test the guard
    with pytest.raises(ValueError, match="C\\+\\+ backend"):
        ad.patch(native, config="paper")
    with pytest.raises(ValueError, match="OBB"):
        ad.patch(ByteTrack(is_obb=True), config="paper")
    with pytest.raises(ValueError, match="per_class"):
        ad.patch(ByteTrack(per_class=True), config="paper")
    per_class = ad.patch(ByteTrack(per_class=True), gmcs=False, stmp=False, config="paper")  # VACKF alone is fine per class
    assert isinstance(per_class.kalman_filter, VACKF)
    with pytest.raises(ValueError, match="variable_dt"):
        ad.patch(ByteTrack(variable_dt=True), config="paper")
    t = ad.patch(ByteTrack(), stmp=False, config="paper")
    state = t.socialtrack
    assert ad.patch(t, stmp=False, config="paper") is t and t.socialtrack is state  # same settings: no-op
    assert ad.patch(t, config={"stmp": False}) is t
    with pytest.raises(ValueError, match="different settings.*gmcs_noise_scale"):
        ad.patch(t, stmp=False, config={"gmcs_noise_scale": 3.0})
    with pytest.raises(ValueError, match="different settings"):
        ad.patch(t, config="paper")  # stmp now True
    b = ad.patch(BotSort(use_embeddings=False, use_cmc=False), stmp=False, cmc="official", config="paper")
    assert ad.patch(b, stmp=False, cmc="official", config="paper") is b and get_options(b).cmc == "official"
    assert ad.patch(b, stmp=False, config="paper") is b and get_options(b).cmc == "official"  # host options left as they are
    with pytest.raises(ValueError, match="cmc='official' is a BotSort option"):
        ad.patch(ByteTrack(), cmc="official", config="paper")
    with pytest.raises(ValueError, match="new_track_thresh must be"):
        ad.patch(ByteTrack(), new_track_thresh=1.5, config="paper")
    with pytest.raises(TypeError, match="unknown keyword"):
        ad.patch(ByteTrack(), det_thresh=0.7, config="paper")
    used = ByteTrack()
    used.update(np.array([[10, 10, 50, 90, 0.9, 0]], np.float32))
    with pytest.raises(ValueError, match="before its first update"):
        ad.patch(used, config="paper")
    with pytest.raises(ValueError, match="unknown SocialTrackConfig key"):
        ad.patch(ByteTrack(), config={"gmcs_thresh": 1})
    with pytest.raises(TypeError, match="config must be"):
        ad.patch(ByteTrack(), config=3)
    with pytest.raises(ValueError, match="host must be"):
        ad.make_tracker("sort", config="paper")
    with pytest.raises(ValueError, match="BotSort only"):
        ad.make_tracker("bytetrack", gmc_file="x.txt", config="paper")


def test_yaml_config_and_toggles(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text("socialtrack:\n  gmcs: false\n  stmp: false\n  accel_threshold: 0.2\n")
    t = ad.patch(ByteTrack(), config=path)
    assert t.socialtrack.config.accel_threshold == 0.2
    assert t.socialtrack.handler is None and t.socialtrack.mode == "adaptive"
    assert t.kalman_filter.accel_threshold == 0.2
    t2 = ad.patch(BotSort(use_embeddings=False, use_cmc=False), config=str(path), gmcs=True)  # keyword wins
    assert t2.socialtrack.config.gmcs and t2.socialtrack.handler is not None
    t3 = ad.patch(ByteTrack(), config=path, vackf=False, gmcs=True)
    assert t3.socialtrack.mode == "linear" and not t3.kalman_filter.adaptive


def test_official_host_kwargs():
    assert ad.official_host_kwargs("bytetrack", "MOT17-05-FRCNN")["track_buffer"] == 14
    assert ad.official_host_kwargs("bytetrack", "MOT17-13-FRCNN")["track_buffer"] == 25
    k = ad.official_host_kwargs("botsort", "MOT17-09-FRCNN")
    assert k["track_high_thresh"] == 0.6 and k["new_track_thresh"] == 0.7 and not k["use_embeddings"]
    t = ad.make_tracker("bytetrack", sequence="MOT17-02-FRCNN", vackf=False, gmcs=False, stmp=False, config="paper")
    assert t.det_thresh == pytest.approx(0.7) and t.match_thresh == 0.9
