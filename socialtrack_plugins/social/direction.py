"""Direction consistency (SocialTrack+): a first-association cost term that prefers the detection lying in the
direction a track has been moving. The idea is OC-SORT's observation-centric momentum (Cao et al., CVPR 2023);
this is an independent implementation.

``DirectionMemory`` keeps, per track id, what the term needs from the frames where the track was updated with a
real detection (observed frames; the centre recorded is the track's filtered centre after that update, pixels):

* the direction ``u_i``: a unit vector from the observed centre at most ``delta_t`` frames before the track's
  last observed frame (the earliest such; else the track's previous observed centre, however old) to the last
  observed centre, set at each observed frame and kept through missed frames;
* the anchor ``a_i`` at frame t: the observed centre at frame ``t - delta_t`` (else the first observed one after
  it, up to ``t - 1``; else the last observed centre).

For each detection j with centre ``z_j`` and score ``s_j`` the direction to it is ``v_ij = z_j - a_i``, and

    theta_ij = arccos(u_i . v_ij / (|u_i| |v_ij|))          (radians, in [0, pi])
    b_ij     = weight * s_j * (pi / 2 - theta_ij) / pi      (in [-weight / 2, weight / 2] * s_j)

``b`` is a bonus: the caller subtracts it from the host's first-association cost (1 - IoU, score-fused or not)
where that cost is within the host's threshold, so that a detection straight ahead gains up to ``weight / 2``
and one straight behind loses as much; the host's IoU gate is kept (a pair outside it stays outside, one inside
stays inside). Tracks without a direction (one observed frame so far, no movement, or slower than ``min_speed``
box heights per frame) get no bonus, nor do detections on the anchor itself.
"""
from __future__ import annotations

import math

import numpy as np

from socialtrack_plugins.social.history import NEVER

__all__ = ["DirectionMemory", "direction_bonus", "apply_bonus"]


def direction_bonus(u: np.ndarray, anchors: np.ndarray, valid: np.ndarray, det_centres: np.ndarray,
                    det_scores: np.ndarray, weight: float) -> np.ndarray:
    """(N, M) bonus ``b_ij`` of the module docstring for N tracks (from ``track_directions``) and M detections
    (``det_centres`` (M, 2) pixels, ``det_scores`` (M,) in [0, 1]); 0 for tracks without a direction."""
    det_centres = np.asarray(det_centres, dtype=np.float64).reshape(-1, 2)
    det_scores = np.asarray(det_scores, dtype=np.float64).reshape(-1)
    if det_scores.shape[0] != det_centres.shape[0]:
        raise ValueError(f"det_scores ({det_scores.shape[0]}) and det_centres ({det_centres.shape[0]}) differ")
    n, m = len(u), len(det_centres)
    out = np.zeros((n, m))
    if not n or not m or weight == 0 or not valid.any():
        return out
    v = det_centres[None, :, :] - anchors[valid, None, :]  # (V, M, 2)
    vn = np.hypot(v[..., 0], v[..., 1])
    cos = (v[..., 0] * u[valid, None, 0] + v[..., 1] * u[valid, None, 1]) / np.where(vn > 0, vn, 1.0)
    theta = np.arccos(np.clip(cos, -1.0, 1.0))
    b = (math.pi / 2 - theta) / math.pi * weight * det_scores[None, :]
    b[vn == 0] = 0.0
    out[valid] = b
    return out


def apply_bonus(cost: np.ndarray, bonus: np.ndarray, thresh: float) -> np.ndarray:
    """The host's cost with the bonus subtracted inside its gate: entries above ``thresh`` are unchanged (still
    refused), the others become ``min(cost - bonus, thresh)`` (still accepted). A new array."""
    cost = np.asarray(cost, dtype=np.float64)
    if cost.shape != bonus.shape:
        raise ValueError(f"cost {cost.shape} and bonus {bonus.shape} must have one shape")
    inside = cost <= thresh
    return np.where(inside, np.minimum(cost - bonus, thresh), cost)


