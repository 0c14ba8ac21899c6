r"""Camera-motion compensation (CMC) of Kalman track states: the one module every adapter and the evaluation use.

A global camera motion between two frames is an affine warp ``W = [R | t]`` (2x3; a 3x3 matrix whose last row is
``[0, 0, 1]`` is accepted and normalised by :func:`normalise_warp`). It maps the previous frame's pixel
coordinates into the current frame's. Track states are either the hosts' 8 states (xywh layout:
``[x, y, w, h, vx, vy, vw, vh]``) or VACKF's 9 (the same plus the tangential acceleration ``acc`` at index 8).

Two formulas:

:func:`camera_motion` — BoT-SORT's linear map (``STrack.multi_gmc`` of the official BoT-SORT)
    ``M = kron(I_4, R)`` on the 8 host states, ``t`` added to the centre:
    ``mean <- M mean + [t, 0...]``, ``P <- M P M^T``. ``sizes="abs"`` uses ``|R|`` for the (w, h) and (vw, vh)
    blocks (ultralytics' variant); ``sizes="keep"`` leaves them unchanged (roboflow ``trackers``'
    ``CMC.apply_batch`` for its centre-width-height state: only the centre and its velocity follow the warp).
    9 states: ``acc`` is a speed change along the heading ``u`` (unit centre
    velocity), so it is scaled by ``c = |R u|`` (``sqrt|det R|`` for a standing track; ``c = 1`` for a rotation)
    and the 9-state covariance is symmetrised. 8 states: the official formula exactly (no symmetrisation).

:func:`aabb_camera_motion` — boxmot 25's semantics (``BotSort._apply_aabb_camera_motion_compensation``)
    the box ``(cx, cy, w, h)`` becomes the axis-aligned box enclosing its four warped corners (a 3x3 homography
    is allowed here); the velocity block is mapped by the same Jacobian ``J`` (analytic: the Jacobian of the
    extremal corners); ``acc`` is scaled by ``|J_xy u|``. ``P <- T P T^T``, ``T = blockdiag(J, J[, c])``,
    symmetrised. An identity warp returns copies unchanged.

:func:`warp_tracks` applies either formula to objects with ``mean`` / ``covariance`` attributes (any host's
tracks) in one batch and writes the results back. Units: pixels and pixels per frame; ``W`` is dimensionless
(R) and pixels (t).
"""
from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np

import socialtrack_plugins.kernels as _kernels
from socialtrack_plugins.motion.cubature import _sym

__all__ = ["CMC_FORMULAS", "aabb_camera_motion", "camera_motion", "is_identity", "kron_camera_motion",
           "normalise_warp", "warp_tracks"]

#: the formulas :func:`warp_tracks` knows: "kron" = :func:`camera_motion`, "aabb" = :func:`aabb_camera_motion`
CMC_FORMULAS = ("kron", "aabb")

_CORNER_SIGNS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])  # (x1,y1) (x2,y1) (x2,y2) (x1,y2)


_IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def is_identity(warp: np.ndarray) -> bool:
    """Whether a (2, 3) warp is exactly the identity (``np.array_equal(warp, np.eye(2, 3))``, cheaper)."""
    return warp.shape == (2, 3) and warp.tolist() == _IDENTITY


def normalise_warp(warp: Any) -> np.ndarray:
    """A (2, 3) float64 affine from a (2, 3) affine or a (3, 3) matrix with last row ``[0, 0, 1]``.

    ``ValueError`` for a projective homography, any other shape, or non-finite entries."""
    W = np.asarray(warp, dtype=np.float64)
    if W.shape == (3, 3):
        a, b, c = W[2].tolist()  # np.allclose(W[2], [0, 0, 1]) written out (it costs ~10 us per call)
        if not (abs(a) <= 1e-8 and abs(b) <= 1e-8 and abs(c - 1.0) <= 1e-8 + 1e-5):
            raise ValueError("this camera-motion step follows an affine warp only, not a projective homography")
        W = W[:2]
    if W.shape != (2, 3):
        raise ValueError(f"camera-motion warp must be (2, 3) or (3, 3); got {W.shape}")
    if not np.isfinite(W).all():
        raise ValueError("camera-motion warp contains NaN or inf")
    return W


