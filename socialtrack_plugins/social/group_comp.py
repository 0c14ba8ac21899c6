"""Robust group compensation (SocialTrack+): the shared prediction error of the matched tracks, applied to the
low-quality ones. A pure function of arrays; no host, no state.

At the seam after the host's first association each matched track j has an *innovation*

    e_j = z_j - p_j                                   (pixels)

with z_j its detection's centre and p_j its predicted centre (after the host's predict and, on a host with
camera-motion compensation, after that warp; before the first association's update). For each low-quality track
i (unmatched there, Tracked or Lost) with neighbour weights w_ij >= 0 over the M matched tracks:

    m_i = wmed_j(e_j ; w_ij)                          per axis, the lower weighted median (pixels)
    s_i = 1.4826 * || wmed_j(|e_j - m_i| ; w_ij) ||   robust spread: per-axis weighted MAD, Gaussian-scaled
    n_i = #{j : w_ij > 0}                             voters

and the shift ``m_i`` is applied only when every gate holds (a gate with parameter 0 is off):

    n_i >= min_neighbours
    s_i <= coherence * ||m_i||                        the voters agree on a common motion
    s_i <= max_spread * h_i                           h_i: the low track's height (pixels)
    ||m_i|| >= significance * 1.2533 * s_i / sqrt(n_i)   the median differs from 0 by that many standard errors

(1.2533 = sqrt(pi / 2): the median's standard error relative to the mean's for Gaussian samples.)

Neighbour weights ``w_ij``: "all" (1 for every matched track), "knn" (1 for the ``k`` nearest centres) or
"similarity" (Eq. 7-8's S_ij = 1 / (D_sim V_sim) where S_ij > ``similarity_threshold``, else 0); each optionally
times ``exp(-d_ij / (distance_scale * h_i))`` (d_ij: centre distance in pixels, ``distance_scale`` in box heights).

The median, not the mean: a few switched or badly detected neighbours would drag a mean (design and measurements:
docs/plus.md).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from socialtrack_plugins.social.gmcs import _norms, cosine_with_standing

__all__ = ["GroupShift", "NEIGHBOURS", "group_shift", "weighted_median"]

#: the neighbour rules of ``group_shift(neighbours=...)``
NEIGHBOURS = ("all", "knn", "similarity")

_MAD_TO_STD = 1.4826  # 1 / Phi^-1(3/4): MAD -> standard deviation for Gaussian samples
_MEDIAN_SE = 1.2533  # sqrt(pi / 2): standard error of the median / standard error of the mean (Gaussian)


class GroupShift(NamedTuple):
    """What ``group_shift`` returns for N low tracks."""

    shift: np.ndarray
    """(N, 2) the weighted-median innovation m_i where the gates passed, else 0 (pixels)."""
    applied: np.ndarray
    """(N,) bool: every gate passed."""
    spread: np.ndarray
    """(N,) robust spread s_i of the voters' innovations (pixels; NaN without a voter)."""
    voters: np.ndarray
    """(N,) int64 number of voting neighbours n_i."""


