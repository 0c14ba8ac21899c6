"""Batched third-degree spherical-radial cubature rule (Arasaratnam & Haykin 2009), paper Eq. 4-6.

Everything here works on a *batch* of Gaussians: means ``(N, n)`` and covariances ``(N, n, n)``; a single
Gaussian ``(n,)`` / ``(n, n)`` is accepted and returned unbatched. There is no Python loop over the batch.

The rule uses ``2n`` equally weighted points ``x + sqrt(n) * L e_i`` and ``x - sqrt(n) * L e_i``
(``L`` the lower Cholesky factor of ``P``, ``e_i`` the unit vectors; i = 1..n), in that order, which is
also the order of filterpy's ``spherical_radial_sigmas``.

Numerical choices (all equal to the paper's formulas in exact arithmetic):

* Eq. 4 / 5 write the covariances as ``E[X X^T] - x_bar x_bar^T``; that form cancels catastrophically when
  the mean is large compared with the spread (image coordinates of ~1000 px against an aspect-ratio
  variance of 1e-4). We use the centred form ``(1/2n) sum (X_i - x_bar)(X_i - x_bar)^T``.
* Every covariance that leaves a function here is symmetrised.
* :func:`robust_cholesky` symmetrises, tries a plain batched Cholesky, and for the matrices where that
  fails (only those) clips the eigenvalues to a relative floor and, as a last resort, adds a growing
  diagonal jitter. Non-finite input raises ``ValueError``; the output is never NaN.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = [
    "robust_cholesky",
    "cubature_points",
    "cubature_transform",
    "cubature_time_update",
    "cubature_measurement_update",
    "linear_measurement_update",
]

#: relative eigenvalue floor used when a covariance is not numerically positive definite
EIG_FLOOR_REL = 1e-12
#: absolute eigenvalue floor (for an all-zero matrix)
EIG_FLOOR_ABS = 1e-300


def _batch(mean: np.ndarray | None, cov: np.ndarray, name: str = "covariance") -> tuple[np.ndarray | None, np.ndarray, bool]:
    """Return (means (N,n) | None, covs (N,n,n), was_single)."""
    cov = np.asarray(cov, dtype=np.float64)
    single = cov.ndim == 2
    if single:
        cov = cov[None]
    if cov.ndim != 3 or cov.shape[1] != cov.shape[2]:
        raise ValueError(f"{name} must have shape (n, n) or (N, n, n); got {np.shape(cov)}")
    if mean is not None:
        mean = np.asarray(mean, dtype=np.float64)
        if single:
            mean = mean[None] if mean.ndim == 1 else mean
        if mean.shape != cov.shape[:2]:
            raise ValueError(f"mean shape {mean.shape} does not match covariance shape {cov.shape}")
    return mean, cov, single


def _sym(P: np.ndarray) -> np.ndarray:
    return 0.5 * (P + np.swapaxes(P, -1, -2))


def robust_cholesky(P: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor(s) of the symmetrised ``P`` ((n,n) or (N,n,n)), never failing on finite input.

    Matrices that are not numerically positive definite are repaired one by one (the healthy ones keep
    their exact factor): eigenvalues below ``EIG_FLOOR_REL * max(|eigenvalue|)`` are raised to that floor;
    should the factorisation still fail, a diagonal jitter of 1e-12 .. 1e-3 times the largest diagonal entry
    is added. Raises ``ValueError`` if ``P`` contains NaN or inf.
    """
    P = np.asarray(P, dtype=np.float64)
    single = P.ndim == 2
    Pb = P[None] if single else P
    if Pb.ndim != 3 or Pb.shape[1] != Pb.shape[2]:
        raise ValueError(f"covariance must have shape (n, n) or (N, n, n); got {P.shape}")
    if not np.isfinite(Pb).all():
        raise ValueError("covariance contains NaN or inf")
    Pb = _sym(Pb)
    try:
        L = np.linalg.cholesky(Pb)
    except np.linalg.LinAlgError:
        L = _repair_and_factor(Pb)
    return L[0] if single else L


def _repair_and_factor(Pb: np.ndarray) -> np.ndarray:
    """Slow path of :func:`robust_cholesky` (only entered when a plain Cholesky failed)."""
    n = Pb.shape[-1]
    w, V = np.linalg.eigh(Pb)
    top = np.max(np.abs(w), axis=-1, keepdims=True)
    floor = np.maximum(EIG_FLOOR_REL * top, EIG_FLOOR_ABS)
    bad = (w < floor).any(axis=-1)
    fixed = Pb.copy()
    wc = np.maximum(w[bad], floor[bad])
    fixed[bad] = _sym(np.einsum("bij,bj,bkj->bik", V[bad], wc, V[bad]))
    try:
        return np.linalg.cholesky(fixed)
    except np.linalg.LinAlgError:
        pass
    scale = np.max(np.abs(np.diagonal(fixed, axis1=-2, axis2=-1)), axis=-1)
    scale = np.where(scale > 0, scale, 1.0)[:, None, None]
    eye = np.eye(n)
    for k in range(-12, -2):
        try:
            return np.linalg.cholesky(fixed + (10.0 ** k) * scale * eye)
        except np.linalg.LinAlgError:
            continue
    # unreachable for finite input in practice: diag(max(diag, floor)) is always PD
    return np.sqrt(np.maximum(np.diagonal(fixed, axis1=-2, axis2=-1), EIG_FLOOR_ABS))[..., None] * eye


