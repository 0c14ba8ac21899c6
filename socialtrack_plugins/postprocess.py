"""Offline post-processing of tracker output: gap interpolation and Gaussian-smoothed interpolation (GSI).

:func:`interpolate` takes MOT-format result rows ``frame, id, x, y, w, h, score, ...`` (``x, y`` the top-left
corner, pixels) and, per track id, fills gaps of at most ``max_gap`` missing frames by linear interpolation of the
box; ``method="gsi"`` then smooths every track's ``x, y, w, h`` over frames with Gaussian-process regression
(StrongSORT's GSI, Du et al. 2023). Both need future frames, so they are *offline*: results produced with them must
be reported apart from online tracking results. The maths and the conventions are in ``docs/postprocess.md``.
"""
from __future__ import annotations

import numbers

import numpy as np

METHODS = ("linear", "gsi")

__all__ = ["METHODS", "TAU_RANGE", "interpolate", "gsi_length_scale", "gp_smooth"]

TAU_RANGE = (1.0, 1e4)
"""The ``tau`` GSI accepts (frames): below 1 the length-scale rule's lower clip ``1/tau`` exceeds its upper clip
``tau**2`` (and ``tau=1e-300`` underflows ``tau**3`` to 0: NaN boxes); 1e4 frames is far beyond any track, and
keeps ``tau**3`` and the length scale finite."""


def _check_tau(tau) -> None:
    if isinstance(tau, bool) or not isinstance(tau, numbers.Real) or not TAU_RANGE[0] <= tau <= TAU_RANGE[1]:
        raise ValueError(f"tau must be in [{TAU_RANGE[0]:g}, {TAU_RANGE[1]:g}] (frames; StrongSORT's 10); got {tau!r}")


def gsi_length_scale(n: int, tau: float = 10.0) -> float:
    """StrongSORT's GSI length scale (frames) for a track of ``n`` rows: ``clip(tau * log(tau**3 / n), 1/tau,
    tau**2)``; long tracks get a short length scale (little smoothing), short tracks a long one. ``tau`` in
    ``TAU_RANGE``."""
    _check_tau(tau)
    return float(np.clip(tau * np.log(tau**3 / n), 1.0 / tau, tau**2))


def gp_smooth(t: np.ndarray, y: np.ndarray, length_scale: float, noise: float = 1e-10) -> np.ndarray:
    """Posterior mean, at the inputs ``t`` (n,), of a zero-mean Gaussian process with the unit-variance RBF kernel
    ``k(a, b) = exp(-(a - b)**2 / (2 length_scale**2))`` and observation-noise variance ``noise``, given the values
    ``y`` (n, m) (each column independently): ``K (K + noise I)^-1 y``.

    One Cholesky factorisation and two solves; where ``K + noise I`` is not positive definite in floating point
    (``noise`` far below the rounding of ``K``'s eigenvalues, e.g. 1e-300), the same mean in the eigen form
    ``V diag(lam / (lam + noise)) V^T y`` with the rounding's negative eigenvalues taken as 0."""
    t = np.asarray(t, dtype=np.float64)
    d = (t[:, None] - t[None, :]) / length_scale
    k = np.exp(-0.5 * d * d)
    a = k.copy()
    a[np.diag_indices_from(a)] += noise
    try:
        chol = np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        lam, v = np.linalg.eigh(k)
        lam = np.maximum(lam, 0.0)
        return v @ ((lam / (lam + noise))[:, None] * (v.T @ y))
    z = np.linalg.solve(chol, y)
    return k @ np.linalg.solve(chol.T, z)