def camera_motion(means: Any, covariances: Any, warp: Any, *, sizes: str = "rotate") -> tuple[np.ndarray, np.ndarray]:
    """BoT-SORT's ``kron(I_4, R)`` camera motion for (N, 8) or (N, 9) xywh means (see the module docstring)."""
    means = np.asarray(means, dtype=np.float64)
    covs = np.asarray(covariances, dtype=np.float64)
    if means.ndim != 2 or means.shape[1] not in (8, 9):
        raise ValueError(f"means must have shape (N, 8) or (N, 9); got {means.shape}")
    d = means.shape[1]
    if covs.shape != (means.shape[0], d, d):
        raise ValueError(f"covariances must have shape ({means.shape[0]}, {d}, {d}); got {covs.shape}")
    W = np.asarray(warp, dtype=np.float64)
    if W.shape != (2, 3):
        raise ValueError(f"warp must be a 2x3 affine matrix; got shape {W.shape}")
    if not (np.isfinite(W).all() and np.isfinite(means).all() and np.isfinite(covs).all()):
        raise ValueError("warp, means or covariances contain NaN or inf")
    if sizes not in ("rotate", "abs", "keep"):
        raise ValueError(f"sizes must be 'rotate', 'abs' or 'keep'; got {sizes!r}")
    n = means.shape[0]
    if n == 0:
        return means.copy(), covs.copy()
    R, t = W[:, :2], W[:, 2]
    M = np.kron(np.eye(4), R)
    if sizes == "abs":
        M[2:4, 2:4] = M[6:8, 6:8] = np.abs(R)
    elif sizes == "keep":
        M[2:4, 2:4] = M[6:8, 6:8] = np.eye(2)
    if d == 8:  # the official formula as written (BoT-SORT ``multi_gmc``): no symmetrisation
        new_means = means @ M.T
        new_means[:, :2] += t
        return new_means, M @ covs @ M.T
    if _kernels.ENABLED and _kernels.camera_motion9 is not None:  # T's block structure, compiled (~1e-16)
        return _kernels.camera_motion9(np.ascontiguousarray(means), np.ascontiguousarray(covs),
                                       np.ascontiguousarray(R), np.ascontiguousarray(t),
                                       np.ascontiguousarray(M[2:4, 2:4]))
    return _camera_motion9_numpy(means, covs, M, R, t)


