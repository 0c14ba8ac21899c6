"""Mahalanobis similarity bonus for the first association (SocialTrack+ ``mahalanobis_weight``).

The idea is BoostTrack's (Stanojević & Todorović, "BoostTrack: boosting the similarity measure and detection
confidence for improved multiple object tracking", MVA 2024): besides the IoU, score a track-detection pair by how
likely the detection is under the track's Kalman prediction. For track i with predicted box ``H x_i`` and
innovation covariance ``S_i = H P_i H^T + R_i``, and detection j with box ``z_j`` (the filter's measurement
space), ``d2_ij = (z_j - H x_i)^T S_i^-1 (z_j - H x_i)`` and

    bonus_ij = weight * max(0, 1 - d2_ij / chi2).

The bonus is subtracted from the host's cost only inside the host's gate (``cost.apply_bonus``): a refused
pair stays refused and an admitted one stays admitted, so the bonus only decides between the pairs the host
already allows, preferring the one its filter finds most likely. That uses what VACKF adds over IoU: the
uncertainty of each track, large for a track predicted through a gap, small for one matched every frame.
"""
from __future__ import annotations

import numpy as np

#: 95 % quantile of chi-square with 4 degrees of freedom (the hosts' Mahalanobis gate ``chi2inv95[4]``)
CHI2_95_4DOF = 9.4877


def squared_distances(hx: np.ndarray, S: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distances (N, M) of boxes ``z`` (M, 4) from predictions ``hx`` (N, 4) with innovation
    covariances ``S`` (N, 4, 4), symmetric positive definite. Raises ``ValueError`` naming a bad shape, a
    non-finite value or a covariance that is not positive definite."""
    hx = np.asarray(hx, dtype=np.float64)
    S = np.asarray(S, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    n = hx.shape[0] if hx.ndim == 2 else -1
    if hx.ndim != 2 or hx.shape[1] != 4 or S.shape != (n, 4, 4) or z.ndim != 2 or z.shape[1] != 4:
        raise ValueError(f"predictions must be (N, 4), covariances (N, 4, 4), boxes (M, 4); got {hx.shape}, "
                         f"{S.shape}, {z.shape}")
    if not (np.isfinite(hx).all() and np.isfinite(S).all() and np.isfinite(z).all()):
        raise ValueError("predictions, covariances and boxes must be finite (NaN or inf given)")
    if n == 0 or z.shape[0] == 0:
        return np.zeros((n, z.shape[0]))
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        raise ValueError("innovation covariances must be positive definite") from None
    # d2 = |y|^2 with L y = e (S = L L^T): forward substitution over the 4 coordinates, vectorised over all
    # (track, detection) pairs (a general batched solve costs several times more for 4 x 4 systems)
    inv_diag = 1.0 / np.diagonal(L, axis1=1, axis2=2)  # (N, 4), > 0 for a Cholesky factor
    y = []
    d2 = np.zeros((n, z.shape[0]))
    for i in range(4):
        r = z[None, :, i] - hx[:, i, None]  # e_i, (N, M)
        for k in range(i):
            r -= L[:, i, k, None] * y[k]
        r *= inv_diag[:, i, None]
        y.append(r)
        d2 += r * r
    return d2


def mahalanobis_bonus(hx: np.ndarray, S: np.ndarray, z: np.ndarray, weight: float,
                      chi2: float = CHI2_95_4DOF) -> np.ndarray:
    """The bonus (N, M) of the module docstring: ``weight * max(0, 1 - d2 / chi2)``."""
    if not 0 <= weight <= 1 or not chi2 > 0:
        raise ValueError(f"weight must be in [0, 1] and chi2 > 0; got {weight!r}, {chi2!r}")
    d2 = squared_distances(hx, S, z)
    return float(weight) * np.clip(1.0 - d2 / float(chi2), 0.0, None)
