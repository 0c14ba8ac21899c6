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
    if isinstance(frame, (bool, np.bool_)) or not isinstance(frame, (int, np.integer)):
        raise ValueError(f"frame must be an int; got {frame!r}")
    return int(frame)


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
        self.reset()

    # ---- storage -------------------------------------------------------------------------------
    def reset(self, slots: int = 64) -> None:
        """Forget every track."""
        c = self.capacity
        self._ids = np.zeros(slots, np.int64)
        self._used = np.zeros(slots, bool)
        self._frames = np.full((slots, c), NEVER, np.int64)
        self._centres = np.zeros((slots, c, 2))
        self._sizes = np.zeros((slots, c, 2))
        self._vels = np.zeros((slots, c, 2))
        self._observed = np.zeros((slots, c), bool)
        self._last_frame = np.full(slots, NEVER, np.int64)
        self._last_observed = np.full(slots, NEVER, np.int64)
        self._run = np.zeros(slots, np.int64)
        self._segment_start = np.full(slots, NEVER, np.int64)
        self._lookup_cache = None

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
        self._centres = ext(self._centres, 0.0)
        self._sizes = ext(self._sizes, 0.0)
        self._vels = ext(self._vels, 0.0)
        self._observed = ext(self._observed, False)
        self._last_frame = ext(self._last_frame, NEVER)
        self._last_observed = ext(self._last_observed, NEVER)
        self._run = ext(self._run, 0)
        self._segment_start = ext(self._segment_start, NEVER)
        self._lookup_cache = None

    def _lookup(self, ids: np.ndarray) -> np.ndarray:
        """Slot of each id, -1 where the id is unknown (vectorised: one sort + one searchsorted)."""
        if self._lookup_cache is None:
            used = np.flatnonzero(self._used)
            keys = self._ids[used]
            order = np.argsort(keys, kind="stable")
            self._lookup_cache = (keys[order], used[order])
        keys, slots = self._lookup_cache
        out = np.full(ids.shape, -1, np.int64)
        if keys.size == 0 or ids.size == 0:
            return out
        pos = np.searchsorted(keys, ids)
        pos_c = np.minimum(pos, keys.size - 1)
        hit = keys[pos_c] == ids
        out[hit] = slots[pos_c[hit]]
        return out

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
        centres = np.asarray(centres, float).reshape(-1, 2) if n else np.zeros((0, 2))
        sizes = np.asarray(sizes, float).reshape(-1, 2) if n else np.zeros((0, 2))
        velocities = np.asarray(velocities, float).reshape(-1, 2) if n else np.zeros((0, 2))
        observed = np.asarray(observed, bool).reshape(-1) if n else np.zeros(0, bool)
        for name, arr in (("centres", centres), ("sizes", sizes), ("velocities", velocities)):
            if arr.shape != (n, 2):
                raise ValueError(f"{name} must be ({n}, 2) for {n} track ids; got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite; got non-finite values for ids {ids[~np.isfinite(arr).all(1)].tolist()}")
        if observed.shape != (n,):
            raise ValueError(f"observed must be ({n},) for {n} track ids; got {observed.shape}")
        if np.unique(ids).size != n:
            raise ValueError(f"track ids recorded twice in one frame: {ids.tolist()}")

        self._prune(frame)
        slots = self._lookup(ids)
        known = slots >= 0
        if np.any(self._last_frame[slots[known]] >= frame):
            bad = ids[known][self._last_frame[slots[known]] >= frame]
            raise ValueError(f"frame {frame} is not after the last recorded frame of track ids {bad.tolist()}")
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
            slots[new] = s
            self._lookup_cache = None
        if n == 0:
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
        self._centres[slots, pos] = centres
        self._sizes[slots, pos] = sizes
        self._vels[slots, pos] = velocities
        self._observed[slots, pos] = observed

    def _prune(self, frame: int) -> None:
        stale = self._used & (self._last_frame < frame - self.prune_after)
        if np.any(stale):
            self._used[stale] = False
            self._lookup_cache = None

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
        A, t = w[:, :2], w[:, 2]
        used = self._used
        self._centres[used] = self._centres[used] @ A.T + t
        self._vels[used] = self._vels[used] @ A.T

    def drop(self, ids) -> None:
        """Forget these track ids now (unknown ids are ignored)."""
        slots = self._lookup(_as_ids(ids))
        slots = slots[slots >= 0]
        if slots.size:
            self._used[slots] = False
            self._lookup_cache = None

    # ---- reading -------------------------------------------------------------------------------
    def at(self, ids, frame: int) -> Entries:
        """Entries of ``ids`` recorded at ``frame`` (``valid`` False where a track has none)."""
        frame = _as_frame(frame)
        ids = _as_ids(ids)
        slots = self._lookup(ids)
        pos = frame % self.capacity
        s = np.maximum(slots, 0)
        valid = (slots >= 0) & (self._frames[s, pos] == frame)
        z = ~valid
        centres = self._centres[s, pos].copy()
        sizes = self._sizes[s, pos].copy()
        vels = self._vels[s, pos].copy()
        obs = self._observed[s, pos] & valid
        centres[z] = np.nan
        sizes[z] = np.nan
        vels[z] = np.nan
        return Entries(centres, sizes, vels, obs, valid)

    def window(self, ids, frame: int, length: int = 8) -> Window:
        """The entries at frames ``frame - length .. frame - 1`` (oldest first) of each track.

        ``complete[i]`` is True when all ``length`` entries exist (no frame gap). Missing entries are NaN.
        """
        frame = _as_frame(frame)
        if not isinstance(length, (int, np.integer)) or not 1 <= length <= self.capacity:
            raise ValueError(f"length must be an int in [1, capacity={self.capacity}]; got {length!r}")
        ids = _as_ids(ids)
        slots = self._lookup(ids)
        s = np.maximum(slots, 0)[:, None]
        want = frame - length + np.arange(length)
        pos = want % self.capacity
        present = (slots[:, None] >= 0) & (self._frames[s, pos] == want[None, :])
        centres = self._centres[s, pos].copy()
        sizes = self._sizes[s, pos].copy()
        centres[~present] = np.nan
        sizes[~present] = np.nan
        return Window(centres, sizes, self._observed[s, pos] & present, present, present.all(axis=1))

    def missed(self, ids, frame: int) -> np.ndarray:
        """Frames since the last real detection, counting ``frame`` itself (a track seen at ``frame - 1``
        and unmatched now has 1). Tracks never observed or unknown get a huge value (``-NEVER``)."""
        frame = _as_frame(frame)
        slots = self._lookup(_as_ids(ids))
        last = np.where(slots >= 0, self._last_observed[np.maximum(slots, 0)], NEVER)
        return np.where(last == NEVER, -NEVER, frame - last)

    def observed_run(self, ids, frame: int) -> np.ndarray:
        """Length of the run of consecutive observed frames that precedes ``frame`` through gap-free
        entries only: the track's last observed run, counted if the entries from that run up to
        ``frame - 1`` have no gap; else 0. A track observed in each of the 8 frames before ``frame`` has >= 8;
        a track observed 8 frames in a row, then predicted or pseudo-updated for k frames, still has 8."""
        frame = _as_frame(frame)
        slots = self._lookup(_as_ids(ids))
        s = np.maximum(slots, 0)
        run = self._run[s]
        ok = (
            (slots >= 0)
            & (self._last_frame[s] == frame - 1)
            & (self._last_observed[s] != NEVER)
            & (self._last_observed[s] - run + 1 >= self._segment_start[s])
        )
        return np.where(ok, run, 0)