def _camera_motion9_numpy(means: np.ndarray, covs: np.ndarray, M: np.ndarray, R: np.ndarray, t: np.ndarray,
                          ) -> tuple[np.ndarray, np.ndarray]:
    """The 9-state branch of :func:`camera_motion` in NumPy (checked input, N >= 1; ``M`` the 8-state map): the
    reference of ``kernels.camera_motion9``."""
    n = means.shape[0]
    v = means[:, 4:6]
    s = np.hypot(v[:, 0], v[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = v / np.where(s > 0, s, 1.0)[:, None]
    c = np.where(s > 0, np.hypot(*(u @ R.T).T), math.sqrt(abs(np.linalg.det(R))))
    T = np.zeros((n, 9, 9))
    T[:, :8, :8] = M
    T[:, 8, 8] = c
    new_means = np.einsum("nij,nj->ni", T, means)
    new_means[:, :2] += t
    new_covs = _sym(np.matmul(np.matmul(T, covs), np.swapaxes(T, 1, 2)))
    return new_means, new_covs


#: the name the evaluation used for the 8-state official step
kron_camera_motion = camera_motion


def _aabb_warp(m4: np.ndarray, warp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (cx, cy, w, h) through a 2x3 affine or 3x3 homography: the enclosing box of the warped corners,
    and its analytic Jacobian d(warped)/d(box) (N, 4, 4)."""
    H = np.asarray(warp, dtype=np.float64)
    if H.shape == (2, 3):
        H = np.vstack([H, [0.0, 0.0, 1.0]])
    if H.shape != (3, 3) or not np.all(np.isfinite(H)):
        raise ValueError(f"camera-motion warp must be a finite 2x3 affine or 3x3 homography; got shape {H.shape}")
    n = len(m4)
    # corners (N, 4, 2) and their derivative w.r.t. (cx, cy, w, h): d x_k = (1, 0, sx_k, 0), d y_k = (0, 1, 0, sy_k)
    corners = m4[:, None, :2] + _CORNER_SIGNS[None] * m4[:, None, 2:4]
    dcorner = np.zeros((4, 2, 4))
    dcorner[:, 0, 0] = 1.0
    dcorner[:, 1, 1] = 1.0
    dcorner[:, 0, 2] = _CORNER_SIGNS[:, 0]
    dcorner[:, 1, 3] = _CORNER_SIGNS[:, 1]
    hom = corners @ H[:, :2].T + H[:, 2]  # (N, 4, 3)
    s = hom[..., 2]
    if np.any(np.abs(s) <= 1e-12):
        raise ValueError("camera-motion warp maps a track corner to infinity")
    p = hom[..., :2] / s[..., None]  # (N, 4, 2)
    # d p / d corner = (H[:2,:2] - p H[2,:2]) / s   -> (N, 4, 2, 2)
    dp_dc = (H[None, None, :2, :2] - p[..., :, None] * H[None, None, 2, :2][..., None, :]) / s[..., None, None]
    dp = dp_dc @ dcorner[None]  # (N, 4, 2, 4)
    rows = np.arange(n)
    ix_min, ix_max = p[..., 0].argmin(1), p[..., 0].argmax(1)
    iy_min, iy_max = p[..., 1].argmin(1), p[..., 1].argmax(1)
    x1, x2 = p[rows, ix_min, 0], p[rows, ix_max, 0]
    y1, y2 = p[rows, iy_min, 1], p[rows, iy_max, 1]
    dx1, dx2 = dp[rows, ix_min, 0], dp[rows, ix_max, 0]
    dy1, dy2 = dp[rows, iy_min, 1], dp[rows, iy_max, 1]
    out = np.stack([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1], axis=1)
    jac = np.stack([(dx1 + dx2) / 2, (dy1 + dy2) / 2, dx2 - dx1, dy2 - dy1], axis=1)
    return out, jac


def aabb_camera_motion(means: np.ndarray, covs: np.ndarray, warp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """boxmot's warped-corner camera motion for (N, 8) or (N, 9) xywh means, batched (see the module docstring)."""
    means = np.asarray(means, dtype=np.float64)
    covs = np.asarray(covs, dtype=np.float64)
    if means.ndim != 2 or means.shape[1] not in (8, 9) or covs.shape != means.shape + (means.shape[1],):
        raise ValueError(f"means must be (N, 8|9) with covs (N, d, d); got {means.shape} and {covs.shape}")
    warp = np.asarray(warp, dtype=np.float64)
    ident = np.eye(3)[: warp.shape[0]] if warp.ndim == 2 else None
    if len(means) == 0 or (ident is not None and warp.shape == ident.shape and np.array_equal(warp, ident)):
        return means.copy(), covs.copy()
    mapped, jac = _aabb_warp(means[:, :4], warp)
    d = means.shape[1]
    T = np.zeros((len(means), d, d))
    T[:, :4, :4] = jac
    T[:, 4:8, 4:8] = jac
    if d == 9:
        jxy = jac[:, :2, :2]
        v = means[:, 4:6]
        speed = np.hypot(v[:, 0], v[:, 1])
        u = v / np.where(speed > 0, speed, 1.0)[:, None]
        ju = np.einsum("nij,nj->ni", jxy, u)
        c = np.where(speed > 0, np.hypot(ju[:, 0], ju[:, 1]), np.sqrt(np.abs(np.linalg.det(jxy))))
        T[:, 8, 8] = c
    out_m = means.copy()
    out_m[:, :4] = mapped
    out_m[:, 4:8] = np.einsum("nij,nj->ni", jac, means[:, 4:8])
    if d == 9:
        out_m[:, 8] = T[:, 8, 8] * means[:, 8]
    out_c = T @ covs @ np.swapaxes(T, 1, 2)
    out_c = 0.5 * (out_c + np.swapaxes(out_c, 1, 2))
    return out_m, out_c


def warp_tracks(tracks: Iterable[Any], warp: Any, formula: str = "kron", *, sizes: str = "rotate",
                skip_identity: bool = False) -> None:
    """Apply a camera motion to every track with a ``mean`` and ``covariance`` (others are skipped), in one batch.

    ``formula``: "kron" (:func:`camera_motion`, affine only; ``sizes`` as there) or "aabb"
    (:func:`aabb_camera_motion`, a homography allowed). ``skip_identity``: leave the tracks untouched when the
    (normalised) warp is exactly the identity. Each track's ``mean`` / ``covariance`` is replaced."""
    if formula not in CMC_FORMULAS:
        raise ValueError(f"formula must be one of {CMC_FORMULAS}; got {formula!r}")
    live = [t for t in tracks if t.mean is not None and t.covariance is not None]
    if not live:
        return
    means = np.stack([np.asarray(t.mean, dtype=np.float64) for t in live])
    covs = np.stack([np.asarray(t.covariance, dtype=np.float64) for t in live])
    if formula == "kron":
        warp = normalise_warp(warp)
        if skip_identity and is_identity(warp):
            return
        means, covs = camera_motion(means, covs, warp, sizes=sizes)
    else:
        means, covs = aabb_camera_motion(means, covs, warp)
    for t, m, c in zip(live, means, covs):
        t.mean, t.covariance = m, c