def weighted_median(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Row-wise lower weighted median of (N, M) ``values`` with (N, M) ``weights`` >= 0: the smallest value whose
    cumulative weight reaches half the row's total. Rows with zero total weight (or M = 0) give NaN."""
    values = np.asarray(values, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    if values.shape != weights.shape or values.ndim != 2:
        raise ValueError(f"values and weights must be (N, M) of one shape; got {values.shape} and {weights.shape}")
    n, m = values.shape
    if m == 0:
        return np.full(n, np.nan)
    order = np.argsort(values, axis=1, kind="stable")
    v = np.take_along_axis(values, order, axis=1)
    c = np.cumsum(np.take_along_axis(weights, order, axis=1), axis=1)
    total = c[:, -1]
    idx = np.argmax(c >= 0.5 * total[:, None], axis=1)
    return np.where(total > 0, v[np.arange(n), idx], np.nan)


def _weighted_median_shared(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``weighted_median(np.broadcast_to(values, weights.shape), weights)`` for one (M,) row of ``values`` shared by
    every row of the (N, M) ``weights`` (M >= 1): the row is sorted once instead of N times (same stable order, so
    the same medians)."""
    order = np.argsort(values, kind="stable")
    c = np.cumsum(weights[:, order], axis=1)
    total = c[:, -1]
    idx = np.argmax(c >= 0.5 * total[:, None], axis=1)
    return np.where(total > 0, values[order][idx], np.nan)


def _neighbour_weights(neighbours, d, low_vel, high_vel, width, k, similarity_threshold, min_speed, min_distance):
    n, m = d.shape
    if neighbours == "all":
        return np.ones((n, m))
    if neighbours == "knn":
        w = np.zeros((n, m))
        kk = min(int(k), m)
        if kk >= m:
            w[:] = 1.0
        elif kk > 0:
            np.put_along_axis(w, np.argpartition(d, kk - 1, axis=1)[:, :kk], 1.0, axis=1)
        return w
    d_sim = np.maximum(d / np.maximum(width, 1e-6)[:, None], min_distance)  # Eq. 7, in low-track widths
    v_sim = 2.0 - cosine_with_standing(low_vel, high_vel, min_speed)  # Eq. 8, in [1, 3]; 2 marks "standing"
    with np.errstate(divide="ignore"):
        s = np.where(v_sim < 2.0, 1.0 / (d_sim * v_sim), 0.0)
    return np.where(s > similarity_threshold, s, 0.0)


def group_shift(
    low_pos, low_vel, low_size, high_pos, high_vel, innovations, *,
    neighbours: str = "all", k: int = 8, distance_scale: float = 0.0, min_neighbours: int = 3,
    coherence: float = 0.0, max_spread: float = 0.0, significance: float = 0.0,
    similarity_threshold: float = 0.5, min_speed: float = 0.5, min_distance: float = 1e-2,
) -> GroupShift:
    """Shifts of N low tracks from M matched tracks' innovations (see the module docstring), batched.

    ``low_pos``, ``low_vel`` (N, 2) centres (pixels) and centre velocities (pixels / frame); ``low_size`` (N, 2)
    ``[w, h]`` (pixels); ``high_pos``, ``high_vel`` (M, 2); ``innovations`` (M, 2) e_j (pixels). ``low_vel`` /
    ``high_vel`` are used by ``neighbours="similarity"`` only.
    """
    low_pos = np.asarray(low_pos, dtype=np.float64).reshape(-1, 2)
    high_pos = np.asarray(high_pos, dtype=np.float64).reshape(-1, 2)
    n, m = len(low_pos), len(high_pos)
    innov = np.asarray(innovations, dtype=np.float64)
    if innov.shape != (m, 2) or not np.isfinite(innov).all():
        raise ValueError(f"innovations must be finite with shape ({m}, 2) (one row per matched track); "
                         f"got shape {innov.shape}")
    if neighbours not in NEIGHBOURS:
        raise ValueError(f"neighbours must be one of {NEIGHBOURS}; got {neighbours!r}")
    if n == 0 or m == 0:
        return GroupShift(np.zeros((n, 2)), np.zeros(n, bool), np.full(n, np.nan), np.zeros(n, np.int64))
    size = np.asarray(low_size, dtype=np.float64).reshape(n, 2)
    h = np.maximum(size[:, 1], 1e-6)
    dx = low_pos[:, 0, None] - high_pos[None, :, 0]  # (N, M) pixels; per axis, the values of the norm of the
    dy = low_pos[:, 1, None] - high_pos[None, :, 1]  # (N, M, 2) difference (as in gmcs)
    dx *= dx
    dy *= dy
    dx += dy
    d = np.sqrt(dx, out=dx)
    w = _neighbour_weights(neighbours, d, np.asarray(low_vel, dtype=np.float64).reshape(n, 2),
                           np.asarray(high_vel, dtype=np.float64).reshape(m, 2), size[:, 0], k,
                           similarity_threshold, min_speed, min_distance)
    if distance_scale > 0:
        w = w * np.exp(-d / (distance_scale * h[:, None]))
    voters = (w > 0).sum(axis=1)
    med = np.stack([_weighted_median_shared(innov[:, a], w) for a in (0, 1)], axis=1)  # every row: the same e_j
    mad = np.stack([weighted_median(np.abs(innov[None, :, a] - med[:, a:a + 1]), w) for a in (0, 1)], axis=1)
    spread = _MAD_TO_STD * _norms(mad)
    med0 = np.where(np.isnan(med), 0.0, med)  # (the medians of finite innovations are finite or NaN)
    size_m = _norms(med0)
    ok = (voters >= max(1, int(min_neighbours))) & np.isfinite(med).all(axis=1)
    if coherence > 0:
        ok &= spread <= coherence * size_m
    if max_spread > 0:
        ok &= spread <= max_spread * h
    if significance > 0:
        ok &= size_m >= significance * _MEDIAN_SE * spread / np.sqrt(np.maximum(voters, 1))
    shift = np.where(ok[:, None], med0, 0.0)
    return GroupShift(shift, ok, spread, voters.astype(np.int64))
