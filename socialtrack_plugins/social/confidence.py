"""Tracklet confidence (SocialTrack+ ``confidence_weight``): an association cost term that prefers the detection
whose score is close to the score the track is expected to have. The idea is Hybrid-SORT's tracklet confidence
modelling (Yang et al., AAAI 2024): a target being occluded loses detector confidence frame by frame, so its
expected score tells it from the occluder that keeps a high one. This is an independent implementation.

``ConfidenceMemory`` keeps, per track id, the detection scores of the track's last two observed frames (frames
where it was updated with a real detection): ``c_last`` and the one before it, ``c_prev``. The track's expected
score at the next association is Hybrid-SORT's linear prediction, ``c_hat = clip(2 c_last - c_prev, 0, 1)`` (the
last change carried one step on); ``c_last`` while only one score is known.

For a detection j with score ``s_j`` the term is the bonus

    b_ij = -weight * |c_hat_i - s_j|          (in [-weight, 0])

that ``cost.apply_bonus`` subtracts from the host's cost inside its gate (a pair outside the gate stays
outside, one inside stays inside); tracks the memory does not know get no term.
"""
from __future__ import annotations

import numpy as np

__all__ = ["ConfidenceMemory", "confidence_bonus"]


def confidence_bonus(expected: np.ndarray, known: np.ndarray, det_scores: np.ndarray, weight: float) -> np.ndarray:
    """(N, M) bonus ``b_ij = -weight |expected_i - s_j|`` for N tracks (``expected`` (N,), rows with ``known``
    False get 0) and M detection scores ``det_scores`` (M,) in [0, 1]."""
    expected = np.asarray(expected, dtype=np.float64).reshape(-1)
    known = np.asarray(known, dtype=bool).reshape(-1)
    s = np.asarray(det_scores, dtype=np.float64).reshape(-1)
    if expected.shape != known.shape:
        raise ValueError(f"expected ({expected.shape[0]}) and known ({known.shape[0]}) must have one row per track")
    if not np.isfinite(s).all():
        raise ValueError("det_scores must be finite")
    out = -float(weight) * np.abs(expected[:, None] - s[None, :])
    out[~known] = 0.0
    return out


class ConfidenceMemory:
    """Per-track last two observed detection scores (module docstring).

    ``record`` once per frame with every live track (after the host's update); ``query`` before an association;
    ``reset`` per sequence. Ids not live are dropped once the table holds more than twice the live tracks plus
    64."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self._scores: dict[int, tuple[float, float]] = {}  # id -> (c_prev, c_last); c_prev NaN while unknown

    def __len__(self) -> int:
        return len(self._scores)

    def record(self, ids, scores, observed) -> None:
        """This frame's live tracks: ``ids`` (N,) ints, ``scores`` (N,) the score of each track's detection this
        frame (read only where ``observed``), ``observed`` (N,) bool (updated with a real detection this frame)."""
        ids = [int(i) for i in ids]
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)
        observed = np.asarray(observed, dtype=bool).reshape(-1)
        if not len(ids) == len(scores) == len(observed):
            raise ValueError(f"record: ids ({len(ids)}), scores {scores.shape} and observed {observed.shape} must "
                             "have one row per track")
        rows = np.flatnonzero(observed)
        bad = rows[~((scores[rows] >= 0.0) & (scores[rows] <= 1.0))]  # (NaN fails too); checked before any store
        if bad.size:
            r = int(bad[0])
            raise ValueError(f"record: an observed track's score must be in [0, 1]; got {float(scores[r])!r} "
                             f"(id {ids[r]})")
        table = self._scores
        for r in rows.tolist():
            old = table.get(ids[r])
            table[ids[r]] = (np.nan if old is None else old[1], float(scores[r]))
        if len(table) > 2 * len(ids) + 64:
            live = set(ids)
            for k in [k for k in table if k not in live]:
                del table[k]

    def query(self, ids) -> tuple[np.ndarray, np.ndarray]:
        """``(expected (N,), known (N,))`` for ``ids``: each track's expected score (module docstring); rows of
        ids never observed have ``known`` False and 0."""
        n = len(ids)
        expected, known = np.zeros(n), np.zeros(n, bool)
        table = self._scores
        for k, i in enumerate(ids):
            pair = table.get(int(i))
            if pair is None:
                continue
            prev, last = pair
            known[k] = True
            if prev == prev:  # (prev is NaN while only one score is known)
                expected[k] = min(max(2.0 * last - prev, 0.0), 1.0)
            else:
                expected[k] = last
        return expected, known