class DirectionMemory:
    """Per-track directions and recent observed centres (module docstring), vectorised over tracks.

    ``record`` once per frame with every live track (after the host's update); ``query`` before the first
    association of the next frame; ``apply_camera_motion`` with the host's warp on camera-motion hosts; ``reset``
    per sequence. Ids not live are dropped once the table holds more than twice the live tracks plus 64."""

    def __init__(self, delta_t: int = 3, min_speed: float = 0.0) -> None:
        if not isinstance(delta_t, (int, np.integer)) or delta_t < 1:
            raise ValueError(f"delta_t must be an int >= 1; got {delta_t!r}")
        if not min_speed >= 0:
            raise ValueError(f"min_speed must be >= 0; got {min_speed!r}")
        self.delta_t = int(delta_t)
        self.min_speed = float(min_speed)
        self._ring = self.delta_t + 1  # observed centres of frames t - delta_t .. t (one slot per frame)
        self.reset()

    def reset(self, slots: int = 64) -> None:
        """Forget every track."""
        self._slot: dict[int, int] = {}
        self._free: list[int] = []
        self._last = np.zeros((slots, 2))
        self._last_frame = np.full(slots, NEVER, np.int64)
        self._u = np.zeros((slots, 2))
        self._u_ok = np.zeros(slots, bool)
        self._ring_c = np.zeros((slots, self._ring, 2))
        self._ring_f = np.full((slots, self._ring), NEVER, np.int64)

    def __len__(self) -> int:
        return len(self._slot)

    def _grow(self, need: int) -> None:
        n = len(self._last)
        if need <= n:
            return
        extra = max(need, 2 * n) - n

        def ext(a, fill):
            return np.concatenate([a, np.full((extra,) + a.shape[1:], fill, a.dtype)])

        self._last, self._last_frame = ext(self._last, 0.0), ext(self._last_frame, NEVER)
        self._u, self._u_ok = ext(self._u, 0.0), ext(self._u_ok, False)
        self._ring_c, self._ring_f = ext(self._ring_c, 0.0), ext(self._ring_f, NEVER)

    def _slots(self, ids, create: bool) -> np.ndarray:
        table = self._slot
        if not create:
            return np.fromiter((table.get(i, -1) for i in ids), np.int64, len(ids))
        out = np.empty(len(ids), np.int64)
        for k, i in enumerate(ids):
            s = table.get(i)
            if s is None:
                s = self._free.pop() if self._free else len(table)
                if s >= len(self._last):
                    self._grow(s + 1)
                table[i] = s
                self._last_frame[s] = NEVER
                self._u_ok[s] = False
                self._ring_f[s] = NEVER
            out[k] = s
        return out

    def record(self, ids, frame: int, centres, heights, observed) -> None:
        """This frame's live tracks: ``ids`` (N,) ints, ``centres`` (N, 2) pixels, ``heights`` (N,) pixels and
        ``observed`` (N,) bool (updated with a real detection this frame)."""
        ids = [int(i) for i in ids]
        centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
        heights = np.asarray(heights, dtype=np.float64).reshape(-1)
        observed = np.asarray(observed, dtype=bool).reshape(-1)
        if not len(ids) == len(centres) == len(heights) == len(observed):
            raise ValueError(f"record: ids ({len(ids)}), centres {centres.shape}, heights {heights.shape} and "
                             f"observed {observed.shape} must have one row per track")
        frame = int(frame)
        if observed.any():
            rows = np.flatnonzero(observed)
            c = centres[rows]
            if not np.isfinite(c).all():
                raise ValueError("record: observed centres must be finite")
            s = self._slots([ids[r] for r in rows.tolist()], create=True)
            rf = self._ring_f[s]  # (K, R)
            near = (rf >= frame - self.delta_t) & (rf < frame)
            k0 = np.where(near, rf, np.iinfo(np.int64).max).argmin(axis=1)
            has_near = near.any(axis=1)
            c0 = np.where(has_near[:, None], self._ring_c[s, k0], self._last[s])
            start = np.where(has_near, rf[np.arange(len(s)), k0], self._last_frame[s])
            known = has_near | (self._last_frame[s] != NEVER)
            d = c - c0
            norm = np.hypot(d[:, 0], d[:, 1])
            ok = known & (norm > 0)
            if self.min_speed > 0:
                ok &= norm / np.maximum(frame - start, 1) >= self.min_speed * heights[rows]
            # a track keeps its previous direction when this observation gives none
            self._u[s[ok]] = d[ok] / norm[ok, None]
            self._u_ok[s[ok]] = True
            self._last[s], self._last_frame[s] = c, frame
            pos = frame % self._ring
            self._ring_c[s, pos], self._ring_f[s, pos] = c, frame
        if len(self._slot) > 2 * len(ids) + 64:
            live = set(ids)
            for k in [k for k in self._slot if k not in live]:
                self._free.append(self._slot.pop(k))

    def query(self, ids, frame: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u (N, 2), anchors (N, 2), valid (N,))`` of ``ids`` at ``frame`` (before its update); rows with
        ``valid`` False (unknown id, no direction) are 0."""
        ids = [int(i) for i in ids]
        s = self._slots(ids, create=False)
        n = len(ids)
        u, anchors = np.zeros((n, 2)), np.zeros((n, 2))
        valid = s >= 0
        if not valid.any():
            return u, anchors, valid
        sv = s[valid]
        ok = self._u_ok[sv]
        rf = self._ring_f[sv]
        recent = (rf >= int(frame) - self.delta_t) & (rf < int(frame))
        k = np.where(recent, rf, np.iinfo(np.int64).max).argmin(axis=1)
        a = np.where(recent.any(axis=1)[:, None], self._ring_c[sv, k], self._last[sv])
        idx = np.flatnonzero(valid)
        valid[idx[~ok]] = False
        u[idx[ok]] = self._u[sv[ok]]
        anchors[idx[ok]] = a[ok]
        return u, anchors, valid

    def apply_camera_motion(self, warp) -> None:
        """Map the stored centres into this frame's coordinates with a (2, 3) affine ``warp`` (pixels) and turn
        the directions with its linear part (renormalised)."""
        w = np.asarray(warp, dtype=np.float64)
        if w.shape != (2, 3) or not np.isfinite(w).all():
            raise ValueError(f"warp must be a finite (2, 3) affine; got shape {w.shape}")
        if not self._slot:
            return
        a, t = w[:, :2], w[:, 2]
        used = np.fromiter(self._slot.values(), np.int64, len(self._slot))
        self._last[used] = self._last[used] @ a.T + t
        self._ring_c[used] = self._ring_c[used] @ a.T + t
        u = self._u[used] @ a.T
        norm = np.hypot(u[:, 0], u[:, 1])
        good = norm > 0
        u[good] /= norm[good, None]
        self._u[used] = u
        self._u_ok[used] &= good
