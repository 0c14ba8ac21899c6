"""The handler's fast paths give bit-identical results to the checked public paths they bypass.

* host tracks read through ``id_attr`` (what the adapters pass) vs the same tracks wrapped in ``TrackView``s;
* the shipped STMP's ``_predict_screened`` (no input re-check) vs its checked ``predict``;
* ``gmcs.compensate`` (no input re-check) vs ``group_motion_compensation``;
* ``TrackHistory._record_rows`` from ``LowQualityHandler.record`` vs ``TrackHistory.record`` fed with
  ``box_geometry``;
* the decay-only handler (last observed frames only) vs the full history path on the same configuration;
* the compiled GMCS / STMP selection (``kernels.handler_select``) vs the NumPy selection.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

import socialtrack_plugins.kernels as kernels
from socialtrack_plugins.adapters._common import SocialTrackState, make_views
from socialtrack_plugins.config import SocialTrackConfig
from socialtrack_plugins.motion import VACKF
from socialtrack_plugins.social.gmcs import compensate, group_motion_compensation
from socialtrack_plugins.social.handler import LowQualityHandler, box_geometry
from socialtrack_plugins.social.history import NEVER, TrackHistory
from socialtrack_plugins.social.stmp import STMP


class HostTrack:
    """A host track whose id attribute is not ``track_id`` (boxmot's ``id``), with boxmot's score attribute
    ``conf`` (read by the tracklet-confidence term, which "plus" turns on)."""

    def __init__(self, tid, mean, cov, conf=0.9):
        self.id, self.mean, self.covariance, self.conf = tid, mean, cov, conf


class CheckedSTMP(STMP):
    """The shipped network with ``predict`` overridden, so the handler calls the checked ``predict``."""

    def predict(self, centres, sizes):
        return super().predict(centres, sizes)


class ViewHandler(LowQualityHandler):
    """Overrides step / record, so ``SocialTrackState`` hands it ``TrackView``s (the slow adapter path)."""

    def step(self, low, high, frame_id):
        assert all(type(t).__name__ == "TrackView" for t in list(low) + list(high))
        return super().step(low, high, frame_id)

    def record(self, tracks, frame_id, observed):
        assert all(type(t).__name__ == "TrackView" for t in tracks)
        return super().record(tracks, frame_id, observed)


def _scene(kf, rng, n):
    tracks = []
    for i in range(n):
        h = rng.uniform(50, 300)
        z = np.array([rng.uniform(0, 1500), rng.uniform(0, 900), 0.41, h])
        if kf.measurement == "xywh":
            z[2] *= h
        m, P = kf.initiate(z)
        m[4:6] = rng.normal(0, 2, 2) if i % 3 else 0.0  # a third standing
        tracks.append(HostTrack(100 + 7 * i, m, P))
    return tracks


def _drive(state: SocialTrackState, kf, tracks, rng, frames, ref_steps):
    """Predict all, update 'high' ones with noisy boxes, handler step + record; returns every step's result."""
    out = []
    for f in range(1, frames + 1):
        means, covs = kf.multi_predict(np.stack([t.mean for t in tracks]), np.stack([t.covariance for t in tracks]))
        for t, m, P in zip(tracks, means, covs):
            t.mean, t.covariance = m, P
        low_mask = rng.random(len(tracks)) < (0.5 if f > 9 else 0.05)
        high = [t for t, lo in zip(tracks, low_mask) if not lo]
        low = [t for t, lo in zip(tracks, low_mask) if lo]
        zs = []
        for t in high:
            z = t.mean[:4] + rng.normal(0, 1, 4) * [1, 1, 0.001, 1]
            t.mean, t.covariance = kf.update(t.mean, t.covariance, z)
            zs.append(z)
        if state.config.reupdate and high:
            state.reupdate(high, f, np.array(zs), id_attr="id")
        out.append(state.step(low, high, f, id_attr="id"))
        state.record(tracks, f, ~low_mask, id_attr="id")
        ref_steps.append([(t.mean.copy(), t.covariance.copy()) for t in tracks])
    return out


def _run(handler, kf, cfg, seed, n_tracks, frames):
    """Drive ``handler`` (through a ``SocialTrackState``) on a seeded scene; (step results, per-frame states)."""
    state = SocialTrackState(config=cfg, mode="adaptive", host="test", kf=kf, handler=handler)
    rng = np.random.default_rng(seed)
    tracks = _scene(kf, rng, n_tracks)
    states: list = []
    return _drive(state, kf, tracks, rng, frames, states), states


def _assert_same_runs(a, b, result_fields):
    """Two ``_run`` outputs are bit-identical: the named step-result fields and every track's mean / covariance."""
    (res_a, st_a), (res_b, st_b) = a, b
    for ra, rb in zip(res_a, res_b):
        for name in result_fields:
            np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))
    for fa, fb in zip(st_a, st_b):
        for (ma, Pa), (mb, Pb) in zip(fa, fb):
            np.testing.assert_array_equal(ma, mb)
            np.testing.assert_array_equal(Pa, Pb)


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("options", [{}, {"lost_velocity_decay": 0.9}])
def test_host_tracks_and_screened_stmp_equal_views_and_checked_stmp(measurement, options):
    cfg = SocialTrackConfig(**options)
    runs, handlers = [], []
    for handler_cls, stmp in ((LowQualityHandler, STMP.pretrained("mot17")), (ViewHandler, None)):
        kf = VACKF(measurement=measurement, adaptive=True)
        if stmp is None:
            stmp = CheckedSTMP.pretrained("mot17")
        handlers.append(handler_cls(kf, cfg, stmp=stmp))
        runs.append(_run(handlers[-1], kf, cfg, 11, 40, 30))
    h_a, h_b = handlers
    res_a = runs[0][0]
    assert sum(r.n_stmp for r in res_a) > 20 and sum(r.n_gmcs for r in res_a) > 20  # both modules exercised
    _assert_same_runs(*runs, ("gmcs_ids", "stmp_ids", "none_ids", "gmcs_centres", "stmp_centres"))
    assert h_a.stats == h_b.stats
    for name in ("_ids", "_used", "_frames", "_data", "_observed", "_last_frame", "_last_observed", "_run"):
        np.testing.assert_array_equal(getattr(h_a.history, name), getattr(h_b.history, name))


