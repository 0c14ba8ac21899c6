"""Depth-cascade matching (SocialTrack+ ``depth_levels``): an association run level by level in pseudo-depth, from
the nearest boxes to the farthest, after SparseTrack's depth cascading matching (Liu et al., 2023). In a crowd
the boxes nearer the camera are the occluders: matched first, they can no longer take the detections of the
people they hide. This is an independent implementation.

The pseudo-depth of a box is the distance of its bottom edge from the image bottom; a box whose bottom is lower in
the image is nearer. With ``L`` levels, the tracks' bottoms ``y2`` (their predicted boxes) are split into ``L``
equal intervals of ``[min y2, max y2]``, level 0 holding the largest ``y2`` (nearest); the detections' bottoms the
same, over their own range (as SparseTrack does). Then for ``k = 0 .. L - 1``: the tracks of level ``k`` and the
tracks left unmatched by the levels before, against the detections of level ``k`` and the detections left before,
are matched by the host's own assignment on the host's cost, under its gate. What no level matches stays
unmatched.

``impose_matching`` writes a cascade's matches back as a cost matrix on which the host's assignment chooses
exactly those matches: each matched pair keeps its cost (below the gate) and every other entry lies above the
gate. The pairs are disjoint, so every optimal assignment under the gate takes all of them and nothing else.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["cascade_matching", "depth_levels", "impose_matching"]


def depth_levels(bottoms, levels: int) -> np.ndarray:
    """(N,) level of each box from its bottom edge ``bottoms`` (N,) in pixels: 0 = the nearest (largest bottom)
    interval of ``levels`` equal ones over the boxes' range; every box in level 0 when they share one bottom."""
    y = np.asarray(bottoms, dtype=np.float64).reshape(-1)
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 1:
        raise ValueError(f"levels must be an int >= 1; got {levels!r}")
    if not np.isfinite(y).all():
        raise ValueError("box bottoms must be finite")
    if not len(y):
        return np.zeros(0, dtype=np.int64)
    top, low = float(y.max()), float(y.min())
    if top == low:
        return np.zeros(len(y), dtype=np.int64)
    k = np.floor((top - y) / ((top - low) / levels)).astype(np.int64)
    return np.minimum(k, levels - 1)


def cascade_matching(cost, track_levels, det_levels, levels: int, thresh: float,
                     solve: Callable[[np.ndarray, float], tuple]) -> np.ndarray:
    """(K, 2) ``(track row, detection column)`` matches of the depth cascade (module docstring) on ``cost`` (N, M),
    with the tracks' and detections' levels from :func:`depth_levels`; ``solve(cost, thresh) -> (matches, ...)``:
    the host's assignment."""
    cost = np.asarray(cost, dtype=np.float64)
    tl = np.asarray(track_levels, dtype=np.int64).reshape(-1)
    dl = np.asarray(det_levels, dtype=np.int64).reshape(-1)
    if cost.ndim != 2 or cost.shape != (len(tl), len(dl)):
        raise ValueError(f"cost must be (tracks, detections) = ({len(tl)}, {len(dl)}); got {cost.shape}")
    rows_left = np.zeros(0, dtype=np.int64)
    cols_left = np.zeros(0, dtype=np.int64)
    out = []
    for k in range(levels):
        rows = np.concatenate([rows_left, np.flatnonzero(tl == k)])
        cols = np.concatenate([cols_left, np.flatnonzero(dl == k)])
        if len(rows) and len(cols):
            m = np.asarray(solve(cost[np.ix_(rows, cols)], thresh)[0], dtype=np.int64).reshape(-1, 2)
            if len(m):
                out.append(np.column_stack([rows[m[:, 0]], cols[m[:, 1]]]))
            keep_r = np.ones(len(rows), dtype=bool)
            keep_r[m[:, 0]] = False
            keep_c = np.ones(len(cols), dtype=bool)
            keep_c[m[:, 1]] = False
            rows, cols = rows[keep_r], cols[keep_c]
        rows_left, cols_left = rows, cols
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def impose_matching(cost, matches, thresh: float) -> np.ndarray:
    """A copy of ``cost`` (N, M) on which an assignment under the gate ``thresh`` takes exactly ``matches`` (K, 2):
    their entries kept (each at or below the gate, else ``ValueError``), every other entry ``thresh + 1``."""
    cost = np.asarray(cost, dtype=np.float64)
    m = np.asarray(matches, dtype=np.int64).reshape(-1, 2)
    out = np.full(cost.shape, float(thresh) + 1.0)
    if len(m):
        if len(np.unique(m[:, 0])) != len(m) or len(np.unique(m[:, 1])) != len(m):
            raise ValueError("matches must be disjoint: one detection per track and one track per detection")
        kept = cost[m[:, 0], m[:, 1]]
        if not (kept <= thresh).all():
            raise ValueError(f"every imposed match must lie within the gate {thresh}")
        out[m[:, 0], m[:, 1]] = kept
    return out
