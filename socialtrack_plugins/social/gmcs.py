"""Group Motion Compensation Strategy (GMCS), paper §3.D, Eq. 7-9 — a pure function of arrays.

Symbols (all in image pixels, one frame = one time step):

* low-quality track ``T`` (unmatched after the first association; N of them): ``T_p`` its centre and ``T_v`` its
  centre velocity in the current frame (the Kalman *prediction*, it has no detection), ``w`` its box width,
  ``T̄_p``, ``T̄_v`` its centre and velocity in the previous frame (the posterior recorded then);
* high-quality track ``T^H`` (matched in the first association, already updated this frame; M of them):
  ``T^H_p``, ``T^H_v`` its centre and velocity now, ``T̄^H_v`` its velocity in the previous frame.

"Position" is the box centre; "velocity" is the Kalman velocity of the centre, pixels / frame.

Eq. 7  ``D_sim = ||T_p - T^H_p|| / w``,   ``V_sim = 2 - cos(T_v, T^H_v)``  (so V_sim ∈ [1, 3])

Eq. 8  ``S(T, T^H) = -inf`` if ``V_sim >= 2`` else ``1 / (D_sim * V_sim)``.
       ``V_sim >= 2`` means ``cos <= 0``: tracks moving apart or perpendicular are never neighbours.
       ``T^H`` is a neighbour of ``T`` when ``S > threshold``.

Eq. 9  ``T_p,i = T̄_p + (T̄_v - T̄^H_v,i) + T^H_v,i`` — the group motion pattern: the relative velocity
       ``T̄_v - T̄^H_v,i`` of the previous frame is kept, so the low track moves by its neighbour's current
       velocity plus that offset; ``T^c = Σ_i T_p,i S_i / Σ_i S_i`` over the neighbours.
       Rewritten, ``T^c = T̄_p + T̄_v + Σ_i S_i (T^H_v,i - T̄^H_v,i) / Σ_i S_i``: a constant-velocity step of the
       low track, corrected by the similarity-weighted *change* of its neighbours' velocities (which carries,
       e.g., a camera pan or a group slowing down). The neighbours' positions only weight; GMCS never pulls a
       low track onto a neighbour's box.

Degenerate cases (defined here, tested in tests/social/test_gmcs.py):

* **Zero / tiny velocity** (standing pedestrians, parked cars): the cosine is undefined. A speed below
  ``min_speed`` (pixels / frame) counts as *standing*. Two standing tracks move alike (both still), so they
  get ``cos = 1`` (``V_sim = 1``); one standing and one moving do not share a motion pattern, so they get
  ``cos = 0`` (``V_sim = 2``, excluded by Eq. 8). Above ``min_speed`` the cosine is the usual one.
* **D_sim = 0** (co-located centres): Eq. 8 would give ``S = +inf`` and ``inf / inf`` in Eq. 9. ``D_sim`` is
  floored at ``min_distance`` (units of the low track's width) so ``S`` stays finite and a co-located
  neighbour simply dominates the weighted mean.
* **No matched tracks** (M = 0) or **no neighbour** for a track: ``has_neighbour`` is False and its ``centres``
  row is NaN; the caller falls back (STMP or nothing).
* **Previous-frame state unknown**: the caller supplies substitutes (see ``LowQualityHandler``):
  ``T̄^H_v = T^H_v`` (no velocity change known) and ``T̄_p = T_p - T_v``, ``T̄_v = T_v`` (so the constant-
  velocity step lands on the track's own prediction). ``GMCS`` itself requires finite inputs.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

import socialtrack_plugins.kernels as _kernels

#: the compiled :func:`compensate` (None without numba: the NumPy code below runs, which is the reference; tests
#: set this to None to compare the two)
_kernel = _kernels.gmcs_compensate if _kernels.ENABLED else None


class GMCSResult(NamedTuple):
    centres: np.ndarray
    """(N, 2) compensated centres ``T^c`` (Eq. 9); NaN where ``has_neighbour`` is False."""
    has_neighbour: np.ndarray
    """(N,) bool: at least one matched track with ``S > threshold``."""
    similarity: np.ndarray
    """(N, M) ``S(T, T^H)`` of Eq. 8 (``-inf`` where ``V_sim >= 2``)."""
    neighbours: np.ndarray
    """(N, M) bool: ``similarity > threshold``."""


def _vec(name: str, a, n: int | None, cols: int | None = 2) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    want_ndim = 1 if cols is None else 2
    if arr.ndim != want_ndim or (cols is not None and arr.shape[1] != cols) or (n is not None and arr.shape[0] != n):
        shape = f"({'N' if n is None else n},{'' if cols is None else f' {cols}'})"
        raise ValueError(f"{name} must have shape {shape}; got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite; got non-finite values")
    return arr


def _norms(v: np.ndarray) -> np.ndarray:
    """Row norms of (K, 2) vectors: ``sqrt(x^2 + y^2)``, the value ``np.linalg.norm(v, axis=1)`` computes."""
    x, y = v[:, 0], v[:, 1]
    return np.sqrt(x * x + y * y)


def _standing(norm: np.ndarray, min_speed: float) -> np.ndarray:
    st = norm < min_speed
    st |= norm == 0
    return st


def cosine_with_standing(a: np.ndarray, b: np.ndarray, min_speed: float) -> np.ndarray:
    """Pairwise cosine of velocities a (N,2) and b (M,2) -> (N,M), with the standing rule of the module
    docstring: both speeds < ``min_speed`` -> 1, exactly one -> 0. With ``min_speed = 0`` a zero vector still
    counts as standing (its direction is undefined)."""
    na, nb = _norms(a), _norms(b)
    sa, sb = _standing(na, min_speed), _standing(nb, min_speed)
    denom = np.where(sa, 1.0, na)[:, None] * np.where(sb, 1.0, nb)[None, :]
    # the dot products written out (not a BLAS product, whose rounding depends on the shape and the machine's
    # BLAS kernel): the compiled GMCS of kernels.py computes the same values to the bit
    cos = a[:, 0, None] * b[None, :, 0]
    cos += a[:, 1, None] * b[None, :, 1]
    cos /= denom
    np.maximum(cos, -1.0, out=cos)
    np.minimum(cos, 1.0, out=cos)
    np.copyto(cos, 0.0, where=sa[:, None] ^ sb[None, :])
    np.copyto(cos, 1.0, where=sa[:, None] & sb[None, :])
    return cos


def group_motion_compensation(
    low_pos,
    low_vel,
    low_width,
    low_prev_pos,
    low_prev_vel,
    high_pos,
    high_vel,
    high_prev_vel,
    *,
    threshold: float = 0.5,
    min_speed: float = 0.5,
    min_distance: float = 1e-2,
) -> GMCSResult:
    """Group motion compensation for N low-quality tracks against M matched tracks (Eq. 7-9).

    Parameters (pixels, pixels / frame; see the module docstring for the symbols)
    ----------
    low_pos, low_vel: (N, 2)
        ``T_p``, ``T_v``: current (predicted) centre and centre velocity of the low-quality tracks.
    low_width: (N,)
        ``w``: their box widths, > 0.
    low_prev_pos, low_prev_vel: (N, 2)
        ``T̄_p``, ``T̄_v``: their centre and velocity in the previous frame.
    high_pos, high_vel: (M, 2)
        ``T^H_p``, ``T^H_v``: centre and velocity of the matched tracks after this frame's update.
    high_prev_vel: (M, 2)
        ``T̄^H_v``: their velocity in the previous frame.
    threshold:
        Neighbour when ``S > threshold`` (``SocialTrackConfig.gmcs_similarity_threshold``).
    min_speed:
        Speeds below this (pixels / frame) are 'standing' (``SocialTrackConfig.gmcs_min_speed``).
    min_distance:
        Floor of ``D_sim`` in units of the low track's width (``SocialTrackConfig.gmcs_min_distance``), > 0.

    Returns
    -------
    GMCSResult(centres (N,2), has_neighbour (N,), similarity (N,M), neighbours (N,M)).
    """
    if not np.isfinite(threshold):
        raise ValueError(f"threshold must be finite; got {threshold!r}")
    if not (np.isfinite(min_speed) and min_speed >= 0):
        raise ValueError(f"min_speed must be >= 0 pixels/frame; got {min_speed!r}")
    if not (np.isfinite(min_distance) and min_distance > 0):
        raise ValueError(f"min_distance must be > 0 (units of the low track's width); got {min_distance!r}")
    low_pos = _vec("low_pos", low_pos, None)
    n = low_pos.shape[0]
    low_vel = _vec("low_vel", low_vel, n)
    low_width = _vec("low_width", low_width, n, cols=None)
    low_prev_pos = _vec("low_prev_pos", low_prev_pos, n)
    low_prev_vel = _vec("low_prev_vel", low_prev_vel, n)
    high_pos = _vec("high_pos", high_pos, None)
    m = high_pos.shape[0]
    high_vel = _vec("high_vel", high_vel, m)
    high_prev_vel = _vec("high_prev_vel", high_prev_vel, m)
    if not (low_width > 0).all():
        raise ValueError(f"low_width must be > 0 pixels; got {low_width[low_width <= 0][:5].tolist()}")
    return compensate(low_pos, low_vel, low_width, low_prev_pos, low_prev_vel, high_pos, high_vel, high_prev_vel,
                      threshold, min_speed, min_distance)


def compensate(low_pos: np.ndarray, low_vel: np.ndarray, low_width: np.ndarray, low_prev_pos: np.ndarray,
               low_prev_vel: np.ndarray, high_pos: np.ndarray, high_vel: np.ndarray, high_prev_vel: np.ndarray,
               threshold: float, min_speed: float, min_distance: float) -> GMCSResult:
    """:func:`group_motion_compensation` on input it has already checked (the handler checks its tracks once per
    frame): finite float arrays of the documented shapes, ``low_width > 0`` and valid parameters."""
    n, m = low_pos.shape[0], high_pos.shape[0]
    if n == 0 or m == 0:
        return GMCSResult(
            np.full((n, 2), np.nan), np.zeros(n, bool), np.full((n, m), -np.inf), np.zeros((n, m), bool)
        )
    if _kernel is not None:  # the same arithmetic in the same order, compiled (kernels.py)
        c = np.ascontiguousarray
        return GMCSResult(*_kernel(c(low_pos), c(low_vel), c(low_width), c(low_prev_pos), c(low_prev_vel),
                                   c(high_pos), c(high_vel), c(high_prev_vel), float(threshold), float(min_speed),
                                   float(min_distance)))

    # Eq. 7 (per-axis arithmetic: the same values as the norm of the (N, M, 2) difference array)
    dx = low_pos[:, 0, None] - high_pos[None, :, 0]
    dy = low_pos[:, 1, None] - high_pos[None, :, 1]
    dx *= dx
    dy *= dy
    dx += dy
    d_sim = np.sqrt(dx, out=dx)
    d_sim /= low_width[:, None]
    np.maximum(d_sim, min_distance, out=d_sim)
    v_sim = 2.0 - cosine_with_standing(low_vel, high_vel, min_speed)
    # Eq. 8
    d_sim *= v_sim
    with np.errstate(divide="ignore"):
        s = np.divide(1.0, d_sim, out=d_sim)
    np.copyto(s, -np.inf, where=v_sim >= 2.0)
    neighbours = s > threshold
    has = neighbours.any(axis=1)
    centres = np.full((n, 2), np.nan)
    if has.any():
        # Eq. 9, for the tracks with neighbours only
        rows = np.flatnonzero(has)
        t_pi = low_prev_pos[rows, None, :] + (low_prev_vel[rows, None, :] - high_prev_vel[None, :, :]) + high_vel[None]
        weights = np.where(neighbours[rows], s[rows], 0.0)
        centres[rows] = (weights[:, :, None] * t_pi).sum(axis=1) / weights.sum(axis=1)[:, None]
    return GMCSResult(centres, has, s, neighbours)


def GMCS(*args, **kwargs) -> GMCSResult:
    """Deprecated name of :func:`group_motion_compensation` (same arguments and result)."""
    import warnings

    warnings.warn("socialtrack_plugins GMCS() is deprecated; use group_motion_compensation()", DeprecationWarning,
                  stacklevel=2)
    return group_motion_compensation(*args, **kwargs)