def cubature_points(mean: np.ndarray, cov: np.ndarray, *, chol: np.ndarray | None = None) -> np.ndarray:
    """The 2n cubature points of each Gaussian: ``(N, 2n, n)`` (or ``(2n, n)`` for a single one).

    Point ``i < n`` is ``mean + sqrt(n) L[:, i]``, point ``n + i`` is ``mean - sqrt(n) L[:, i]``
    (Arasaratnam & Haykin 2009, Eq. 4's :math:`\\mathcal{X}_{i}`). ``chol`` may pass a precomputed
    lower factor.
    """
    mean, cov, single = _batch(mean, cov)
    if not np.isfinite(mean).all():
        raise ValueError("mean contains NaN or inf")
    n = mean.shape[1]
    L = robust_cholesky(cov) if chol is None else (np.asarray(chol, dtype=np.float64)[None] if single else chol)
    offs = np.sqrt(n) * np.swapaxes(L, -1, -2)  # row i = sqrt(n) * column i of L
    pts = np.concatenate((mean[:, None, :] + offs, mean[:, None, :] - offs), axis=1)
    return pts[0] if single else pts


def cubature_transform(points: np.ndarray, noise: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Mean and covariance of equally weighted points ``(N, m, d)`` (centred form of Eq. 4), plus ``noise``."""
    pts = np.asarray(points, dtype=np.float64)
    single = pts.ndim == 2
    if single:
        pts = pts[None]
    m = pts.shape[1]
    mean = pts.mean(axis=1)
    d = pts - mean[:, None, :]
    cov = np.matmul(np.swapaxes(d, 1, 2), d) / m
    if noise is not None:
        cov = cov + noise
    cov = _sym(cov)
    return (mean[0], cov[0]) if single else (mean, cov)


def cubature_time_update(
    f: Callable[[np.ndarray], np.ndarray],
    mean: np.ndarray,
    cov: np.ndarray,
    Q: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Time update, paper Eq. 4: propagate the cubature points of ``N(mean, cov)`` through ``f``.

    ``f`` maps points ``(N, 2n, n) -> (N, 2n, n')`` (vectorised over both leading axes). ``Q`` is the
    additive process noise ``(n', n')`` or ``(N, n', n')``. Returns the predicted mean and covariance.
    """
    mean, cov, single = _batch(mean, cov)
    pts = cubature_points(mean, cov)
    prop = np.asarray(f(pts), dtype=np.float64)
    if prop.ndim != 3 or prop.shape[:2] != pts.shape[:2]:
        raise ValueError(f"f must map points (N, 2n, n) to (N, 2n, n'); got {prop.shape} from {pts.shape}")
    m, P = cubature_transform(prop, Q)
    return (m[0], P[0]) if single else (m, P)


def _solve_gain(Pxz: np.ndarray, S: np.ndarray) -> np.ndarray:
    """K = Pxz S^-1 for batches (N,n,k), (N,k,k) via a (robust) Cholesky of S."""
    L = robust_cholesky(S)
    # K^T = S^-1 Pxz^T = L^-T L^-1 Pxz^T
    Y = np.linalg.solve(L, np.swapaxes(Pxz, 1, 2))
    Kt = np.linalg.solve(np.swapaxes(L, 1, 2), Y)
    return np.swapaxes(Kt, 1, 2)


def cubature_measurement_update(
    h: Callable[[np.ndarray], np.ndarray],
    mean: np.ndarray,
    cov: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Measurement update, paper Eq. 5-6, with the cubature points drawn from the *predicted* ``(mean, cov)``.

    ``h`` maps points ``(N, 2n, n) -> (N, 2n, k)``; ``z`` is ``(N, k)``, ``R`` ``(k, k)`` or ``(N, k, k)``.
    P_zz = cov of h(X) + R, P_xz = cross-cov of X and h(X), K = P_xz P_zz^-1, x += K (z - z_bar),
    P -= K P_zz K^T. (filterpy's CKF reuses the propagated points instead, which drops H Q H^T from P_zz;
    see docs/vackf.md.)
    """
    mean, cov, single = _batch(mean, cov)
    z = np.asarray(z, dtype=np.float64).reshape(mean.shape[0], -1)
    X = cubature_points(mean, cov)
    Z = np.asarray(h(X), dtype=np.float64)
    m = X.shape[1]
    zbar = Z.mean(axis=1)
    dZ = Z - zbar[:, None, :]
    dX = X - mean[:, None, :]  # the points' mean is `mean` exactly in exact arithmetic
    Pzz = _sym(np.matmul(np.swapaxes(dZ, 1, 2), dZ) / m + R)
    Pxz = np.matmul(np.swapaxes(dX, 1, 2), dZ) / m
    K = _solve_gain(Pxz, Pzz)
    new_mean = mean + np.einsum("nij,nj->ni", K, z - zbar)
    new_cov = _sym(cov - np.matmul(np.matmul(K, Pzz), np.swapaxes(K, 1, 2)))
    return (new_mean[0], new_cov[0]) if single else (new_mean, new_cov)


def linear_measurement_update(
    mean: np.ndarray,
    cov: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact linear update (what Eq. 5-6 reduce to for ``h(x) = H x``): batched, same shapes as above."""
    mean, cov, single = _batch(mean, cov)
    z = np.asarray(z, dtype=np.float64).reshape(mean.shape[0], -1)
    H = np.asarray(H, dtype=np.float64)
    PHt = np.matmul(cov, H.T)
    S = _sym(np.matmul(H, PHt) + R)
    K = _solve_gain(PHt, S)
    new_mean = mean + np.einsum("nij,nj->ni", K, z - mean @ H.T)
    new_cov = _sym(cov - np.matmul(np.matmul(K, S), np.swapaxes(K, 1, 2)))
    return (new_mean[0], new_cov[0]) if single else (new_mean, new_cov)