def _validate(rows, max_gap, method, tau, noise) -> np.ndarray:
    arr = np.asarray(rows, dtype=np.float64)
    # (no rows: any width, e.g. np.loadtxt(..., ndmin=2) of an empty file gives shape (0, 1))
    if arr.ndim != 2 or (len(arr) and arr.shape[1] < 7):
        raise ValueError(
            f"rows must be a 2-D array (N, >=7) of MOT result rows 'frame,id,x,y,w,h,score,...'; got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"rows must be finite; row {r}, column {c} is {arr[r, c]}")
    if isinstance(max_gap, bool) or not isinstance(max_gap, numbers.Integral) or max_gap < 1:
        raise ValueError(f"max_gap must be an int >= 1 (missing frames); got {max_gap!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    _check_tau(tau)
    if isinstance(noise, bool) or not isinstance(noise, numbers.Real) or not (np.isfinite(noise) and noise > 0):
        raise ValueError(f"noise must be a finite number > 0 (the observation-noise variance; at 0 the GP's system "
                         f"K + noise I is singular); got {noise!r}")
    if len(arr):
        frac = arr[:, :2] != np.round(arr[:, :2])
        if frac.any():
            r, c = np.argwhere(frac)[0]
            raise ValueError(f"frame and id must be integers; row {r} has {('frame', 'id')[c]} {arr[r, c]}")
        key = np.lexsort((arr[:, 0], arr[:, 1]))
        s = arr[key]
        dup = (s[1:, 0] == s[:-1, 0]) & (s[1:, 1] == s[:-1, 1])
        if dup.any():
            i = np.flatnonzero(dup)[0]
            raise ValueError(f"duplicate (frame, id) = ({s[i, 0]:g}, {s[i, 1]:g}): each track has one box per frame")
        if (arr[:, 4] <= 0).any() or (arr[:, 5] <= 0).any():
            r = np.flatnonzero((arr[:, 4] <= 0) | (arr[:, 5] <= 0))[0]
            raise ValueError(f"box width and height must be > 0; row {r} has w={arr[r, 4]}, h={arr[r, 5]}")
    return arr


def _linear_fill(s: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``s`` sorted by (id, frame) -> the rows that fill every gap of 1..max_gap missing frames, and for each
    filled row the index (into ``s``) of the row before its gap."""
    same = s[1:, 1] == s[:-1, 1]
    missing = (s[1:, 0] - s[:-1, 0] - 1).astype(np.int64)
    gap = same & (missing >= 1) & (missing <= max_gap)
    before = np.flatnonzero(gap)
    counts = missing[before]
    if not len(before):
        return np.zeros((0, s.shape[1])), np.zeros(0, dtype=np.int64)
    prev_idx = np.repeat(before, counts)
    # k = 1..counts[j] within each gap j
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + 1
    prev, nxt = s[prev_idx], s[prev_idx + 1]
    frac = (k / (nxt[:, 0] - prev[:, 0]))[:, None]
    filled = prev.copy()  # id and columns beyond the score: taken from the row before the gap
    filled[:, 0] = prev[:, 0] + k
    filled[:, 2:7] = prev[:, 2:7] + frac * (nxt[:, 2:7] - prev[:, 2:7])
    return filled, prev_idx


def interpolate(rows, max_gap: int = 20, method: str = "linear", *, tau: float = 10.0, noise: float = 1e-10,
                return_filled: bool = False):
    """Fill per-track gaps in MOT result rows; optionally smooth the tracks (GSI). Offline: needs future frames.

    rows:
        (N, >=7) array-like, ``frame, id, x, y, w, h, score, ...``; integer frames and ids, finite values, at most one
        row per (frame, id), boxes with w, h > 0.
    max_gap:
        the largest number of *missing* frames that is filled: a track seen at frames f and f + g + 1 (and not in
        between) gets the g rows f+1..f+g if ``1 <= g <= max_gap``; longer gaps are left empty. (boxmot's and
        StrongSORT's ``interval`` counts differently: their ``interval=k`` fills gaps of at most ``k - 2`` frames.)
    method:
        ``"linear"``: filled rows only, existing rows unchanged. ``"gsi"``: linear fill, then every track's
        ``x, y, w, h`` (existing and filled rows) is replaced by the posterior mean of a Gaussian process over its
        frames (:func:`gp_smooth`) with the length scale :func:`gsi_length_scale` of the track's row count.
    tau:
        GSI's ``tau`` (frames; StrongSORT's default 10), in ``TAU_RANGE`` = [1, 1e4]. Only used by ``"gsi"``.
    noise:
        GSI's observation-noise variance added to the unit-variance kernel (StrongSORT's, i.e. scikit-learn's
        default 1e-10); > 0. Only used by ``"gsi"``.
    return_filled:
        also return a boolean mask (N_out,) marking the rows that were filled.

    Filled rows: ``x, y, w, h`` are the linear interpolation between the rows before and after the gap; the score
    (column 6) is the linear interpolation of those two rows' scores (as StrongSORT / boxmot do: it stays within
    the neighbours' range, so a downstream score threshold treats a filled row like its track; use
    ``return_filled`` to tell filled rows apart); the id and columns beyond the score are copied from the row
    before the gap (they hold class ids or the unused ``-1`` world coordinates, which must not be averaged).

    Returns the rows (same number of columns, float64) sorted by frame, then id.
    """
    arr = _validate(rows, max_gap, method, tau, noise)
    if not len(arr):
        out = arr.copy()
        return (out, np.zeros(0, dtype=bool)) if return_filled else out
    s = arr[np.lexsort((arr[:, 0], arr[:, 1]))]
    filled, _ = _linear_fill(s, max_gap)
    allrows = np.concatenate([s, filled])
    is_filled = np.r_[np.zeros(len(s), dtype=bool), np.ones(len(filled), dtype=bool)]
    order = np.lexsort((allrows[:, 0], allrows[:, 1]))  # by id, then frame
    allrows, is_filled = allrows[order], is_filled[order]
    if method == "gsi":
        ids, starts, counts = np.unique(allrows[:, 1], return_index=True, return_counts=True)
        for start, n in zip(starts, counts):  # one vectorised GP solve per track
            seg = slice(start, start + n)
            allrows[seg, 2:6] = gp_smooth(allrows[seg, 0], allrows[seg, 2:6], gsi_length_scale(int(n), tau), noise)
    order = np.lexsort((allrows[:, 1], allrows[:, 0]))  # by frame, then id
    out = allrows[order]
    return (out, is_filled[order]) if return_filled else out
