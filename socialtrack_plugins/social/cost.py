"""How the SocialTrack+ association terms change a host's cost.

* ``apply_bonus``: the one way the bonus terms (the Mahalanobis bonus, social/mahalanobis.py, and the
  tracklet-confidence term, social/confidence.py) act: a bonus subtracted inside the host's gate, so that a pair the
  host refuses stays refused and one it admits stays admitted; the term only decides between the pairs the host
  already allows.
* ``height_iou``: the IoU of the boxes' vertical extents (Hybrid-SORT's height-modulated IoU multiplies the host's
  IoU by it; ``height_modulated_iou``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["apply_bonus", "height_iou"]


def apply_bonus(cost: np.ndarray, bonus: np.ndarray, thresh: float) -> np.ndarray:
    """The host's cost with the bonus subtracted inside its gate: entries above ``thresh`` are unchanged (still
    refused), the others become ``min(cost - bonus, thresh)`` (still accepted). A new array."""
    cost = np.asarray(cost, dtype=np.float64)
    if cost.shape != bonus.shape:
        raise ValueError(f"cost {cost.shape} and bonus {bonus.shape} must have one shape")
    inside = cost <= thresh
    return np.where(inside, np.minimum(cost - bonus, thresh), cost)


def height_iou(tracks_xyxy: np.ndarray, dets_xyxy: np.ndarray) -> np.ndarray:
    """(M, N) height IoU between M and N boxes ``x1, y1, x2, y2`` (pixels): the overlap of their ``[y1, y2]``
    intervals over the union of those intervals, in [0, 1]; 0 where the intervals are disjoint or both empty.
    After M. Yang et al., Hybrid-SORT (AAAI 2024), where the association's IoU is multiplied by it. Unitless."""
    a = np.asarray(tracks_xyxy, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(dets_xyxy, dtype=np.float64).reshape(-1, 4)
    a1, a2 = a[:, 1:2], a[:, 3:4]  # (M, 1)
    b1, b2 = b[None, :, 1], b[None, :, 3]  # (1, N)
    overlap = np.clip(np.minimum(a2, b2) - np.maximum(a1, b1), 0.0, None)
    union = (a2 - a1) + (b2 - b1) - overlap
    return np.divide(overlap, union, out=np.zeros(overlap.shape), where=union > 0)
