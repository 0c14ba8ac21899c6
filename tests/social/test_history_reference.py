"""TrackHistory (vectorised ring buffer) against a straightforward per-track dictionary reference.

The reference keeps every recorded frame of every track in a dict and answers each query by its definition in
the ``social.history`` docstrings, one track at a time. Random streams (births, deaths, gaps, predicted frames,
explicit drops, camera motion, resets) must give identical answers, NaN positions included.
"""
from __future__ import annotations

import numpy as np
import pytest

from socialtrack_plugins.social.history import NEVER, TrackHistory


class ReferenceHistory:
    def __init__(self, capacity: int, prune_after: int) -> None:
        self.capacity, self.prune_after = capacity, prune_after
        self.tracks: dict[int, dict[int, tuple[np.ndarray, bool]]] = {}

    def record(self, ids, frame, centres, sizes, vels, observed):
        for tid in [t for t, d in self.tracks.items() if max(d) < frame - self.prune_after]:
            del self.tracks[tid]
        for i, tid in enumerate(ids):
            entry = np.concatenate([centres[i], sizes[i], vels[i]])
            self.tracks.setdefault(int(tid), {})[frame] = (entry, bool(observed[i]))

    def drop(self, ids):
        for tid in ids:
            self.tracks.pop(int(tid), None)

    def warp(self, A, t):
        for d in self.tracks.values():
            for f, (e, o) in d.items():
                e = e.copy()
                e[0:2] = A @ e[0:2] + t
                e[4:6] = A @ e[4:6]
                d[f] = (e, o)

    def _entry(self, tid, frame):
        d = self.tracks.get(int(tid))
        if d is None or frame not in d:
            return None
        # in a ring of `capacity` frames, a later frame with the same position overwrote it
        if any(g > frame and (g - frame) % self.capacity == 0 for g in d):
            return None
        return d[frame]

    def at(self, ids, frame):
        out = np.full((len(ids), 6), np.nan)
        obs = np.zeros(len(ids), bool)
        valid = np.zeros(len(ids), bool)
        for i, tid in enumerate(ids):
            e = self._entry(tid, frame)
            if e is not None:
                out[i], obs[i], valid[i] = e[0], e[1], True
        return out, obs, valid

    def window(self, ids, frame, length):
        out = np.full((len(ids), length, 6), np.nan)
        obs = np.zeros((len(ids), length), bool)
        present = np.zeros((len(ids), length), bool)
        for i, tid in enumerate(ids):
            for k in range(length):
                e = self._entry(tid, frame - length + k)
                if e is not None:
                    out[i, k], obs[i, k], present[i, k] = e[0], e[1], True
        return out, obs, present

    def missed(self, ids, frame):
        out = []
        for tid in ids:
            d = self.tracks.get(int(tid), {})
            seen = [f for f, (_, o) in d.items() if o]
            out.append(frame - max(seen) if seen else -NEVER)
        return np.array(out)

    def observed_run(self, ids, frame):
        out = []
        for tid in ids:
            d = self.tracks.get(int(tid), {})
            seen = [f for f, (_, o) in d.items() if o]
            if not seen or max(d) != frame - 1:
                out.append(0)
                continue
            last = max(seen)
            run = 0
            while (last - run) in d and d[last - run][1]:
                run += 1
            gap_free = all(f in d for f in range(last - run + 1, frame))
            out.append(run if gap_free else 0)
        return np.array(out)


def _same(a, b):
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_array_equal(np.nan_to_num(a), np.nan_to_num(b))


@pytest.mark.parametrize("seed", range(6))
def test_random_streams_match_the_reference(seed):
    rng = np.random.default_rng(seed)
    cap, prune = (9, 9) if seed % 2 else (12, 5)
    h, ref = TrackHistory(cap, prune_after=prune), ReferenceHistory(cap, prune)
    live = list(range(1, 6))
    next_id = 6
    for frame in range(1, 160):
        if rng.random() < 0.02:
            h.reset()
            ref.tracks.clear()
        # births and deaths; some live tracks skip a frame (a gap)
        live = [t for t in live if rng.random() > 0.04]
        for _ in range(rng.poisson(0.3)):
            live.append(next_id)
            next_id += 1
        ids = np.array([t for t in live if rng.random() > 0.08], np.int64)
        rng.shuffle(ids)
        n = ids.size
        # values on a 1/8 grid: the camera-motion products below are then exact in any evaluation order
        c = rng.integers(0, 8000, (n, 2)) / 8.0
        s = rng.integers(80, 2000, (n, 2)) / 8.0
        v = rng.integers(-40, 41, (n, 2)) / 8.0
        obs = rng.random(n) < 0.75
        if rng.random() < 0.1:
            A, t = np.array([[1.0, 0.125], [-0.25, 1.0]]), np.array([2.0, -3.5])
            h.apply_camera_motion(np.c_[A, t])
            ref.warp(A, t)
        if rng.random() < 0.05 and len(live):
            gone = rng.choice(live, size=min(2, len(live)), replace=False)
            h.drop(gone)
            ref.drop(gone)
        h.record(ids, frame, c, s, v, obs)
        ref.record(ids, frame, c, s, v, obs)

        # queries: recorded ids, unknown ids, dropped ids, in a random order with repeats across calls
        q = np.concatenate([ids, rng.integers(1, next_id + 3, 4)]).astype(np.int64)
        rng.shuffle(q)
        nxt = frame + 1
        for f in (frame, frame - 1, frame - cap + 1, frame - cap):
            e = h.at(q, f)
            r, r_obs, r_valid = ref.at(q, f)
            np.testing.assert_array_equal(e.valid, r_valid)
            np.testing.assert_array_equal(e.observed, r_obs)
            _same(np.concatenate([e.centres, e.sizes, e.velocities], axis=1), r)
        for length in (1, 8, cap):
            w = h.window(q, nxt, length)
            r, r_obs, r_present = ref.window(q, nxt, length)
            np.testing.assert_array_equal(w.present, r_present)
            np.testing.assert_array_equal(w.observed, r_obs)
            np.testing.assert_array_equal(w.complete, r_present.all(axis=1))
            _same(np.concatenate([w.centres, w.sizes], axis=2), r[..., 0:4])
        np.testing.assert_array_equal(h.missed(q, nxt), ref.missed(q, nxt))
        np.testing.assert_array_equal(h.observed_run(q, nxt), ref.observed_run(q, nxt))
        assert sorted(h.ids.tolist()) == sorted(ref.tracks)


def test_churn_keeps_the_slot_count_bounded():
    """100k ids born over 20k frames, ~50 alive at a time: slots stay at the live count's order."""
    h = TrackHistory(16)
    rng = np.random.default_rng(0)
    live = np.arange(50)
    nid = 50
    for frame in range(1, 20_001):
        dead = rng.random(live.size) < 0.1
        live = np.concatenate([live[~dead], np.arange(nid, nid + dead.sum())])
        nid += int(dead.sum())
        z = np.zeros((live.size, 2))
        h.record(live, frame, z, z + 1, z, np.ones(live.size, bool))
    assert nid > 90_000
    # alive now + ids recorded within the last prune_after frames
    assert len(h) <= 50 + 16 * 10
    assert h._ids.size <= 512
