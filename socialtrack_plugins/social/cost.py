"""The one way the SocialTrack+ association terms change a host's cost (the Mahalanobis bonus,
social/mahalanobis.py, and the tracklet-confidence term, social/confidence.py): a bonus subtracted inside the
host's gate, so that a pair the host refuses stays refused and one it admits stays admitted; the term only decides
between the pairs the host already allows."""
from __future__ import annotations

import numpy as np

__all__ = ["apply_bonus"]


def apply_bonus(cost: np.ndarray, bonus: np.ndarray, thresh: float) -> np.ndarray:
    """The host's cost with the bonus subtracted inside its gate: entries above ``thresh`` are unchanged (still
    refused), the others become ``min(cost - bonus, thresh)`` (still accepted). A new array."""
    cost = np.asarray(cost, dtype=np.float64)
    if cost.shape != bonus.shape:
        raise ValueError(f"cost {cost.shape} and bonus {bonus.shape} must have one shape")
    inside = cost <= thresh
    return np.where(inside, np.minimum(cost - bonus, thresh), cost)