def test_screened_predict_equals_predict():
    net = STMP.pretrained("mot17")
    rng = np.random.default_rng(2)
    for b in (1, 3, 17):
        c = np.cumsum(rng.normal(0, 3, (b, 8, 2)), axis=1) + rng.uniform(0, 1000, (b, 1, 2))
        s = rng.uniform(10, 300, (b, 2))
        np.testing.assert_array_equal(net._predict_screened(c, s), net.predict(c, s))


def test_compensate_equals_the_checked_function():
    rng = np.random.default_rng(5)
    for n, m in ((0, 4), (5, 0), (1, 1), (12, 30), (40, 25)):
        args = [rng.uniform(0, 800, (n, 2)), rng.normal(0, 2, (n, 2)), rng.uniform(10, 90, n),
                rng.uniform(0, 800, (n, 2)), rng.normal(0, 2, (n, 2)), rng.uniform(0, 800, (m, 2)),
                rng.normal(0, 2, (m, 2)), rng.normal(0, 2, (m, 2))]
        args[1][::4] = 0.0  # standing tracks
        args[0][:2] = args[5][:1] if m and n else args[0][:2]  # co-located centres
        fast = compensate(*args, 0.3, 0.5, 1e-2)
        ref = group_motion_compensation(*args, threshold=0.3, min_speed=0.5, min_distance=1e-2)
        for a, b in zip(fast, ref):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
def test_handler_record_equals_the_public_history_record(measurement):
    kf = VACKF(measurement=measurement)
    handler = LowQualityHandler(kf, SocialTrackConfig(stmp=False))
    ref = TrackHistory(capacity=handler.history.capacity)
    rng = np.random.default_rng(9)
    tracks = _scene(kf, rng, 25)
    alive = np.ones(len(tracks), bool)
    for f in range(1, 60):
        alive ^= rng.random(len(tracks)) < 0.05  # deaths and (re)births: slots freed, pruned and reused
        live = [t for t, a in zip(tracks, alive) if a]
        for t in live:
            t.mean = t.mean.copy()
            t.mean[0:2] += t.mean[4:6]
        observed = rng.random(len(live)) < 0.7
        handler.record(live, f, observed, id_attr="id")
        means = np.stack([t.mean for t in live]) if live else np.zeros((0, 9))
        ref.record([t.id for t in live], f, *box_geometry(means, measurement), observed)
        for name in ("_ids", "_used", "_frames", "_data", "_observed", "_last_frame", "_last_observed", "_run",
                     "_segment_start"):
            np.testing.assert_array_equal(getattr(handler.history, name), getattr(ref, name), err_msg=name)


