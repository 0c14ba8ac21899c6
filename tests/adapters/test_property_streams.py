"""Property-based tests (Hypothesis) of every patched host on random detection streams and random configs (issue 11).

Streams: a few objects moving at random constant velocities, seen with pixel noise, plus events at random frames:
empty frames, gaps longer than the hosts' lost-track buffer (30 frames), a burst of 1,000 random boxes, exact
duplicate rows, valid but degenerate boxes (1e-4 px, 1e5 px, thin, far outside the image), low scores, and bad rows
(NaN / inf corners, zero or negative width / height, NaN scores). Through each host's adapter (the drivers of
``test_plus_hosts.py``: boxmot ByteTrack / BotSort, ultralytics BYTETracker / BOTSORT, the official stand-in,
roboflow trackers ByteTrackTracker / BoTSORTTracker) with the ``paper`` and ``plus`` presets: no exception, finite
output, unique ids in every frame, every live track's covariance symmetric positive definite. All modules off: the
output equals the unpatched host's frame by frame on streams without bad rows.

Configs: random values of random fields (the right type, strings such as ``"false"`` / ``"1e-1"`` / ``"high"``,
NaN, inf, negative, bools, huge and tiny numbers): either ``SocialTrackConfig`` refuses them (``ValueError`` /
``TypeError``), or an adapter that does not wire an option (or cannot run it in that combination on that host)
refuses it at patch time with a ``ValueError`` naming it, or the patched tracker runs a stream without error.

Kept small for CI (``max_examples`` of a few per host and preset, derandomised so that every run draws the same
examples).
"""
from __future__ import annotations

import dataclasses
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from socialtrack_plugins.config import SocialTrackConfig  # noqa: E402

HERE = Path(__file__).resolve().parent
from host_drivers import HOSTS, Driver, real_frames  # noqa: F401

HOSTS = ["boxmot-bytetrack", "boxmot-botsort"] + HOSTS
ALL_OFF = SocialTrackConfig(vackf=False, gmcs=False, stmp=False)
W, H = 1920.0, 1080.0
BURST = 1000
GAP = (31, 45)  # frames without detections: longer than the hosts' 30-frame lost-track buffer

#: ``SOCIALTRACK_HYPOTHESIS_SCALE=20`` multiplies every ``max_examples`` and draws fresh random examples (a longer
#: local search); CI runs 1: the same derandomised examples every time
_SCALE = max(1, int(os.environ.get("SOCIALTRACK_HYPOTHESIS_SCALE", "1")))
_PROFILE = dict(deadline=None, derandomize=_SCALE == 1, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])

EVENTS = ("empty", "gap", "burst", "duplicates", "degenerate", "low", "bad")


@st.composite
def streams(draw, bad: bool = True):
    """(frames: list of (N, 6) float32 ``[x1, y1, x2, y2, score, cls]``, has_bad_rows); see ``make_stream``."""
    seed = draw(st.integers(0, 2**32 - 1))
    n_frames = draw(st.integers(1, 14))
    n_obj = draw(st.integers(0, 10))
    events = draw(st.lists(st.sampled_from(EVENTS if bad else EVENTS[:-1]), max_size=4))
    return make_stream(seed, n_frames, n_obj, events)


