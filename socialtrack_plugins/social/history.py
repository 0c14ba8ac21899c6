"""Per-track ring buffer of box centres, sizes and velocities (hosts keep no usable history).

GMCS (paper §3.D, Eq. 9) needs each track's state in the *previous* frame (position and velocity of the
low-quality track, velocity of each high-quality neighbour); STMP (§3.E) needs the last 8 centres of a
track and is "not enabled" unless the track has 8 continuous frames. ``TrackHistory`` keeps both.

Storage is frame-indexed: the entry of frame ``f`` lives in ring position ``f % capacity`` and carries its
frame number, so a lookup for frame ``f`` is valid only where the stored frame equals ``f``. A frame that was
never recorded (a host that skipped an update, a track created later) therefore shows up as a missing entry
and breaks continuity; nothing needs to be shifted or cleared.

Each entry holds, in pixels: the box centre ``(x, y)``, the box size ``(w, h)``, the Kalman velocity of the
centre ``(vx, vy)`` in pixels / frame, and ``observed``: True when the track was updated with a real detection
in that frame, False when it was only predicted or pseudo-updated (GMCS / STMP).

Per slot it also keeps, as of the last recorded frame:

* ``last_frame``: the last frame recorded;
* ``last_observed``: the last frame with a real detection (``NEVER`` if none);
* ``run``: the number of consecutive observed frames (no gap) ending at ``last_observed``;
* ``segment_start``: the first frame of the current gap-free segment of entries.

so "frames since the last detection" and "had 8 consecutive observed frames, followed only by gap-free
predicted or pseudo-updated frames" are O(1) per track, whatever the ring capacity.

Bounded memory: a track id not recorded for more than ``prune_after`` frames is dropped on the next
``record`` (hosts record every live track, Tracked and Lost, every frame, so such an id has died). Its slot is
reused. All operations are vectorised over tracks (ids are located by one ``searchsorted``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

import socialtrack_plugins.kernels as _kernels

NEVER = np.iinfo(np.int64).min // 4
"""Sentinel frame number for 'no such entry' (far below any real frame, overflow-safe for small offsets)."""


class Entries(NamedTuple):
    """History entries of several tracks at one frame (``valid[i]`` False: no entry for track i there)."""

    centres: np.ndarray  # (N, 2) pixels
    sizes: np.ndarray  # (N, 2) [w, h] pixels
    velocities: np.ndarray  # (N, 2) pixels / frame
    observed: np.ndarray  # (N,) bool
    valid: np.ndarray  # (N,) bool


class Window(NamedTuple):
    """The ``length`` entries at frames ``frame - length .. frame - 1`` of several tracks."""

    centres: np.ndarray  # (N, length, 2) pixels, oldest first
    sizes: np.ndarray  # (N, length, 2)
    observed: np.ndarray  # (N, length) bool
    present: np.ndarray  # (N, length) bool: an entry exists for that frame
    complete: np.ndarray  # (N,) bool: all ``length`` entries present (gap-free window)


def _as_ids(ids) -> np.ndarray:
    if type(ids) is np.ndarray and ids.dtype == np.int64 and ids.ndim == 1:
        return ids  # the handler's own id arrays: nothing to convert
    arr = np.asarray(ids)
    if arr.ndim != 1:
        raise ValueError(f"track ids must be a 1-d sequence; got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        as_int = arr.astype(np.int64)
        if not np.array_equal(as_int, arr):
            raise ValueError(f"track ids must be integers; got {arr.dtype} values {arr[:5].tolist()}")
        arr = as_int
    return arr.astype(np.int64, copy=False)


def _as_frame(frame) -> int:
    if type(frame) is int:
        return frame
    if isinstance(frame, (bool, np.bool_)) or not isinstance(frame, (int, np.integer)):
        raise ValueError(f"frame must be an int; got {frame!r}")
    return int(frame)


_FREE = -NEVER
"""``_last_frame`` of a free slot (far above any real frame, so a free slot is never stale)."""
_MEMO_SIZE = 8
"""Id arrays whose slots are remembered between two changes of the id set (a frame's queries share them)."""


class TrackHistory:
    """Ring buffer of the last ``capacity`` frames of every live track (see the module docstring).

    Parameters
    ----------
    capacity:
        Frames kept per track; at least 9 (8 STMP inputs plus the previous-frame state GMCS needs).
    prune_after:
        Drop a track id that was not recorded for more than this many frames (default ``capacity``: all its
        entries are then stale anyway).
    """

    def __init__(self, capacity: int = 16, prune_after: int | None = None) -> None:
        if not isinstance(capacity, (int, np.integer)) or capacity < 9:
            raise ValueError(f"capacity must be an int >= 9 (8 STMP frames + 1); got {capacity!r}")
        if prune_after is None:
            prune_after = int(capacity)
        if not isinstance(prune_after, (int, np.integer)) or prune_after < 1:
            raise ValueError(f"prune_after must be an int >= 1 frame; got {prune_after!r}")
        self.capacity = int(capacity)
        self.prune_after = int(prune_after)
        self._aranges: dict[int, np.ndarray] = {}
        self.reset()

    # ---- storage -------------------------------------------------------------------------------
    # One slot per held track id. ``_data[slot, frame % capacity]`` = [cx, cy, w, h, vx, vy] (one array, so a
    # frame is written and read with one scatter / gather), ``_frames`` the frame each entry belongs to.
    def reset(self, slots: int = 64) -> None:
        """Forget every track."""
        c = self.capacity
        self._ids = np.zeros(slots, np.int64)
        self._used = np.zeros(slots, bool)
        self._frames = np.full((slots, c), NEVER, np.int64)
        self._data = np.zeros((slots, c, 6))
        self._observed = np.zeros((slots, c), bool)
        self._last_frame = np.full(slots, _FREE, np.int64)
        self._last_observed = np.full(slots, NEVER, np.int64)
        self._run = np.zeros(slots, np.int64)
        self._segment_start = np.full(slots, NEVER, np.int64)
        self._invalidate()

    def _invalidate(self) -> None:
        """The set of held ids changed: rebuild the sorted id index on the next lookup."""
        self._lookup_cache = None
        self._memo: dict[bytes, np.ndarray] = {}

    def _grow(self, need: int) -> None:
        old = self._ids.size
        new = max(2 * old, old + need)
        pad = new - old

        def ext(a, fill):
            shape = (pad,) + a.shape[1:]
            return np.concatenate([a, np.full(shape, fill, a.dtype)])

        self._ids = ext(self._ids, 0)
        self._used = ext(self._used, False)
        self._frames = ext(self._frames, NEVER)
        self._data = ext(self._data, 0.0)
        self._observed = ext(self._observed, False)
        self._last_frame = ext(self._last_frame, _FREE)
        self._last_observed = ext(self._last_observed, NEVER)
        self._run = ext(self._run, 0)
        self._segment_start = ext(self._segment_start, NEVER)
        self._invalidate()

    def _lookup(self, ids: np.ndarray) -> np.ndarray:
        """Slot of each id, -1 where the id is unknown (vectorised: one sort per id-set change + one
        searchsorted per distinct query). The result is shared between queries: do not modify it."""
        key = ids.tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        keys, slots = self._index()
        if keys.size == 0 or ids.size == 0:
            out = np.full(ids.shape, -1, np.int64)
        else:
            pos = np.searchsorted(keys, ids)
            np.minimum(pos, keys.size - 1, out=pos)
            out = np.where(keys[pos] == ids, slots[pos], -1)
        if len(self._memo) >= _MEMO_SIZE:
            self._memo.clear()
        self._memo[key] = out
        return out

    def _index(self) -> tuple[np.ndarray, np.ndarray]:
        """(held ids sorted, their slots): the index ``_lookup`` searches (rebuilt after the held ids change)."""
        if self._lookup_cache is None:
            used = np.flatnonzero(self._used)
            keys = self._ids[used]
            order = np.argsort(keys, kind="stable")
            self._lookup_cache = (keys[order], used[order])
        return self._lookup_cache

    def _ring(self) -> tuple:
        """The arrays the compiled readers take, in ``kernels.handler_select``'s order: (frames, data, observed, run,
        last_frame, last_observed, segment_start, capacity, NEVER)."""
        return (self._frames, self._data, self._observed, self._run, self._last_frame, self._last_observed,
                self._segment_start, self.capacity, NEVER)

    def __len__(self) -> int:
        return int(self._used.sum())

    def __contains__(self, track_id) -> bool:
        return bool(self._lookup(np.asarray([track_id], np.int64))[0] >= 0)

    @property
    def ids(self) -> np.ndarray:
        """Ids of the tracks currently held (sorted)."""
        return np.sort(self._ids[self._used])

    # ---- writing -------------------------------------------------------------------------------
    def record(self, ids, frame: int, centres, sizes, velocities, observed) -> None:
        """Append one entry per track for ``frame`` (call once per frame, frames increasing per track).

        ``centres``, ``sizes`` ([w, h]) and ``velocities`` are (N, 2) pixel arrays, ``observed`` (N,) bools.
        Recording a frame at or before a track's last recorded frame raises ``ValueError``. Ids not recorded
        for more than ``prune_after`` frames are dropped first.
        """
        frame = _as_frame(frame)
        ids = _as_ids(ids)
        n = ids.size
        parts = []
        for name, arr in (("centres", centres), ("sizes", sizes), ("velocities", velocities)):
            arr = np.asarray(arr, float).reshape(-1, 2) if n else np.zeros((0, 2))
            if arr.shape != (n, 2):
                raise ValueError(f"{name} must be ({n}, 2) for {n} track ids; got {arr.shape}")
            parts.append(arr)
        values = np.concatenate(parts, axis=1)  # (N, 6): the entry layout of _data
        if not np.isfinite(values).all():
            for name, arr in zip(("centres", "sizes", "velocities"), parts):
                bad = ~np.isfinite(arr).all(1)
                if bad.any():
                    raise ValueError(f"{name} must be finite; got non-finite values for ids {ids[bad].tolist()}")
        observed = np.asarray(observed, bool).reshape(-1) if n else np.zeros(0, bool)
        if observed.shape != (n,):
            raise ValueError(f"observed must be ({n},) for {n} track ids; got {observed.shape}")
        if n > 1:
            srt = np.sort(ids)
            if (srt[1:] == srt[:-1]).any():
                raise ValueError(f"track ids recorded twice in one frame: {ids.tolist()}")
        self._record_rows(ids, frame, values, observed)

    def _record_rows(self, ids: np.ndarray, frame: int, values: np.ndarray, observed: np.ndarray) -> None:
        """:meth:`record` of already checked input: unique int64 ``ids`` (N,), an int ``frame``, finite float
        ``values`` (N, 6) ``[cx, cy, w, h, vx, vy]`` (the entry layout) and bool ``observed`` (N,)."""
        n = ids.size
        self._prune(frame)
        slots = self._lookup(ids)
        known = slots >= 0
        late = self._last_frame[slots] >= frame  # a free slot's _last_frame is _FREE: masked by `known`
        late &= known
        if late.any():
            raise ValueError(f"frame {frame} is not after the last recorded frame of track ids {ids[late].tolist()}")
        new = np.flatnonzero(~known)
        if new.size:
            free = np.flatnonzero(~self._used)
            if free.size < new.size:
                self._grow(new.size - free.size)
                free = np.flatnonzero(~self._used)
            s = free[: new.size]
            self._used[s] = True
            self._ids[s] = ids[new]
            self._frames[s] = NEVER
            self._last_frame[s] = NEVER
            self._last_observed[s] = NEVER
            self._run[s] = 0
            self._segment_start[s] = NEVER
            slots = slots.copy()
            slots[new] = s
            self._invalidate()
        if n == 0:
            return
        if _kernels.ENABLED:  # the same writes, compiled
            _kernels.history_write(slots, frame, values, observed, self._frames, self._data, self._observed,
                                   self._last_frame, self._last_observed, self._run, self._segment_start,
                                   self.capacity)
            return

        contiguous = self._last_frame[slots] == frame - 1
        self._segment_start[slots] = np.where(contiguous, self._segment_start[slots], frame)
        obs_slots = slots[observed]
        continues_run = contiguous[observed] & (self._last_observed[obs_slots] == frame - 1)
        self._run[obs_slots] = np.where(continues_run, self._run[obs_slots] + 1, 1)
        self._last_observed[obs_slots] = frame
        self._last_frame[slots] = frame

        pos = frame % self.capacity
        self._frames[slots, pos] = frame
        self._data[slots, pos] = values
        self._observed[slots, pos] = observed

    def _record_held(self, ids: np.ndarray, frame: int, means: np.ndarray, xyah: bool, observed: np.ndarray) -> bool:
        """``_record_rows`` of (N, 9) track ``means`` (the entry from ``mean[0:6]``, w = a * h for ``xyah``) by the
        compiled ``kernels.history_record_held`` when every id is held: True when written, False (nothing written)
        where the caller must take ``_record_rows`` (or the kernels are off)."""
        if not _kernels.ENABLED or ids.size == 0:
            return False
        self._prune(frame)
        return _kernels.history_record_held(ids, frame, means, xyah, observed, *self._index(), self._frames,
                                            self._data, self._observed, self._last_frame, self._last_observed,
                                            self._run, self._segment_start, self.capacity)

    def _prune(self, frame: int) -> None:
        stale = self._last_frame < frame - self.prune_after  # free slots hold _FREE, never stale
        if stale.any():
            self._free(stale)

    def _free(self, slots) -> None:
        self._used[slots] = False
        self._last_frame[slots] = _FREE
        self._invalidate()

    def apply_camera_motion(self, warp) -> None:
        """Map every stored entry into the current frame's image coordinates (global camera motion).

        ``warp`` is the (2, 3) affine ``[A | t]`` a BoT-SORT-style host applies to its track states this frame
        (previous frame -> current frame): centres ``c -> A c + t``, velocities ``v -> A v`` (as the host maps
        velocities). Sizes are left as recorded (they only describe past boxes). Without this, a history recorded
        under a moving camera is in stale coordinates, and GMCS's previous-frame positions and STMP's input
        windows would pull tracks back against the camera-motion compensation.
        """
        w = np.asarray(warp, dtype=float)
        if w.shape != (2, 3) or not np.all(np.isfinite(w)):
            raise ValueError(f"warp must be a finite (2, 3) affine matrix [A | t]; got shape {w.shape}")
        A, t = np.ascontiguousarray(w[:, :2]), np.ascontiguousarray(w[:, 2])
        used = self._used
        if _kernels.ENABLED:  # the same products, compiled, in place
            _kernels.history_warp(self._data, used, A, t)
            return
        held = self._data[used]  # (K, capacity, 6)
        # the 2-term products written out (not a BLAS product, whose rounding depends on the shape and the
        # machine's BLAS kernel): kernels.history_warp computes the same values to the bit
        x, y = held[..., 0].copy(), held[..., 1].copy()
        held[..., 0] = (x * A[0, 0] + y * A[0, 1]) + t[0]
        held[..., 1] = (x * A[1, 0] + y * A[1, 1]) + t[1]
        x, y = held[..., 4].copy(), held[..., 5].copy()
        held[..., 4] = x * A[0, 0] + y * A[0, 1]
        held[..., 5] = x * A[1, 0] + y * A[1, 1]
        self._data[used] = held

    def drop(self, ids) -> None:
        """Forget these track ids now (unknown ids are ignored)."""
        slots = self._lookup(_as_ids(ids))
        slots = slots[slots >= 0]
        if slots.size:
            self._free(slots)

    # ---- reading -------------------------------------------------------------------------------
    def at(self, ids, frame: int) -> Entries:
        """Entries of ``ids`` recorded at ``frame`` (``valid`` False where a track has none)."""
        frame = _as_frame(frame)
        ids = _as_ids(ids)
        slots = self._lookup(ids)
        if _kernels.ENABLED:  # the same gather, compiled
            e, obs, valid = _kernels.history_at(self._frames, self._data, self._observed, slots, frame, self.capacity)
            return Entries(e[:, 0:2], e[:, 2:4], e[:, 4:6], obs, valid)
        pos = frame % self.capacity
        s = np.maximum(slots, 0)
        valid = self._frames[s, pos] == frame
        valid &= slots >= 0
        e = self._data[s, pos]  # (N, 6) copy
        e[~valid] = np.nan
        return Entries(e[:, 0:2], e[:, 2:4], e[:, 4:6], self._observed[s, pos] & valid, valid)

    def window(self, ids, frame: int, length: int = 8) -> Window:
        """The entries at frames ``frame - length .. frame - 1`` (oldest first) of each track.

        ``complete[i]`` is True when all ``length`` entries exist (no frame gap). Missing entries are NaN.
        """
        frame = _as_frame(frame)
        if not isinstance(length, (int, np.integer)) or not 1 <= length <= self.capacity:
            raise ValueError(f"length must be an int in [1, capacity={self.capacity}]; got {length!r}")
        ids = _as_ids(ids)
        slots = self._lookup(ids)
        if _kernels.ENABLED:  # the same gather, compiled
            e, obs, present, complete = _kernels.history_window(self._frames, self._data, self._observed, slots,
                                                                frame, int(length), self.capacity)
            return Window(e[..., 0:2], e[..., 2:4], obs, present, complete)
        s = np.maximum(slots, 0)[:, None]
        steps = self._aranges.get(length)
        if steps is None:
            steps = self._aranges[length] = np.arange(length)
        want = steps + (frame - length)
        pos = want % self.capacity
        present = self._frames[s, pos] == want
        present &= slots[:, None] >= 0
        e = self._data[s, pos]  # (N, length, 6) copy
        e[~present] = np.nan
        return Window(e[..., 0:2], e[..., 2:4], self._observed[s, pos] & present, present, present.all(axis=1))

    def missed(self, ids, frame: int) -> np.ndarray:
        """Frames since the last real detection, counting ``frame`` itself (a track seen at ``frame - 1``
        and unmatched now has 1). Tracks never observed or unknown get a huge value (``-NEVER``)."""
        frame = _as_frame(frame)
        slots = self._lookup(_as_ids(ids))
        if _kernels.ENABLED:  # the same values, compiled
            return _kernels.history_missed(slots, frame, self._last_observed, NEVER)
        last = np.where(slots >= 0, self._last_observed[np.maximum(slots, 0)], NEVER)
        return np.where(last == NEVER, -NEVER, frame - last)

    def observed_run(self, ids, frame: int) -> np.ndarray:
        """Length of the run of consecutive observed frames that precedes ``frame`` through gap-free
        entries only: the track's last observed run, counted if the entries from that run up to
        ``frame - 1`` have no gap; else 0. A track observed in each of the 8 frames before ``frame`` has >= 8;
        a track observed 8 frames in a row, then predicted or pseudo-updated for k frames, still has 8."""
        frame = _as_frame(frame)
        slots = self._lookup(_as_ids(ids))
        if _kernels.ENABLED:  # the same test, compiled
            return _kernels.history_observed_run(slots, frame, self._run, self._last_frame, self._last_observed,
                                                 self._segment_start, NEVER)
        s = np.maximum(slots, 0)
        run = self._run[s]
        ok = (
            (slots >= 0)
            & (self._last_frame[s] == frame - 1)
            & (self._last_observed[s] != NEVER)
            & (self._last_observed[s] - run + 1 >= self._segment_start[s])
        )
        return np.where(ok, run, 0)