def test_views_still_work_for_handlers_that_take_views():
    # TrackView / make_views stay the protocol for any other handler object
    t = HostTrack(3, np.arange(9.0), np.eye(9))
    (v,) = make_views([t], "id")
    assert v.track_id == 3 and v.mean is t.mean
    v.mean = np.ones(9)
    assert (t.mean == 1).all()
    assert copy.copy(v).track is t


@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("cfg", [SocialTrackConfig(gmcs=False, stmp=False, lost_velocity_decay=0.9),
                                 SocialTrackConfig(gmcs=False, stmp=False, lost_velocity_decay=0.95, lowq_max_missed=3),
                                 SocialTrackConfig.preset("plus"),
                                 # "plus" as it resolves where reupdate_hosts leaves the re-update out
                                 SocialTrackConfig.preset("plus").replace(reupdate=False)],
                         ids=["decay", "decay_max_missed", "plus", "plus_without_reupdate"])
def test_decay_only_handler_equals_the_full_history_path(measurement, cfg):
    runs, handlers = [], []
    for full in (False, True):
        kf = VACKF(measurement=measurement, adaptive=True)
        handler = LowQualityHandler(kf, cfg)
        assert handler._decay_only
        handler._decay_only = not full  # the reference: the same handler through the full history path
        handlers.append(handler)
        runs.append(_run(handler, kf, cfg, 23, 30, 40))
    h_a, h_b = handlers
    assert h_a.stats["decayed"] > 50 and h_a.stats == h_b.stats
    assert (h_a.stats["reupdate"] > 20) == cfg.reupdate  # re-updates rebuilt states on both paths alike
    assert h_a._snapshots.keys() == h_b._snapshots.keys()
    # the decay-only path kept no history, the full path did
    assert (h_a.history._last_observed == NEVER).all() and not (h_b.history._last_observed == NEVER).all()
    _assert_same_runs(*runs, ("gmcs_ids", "stmp_ids", "none_ids"))


needs_numba = pytest.mark.skipif(not kernels.ENABLED, reason="numba not installed (pip install .[fast])")


@needs_numba
@pytest.mark.parametrize("measurement", ["xyah", "xywh"])
@pytest.mark.parametrize("options", [{}, {"gmcs": False}, {"stmp": False},
                                     {"gmcs_similarity_threshold": 0.2, "gmcs_min_speed": 0.0}])
def test_compiled_selection_equals_numpy_selection(measurement, options):
    cfg = SocialTrackConfig(**options)
    runs, handlers = [], []
    for compiled in (True, False):
        kf = VACKF(measurement=measurement, adaptive=True)
        h = LowQualityHandler(kf, cfg, stmp=STMP.pretrained("mot17") if cfg.stmp else None)
        assert h._compiled_select
        h._compiled_select = compiled
        handlers.append(h)
        runs.append(_run(h, kf, cfg, 23, 40, 30))
    res = runs[0][0]
    assert sum(r.n_stmp for r in res) > (10 if cfg.stmp else -1)  # each module that is on was exercised
    assert sum(r.n_gmcs for r in res) > (10 if cfg.gmcs else -1)
    _assert_same_runs(*runs, ("gmcs_ids", "stmp_ids", "none_ids", "gmcs_centres", "stmp_centres"))
    assert handlers[0].stats == handlers[1].stats


@pytest.mark.parametrize("options", [{"lost_velocity_decay": 0.9}, {"lowq_max_missed": 5},
                                     {"gmcs": False, "stmp": False}])
def test_compiled_selection_is_not_used_where_it_does_not_apply(options):
    h = LowQualityHandler(VACKF("xyah"), SocialTrackConfig(**options, **({} if "stmp" in options else {"stmp": False})))
    assert not h._compiled_select


@needs_numba
def test_compiled_selection_refuses_a_zero_width_as_numpy_does():
    msgs = []
    for compiled in (True, False):
        kf = VACKF("xywh")
        h = LowQualityHandler(kf, SocialTrackConfig(stmp=False))
        h._compiled_select = compiled
        m, P = kf.initiate(np.array([100.0, 100.0, 40.0, 100.0]))
        bad = m.copy()
        bad[2] = 0.0
        low, high = [HostTrack(1, bad, P)], [HostTrack(2, m.copy(), P.copy())]
        with pytest.raises(ValueError, match="low_width must be > 0") as err:
            h.step(low, high, 1, id_attr="id")
        msgs.append(str(err.value))
        assert low[0].mean[2] == 0.0 and h.stats["steps"] == 1 and h.stats["gmcs"] == 0  # nothing written
    assert msgs[0] == msgs[1]