def make_stream(seed: int, n_frames: int, n_obj: int, events) -> tuple[list, bool]:
    """``n_obj`` objects over ``n_frames`` frames (plus the frames of a gap), each event at a random frame."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([0, 0], [W, H], (n_obj, 2))
    vel = rng.normal(0, 4, (n_obj, 2))
    size = rng.uniform([15, 40], [120, 300], (n_obj, 2))
    score = rng.uniform(0.3, 0.95, n_obj)
    where = {e: int(rng.integers(0, n_frames)) for e in events}
    frames, has_bad = [], False
    for f in range(n_frames):
        if where.get("gap") == f:
            frames += [np.zeros((0, 6), np.float32)] * int(rng.integers(*GAP))
        if where.get("empty") == f:
            frames.append(np.zeros((0, 6), np.float32))
            continue
        c = pos + f * vel + rng.normal(0, 1.5, pos.shape)
        seen = rng.random(n_obj) > 0.15
        rows = np.column_stack([c - size / 2, c + size / 2, score, np.zeros(n_obj)])[seen]
        if where.get("low") == f:
            rows[:, 4] = rng.uniform(0.1, 0.55, len(rows))
        extra = []
        if where.get("burst") == f:
            bc = rng.uniform([0, 0], [W, H], (BURST, 2))
            bs = rng.uniform(3, 250, (BURST, 2))
            extra.append(np.column_stack([bc - bs / 2, bc + bs / 2, rng.uniform(0.05, 1.0, BURST), np.zeros(BURST)]))
        if where.get("duplicates") == f and len(rows):
            extra.append(rows[rng.integers(0, len(rows), 3)])
        if where.get("degenerate") == f:
            extra.append(np.array([[500, 500, 500 + 1e-4, 500 + 1e-4, 0.9, 0],     # 1e-4 px
                                   [-5e4, -5e4, 5e4, 5e4, 0.9, 0],                 # 1e5 px
                                   [800, 100, 800.001, 700, 0.8, 0],               # thin
                                   [-9000, -9000, -8950, -8900, 0.9, 0],           # far outside
                                   [1919, 1079, 1925, 1090, 0.7, 0]], float))       # across the corner
        if where.get("bad") == f:
            has_bad = True
            extra.append(np.array([[np.nan, 300, 340, 380, 0.9, 0], [500, 300, np.inf, 380, 0.9, 0],
                                   [700, 300, 700, 380, 0.9, 0], [900, 300, 880, 380, 0.9, 0],
                                   [100, 400, 140, 400, 0.9, 0], [100, 600, 140, 680, np.nan, 0],
                                   [-np.inf, 0, 10, 10, 0.9, 0]], float))
        rows = np.vstack([rows, *extra]) if extra else rows
        frames.append(rng.permutation(rows).astype(np.float32) if len(rows) else np.zeros((0, 6), np.float32))
    return frames, has_bad


def _live_states(drv: Driver, tracker):
    if drv.family == "trackers":
        objs = [t.state_estimator for t in tracker.tracks]
    else:
        objs = [o for name in ("active_tracks", "tracked_stracks", "lost_stracks") for o in getattr(tracker, name, ())]
    return [(np.asarray(o.mean, float), np.asarray(o.covariance, float)) for o in objs
            if getattr(o, "covariance", None) is not None and getattr(o, "mean", None) is not None]


def _assert_pd(cov: np.ndarray, where: str) -> None:
    """Symmetric, positive variances, and positive definite: a Cholesky factor exists, or the smallest eigenvalue
    is a rounding-level negative (1e-9 of the largest), what VACKF accepts."""
    np.testing.assert_allclose(cov, cov.T, rtol=0, atol=1e-9 * np.abs(cov).max(), err_msg=where)
    assert (np.diag(cov) > 0).all(), f"{where}: variance <= 0: {np.diag(cov)}"
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        w = np.linalg.eigvalsh(cov)
        assert w[0] >= -1e-9 * np.abs(w).max(), f"{where}: not positive definite, eigenvalues {w}"


def _run_checked(drv: Driver, tracker, frames):
    outs = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the adapters warn once when they drop a bad row
        for k, f in enumerate(frames):
            out = drv.feed(tracker, f)
            assert np.isfinite(out).all(), f"frame {k}: non-finite output"
            assert len(np.unique(out[:, 4])) == len(out), f"frame {k}: duplicate ids"
            for mean, cov in _live_states(drv, tracker):
                assert np.isfinite(mean).all() and np.isfinite(cov).all(), f"frame {k}: non-finite state"
                _assert_pd(cov, f"frame {k}")
            outs.append(out)
    return outs


def _warps(drv: Driver, n: int, rng_seed: int):
    """Small random camera motion for the BoT-SORT hosts (translation of a few px, slight rotation / scale)."""
    if drv.kind != "botsort":
        return None
    rng = np.random.default_rng(rng_seed)
    w = np.repeat(np.eye(2, 3)[None], n, axis=0)
    w[:, :, 2] = rng.normal(0, 3, (n, 2))
    w[:, :2, :2] += rng.normal(0, 2e-3, (n, 2, 2))
    return w


#: explicit examples run first on every host: every event in one stream, and a burst on top of a busy scene
EVERYTHING = make_stream(11, 14, 10, EVENTS)
EVERYTHING_CLEAN = make_stream(12, 14, 10, EVENTS[:-1])
BUSY_BURST = make_stream(13, 6, 25, ("burst", "duplicates", "low"))


@pytest.mark.parametrize("preset", ["paper", "plus"])
@pytest.mark.parametrize("driver", HOSTS, indirect=True)
@settings(max_examples=6 * _SCALE, **_PROFILE)
@given(stream=streams())
@example(stream=EVERYTHING)
@example(stream=BUSY_BURST)
def test_random_streams_through_every_patched_host(driver, preset, stream):
    frames, _ = stream
    tracker = driver.build(preset, warps=_warps(driver, len(frames), len(frames)))
    _run_checked(driver, tracker, frames)


@pytest.mark.parametrize("driver", HOSTS, indirect=True)
@settings(max_examples=5 * _SCALE, **_PROFILE)
@given(stream=streams(bad=False))
@example(stream=EVERYTHING_CLEAN)
def test_all_off_equals_the_host_on_random_streams(driver, stream):
    frames, _ = stream
    warps = _warps(driver, len(frames), len(frames))
    counter = driver.counter()
    patched = driver.build(ALL_OFF, warps=warps)
    assert patched.socialtrack.mode == "host"
    if counter is not None:
        counter._count = 0  # official hosts: a process-global id counter
    outs = _run_checked(driver, patched, frames)
    if counter is not None:
        counter._count = 0
    host = driver.build(None, warps=warps, patched=False)
    for k, (f, out) in enumerate(zip(frames, outs)):
        np.testing.assert_array_equal(out, driver.feed(host, f), err_msg=f"frame {k}")


# ------------------------------------------------------------------------------------------------------------------
# random configs
# ------------------------------------------------------------------------------------------------------------------
_FIELDS = {f.name: f for f in dataclasses.fields(SocialTrackConfig)}
_DEFAULTS = SocialTrackConfig()
_JUNK = st.sampled_from(["false", "no", "true", "1e-1", "high", "", "nan", "inf", "-1", None, [], {}])
_NUMBERS = st.one_of(
    st.sampled_from([0.0, -0.0, -1.0, 1.0, 0.5, 2.0, 1e-300, 1e-12, 1e6, 1e12, 1e300, math.nan, math.inf, -math.inf]),
    st.floats(-10, 10, allow_nan=False), st.integers(-3, 40),
)


def _value(name: str):
    default = getattr(_DEFAULTS, name)
    if isinstance(default, bool):
        return st.one_of(st.booleans(), st.sampled_from([0, 1, "false", "True", None]), _JUNK)
    if name == "stmp_weights":
        return st.sampled_from(["mot17", "uavdt", "mot71", "missing.pt", "", 3])
    if isinstance(default, str):
        choices = {"host_own_on": ["", "trackers.ByteTrackTracker", "boxmot.ByteTrack,boxmot.BotSort"],
                   "mahalanobis_hosts": ["", "boxmot", "ultralytics.BYTETracker,boxmot.BotSort"],
                   "std_weight_velocity_hosts": ["", "boxmot,official", "ultralytics.BYTETracker"],
                   "reupdate_hosts": ["", "boxmot", "ultralytics.BYTETracker,boxmot.ByteTrack"],
                   "association_hosts": ["", "boxmot", "boxmot.ByteTrack"]}[name]
        return st.one_of(st.sampled_from(choices), st.sampled_from(["sideways", "MEAN", 1, None]))
    return st.one_of(_NUMBERS, st.booleans(), _JUNK)


@st.composite
def configs(draw):
    base = draw(st.sampled_from(["paper", "plus"]))
    names = draw(st.lists(st.sampled_from(sorted(_FIELDS)), min_size=1, max_size=5, unique=True))
    return base, {n: draw(_value(n)) for n in names}


@pytest.mark.parametrize("driver", HOSTS, indirect=True)
@settings(max_examples=12 * _SCALE, **_PROFILE)
@given(config=configs(), stream=streams())
def test_random_configs_are_refused_at_construction_or_run(driver, config, stream):
    base, changes = config
    try:
        cfg = SocialTrackConfig.preset(base).replace(**changes)
    except (ValueError, TypeError):
        return  # refused at construction (the message names the field: tests/test_reliability.py)
    frames, _ = stream
    try:
        tracker = driver.build(cfg, warps=_warps(driver, len(frames), 0))
    except ValueError as exc:
        # refused by the adapter: an option this host's adapter lacks, or one of the changed options that this
        # host cannot run in this combination; either way the message names what was wrong
        message = str(exc)
        assert "not wired into this host's adapter" in message or any(n in message for n in changes), exc
        return
    _run_checked(driver, tracker, frames)


@pytest.mark.parametrize("driver", ["official-botsort"], indirect=True)
def test_official_botsort_thin_box_under_camera_rotation(driver):
    thin = np.array([[800, 100, 800.001, 700, 0.8, 0]], np.float32)  # 1e-3 px wide, 600 px high
    frames = [thin] + [np.zeros((0, 6), np.float32)] * 3
    warps = np.repeat(np.eye(2, 3)[None], len(frames), axis=0)
    c, s = np.cos(2e-3), np.sin(2e-3)
    warps[:, :2, :2] = [[c, -s], [s, c]]  # 0.11 degrees per frame: kron(I4, R) alone gives w = c w - s h < 0
    tracker = driver.build("paper", warps=warps)
    _run_checked(driver, tracker, frames)  # (raised ValueError mid-sequence before the adapter floored the sizes)
    states = list(_live_states(driver, tracker))
    assert states and all(mean[2] >= 1e-4 and mean[3] > 500 for mean, _ in states)  # floored at VACKF's MIN_SIZE
