"""Image-free frame shift (SocialTrack+): the translation that every predicted track shares with the current
detections, estimated before the host's first association. A pure function of arrays; no host, no state.

The host's tracks are predicted to frame t. A shared error of those predictions (a camera that pans, jerks or
stops, which a host without camera-motion compensation cannot know about) moves every detection away from its
track by about the same offset, and the first association, which scores IoU, loses the matches. Before that
association the shift is estimated from pairs that are unambiguous anyway:

1. IoU between the predicted boxes of the *voting* tracks (the host's Tracked tracks, matched in the previous
   frame) and the detections; a pair (i, j) counts when j is i's best detection, i is j's best voting track, and
   their IoU is at least ``min_iou``.
2. Over the P pairs, the offsets ``e = c(det_j) - c(pred_i)`` (centres, pixels) give

       m = median(e)                          per axis (pixels)
       s = 1.4826 * || median(|e - m|) ||     robust spread: per-axis MAD, Gaussian-scaled (pixels)

3. The shift is accepted when every gate holds (a gate with parameter 0 is off):

       P >= min_pairs
       s <= coherence * ||m||                         the pairs agree on one motion
       ||m|| >= significance * 1.2533 * s / sqrt(P)   the median differs from 0 by that many standard errors
       ||m|| > 0                                      (always: a zero shift is not applied)

4. ``rounds`` > 1: the predicted boxes are moved by the accepted shift so far and steps 1-3 run again on the
   moved boxes (a large jump leaves few pairs above ``min_iou`` at first); the shifts add up.

``prior`` (a translation, pixels; the previous frame's accepted shift, since a camera that pans keeps panning):
the first round pairs the boxes moved by ``prior``, and its gates read the whole offset ``prior + m`` of those
pairs to their unmoved predictions (the spread is the same). Where that round fails, the search runs again
without the prior, so a prior can only add a shift that the pairs at the moved boxes support.

The caller moves every track's predicted centre by the total (position only). Independent motions (dancers,
crossing pedestrians) give incoherent offsets and fail the gates; a static camera with well-predicted tracks gives
offsets around 0 and fails the significance gate. Design and measurements: docs/plus.md.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

import socialtrack_plugins.kernels as _kernels

#: the compiled translation round (None without numba: the NumPy loop of :func:`frame_shift` runs, which is the
#: reference; tests set this to None to compare the two)
_translation_kernel = _kernels.translation_round if _kernels.ENABLED else None

__all__ = ["FrameShift", "frame_shift", "iou_matrix"]

_MAD_TO_STD = 1.4826  # 1 / Phi^-1(3/4): MAD -> standard deviation for Gaussian samples
_MEDIAN_SE = 1.2533  # sqrt(pi / 2): standard error of the median / standard error of the mean (Gaussian)


class FrameShift(NamedTuple):
    """What ``frame_shift`` returns."""

    shift: np.ndarray
    """(2,) the accepted translation (pixels; zeros when no round passed its gates)."""
    applied: bool
    """At least one round passed its gates."""
    pairs: int
    """Pairs of the last round that ran (0 without voters or detections)."""
    spread: float
    """Robust spread s of the last round (pixels; NaN without pairs)."""


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) IoU of ``x1, y1, x2, y2`` boxes ``a`` (N, 4) and ``b`` (M, 4); 0 where the union is empty."""
    ix = np.minimum(a[:, None, 2], b[None, :, 2])
    ix -= np.maximum(a[:, None, 0], b[None, :, 0])
    np.maximum(ix, 0.0, out=ix)
    iy = np.minimum(a[:, None, 3], b[None, :, 3])
    iy -= np.maximum(a[:, None, 1], b[None, :, 1])
    np.maximum(iy, 0.0, out=iy)
    ix *= iy  # the intersections
    union = ((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]))[:, None] + (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union -= ix
    np.maximum(union, 1e-300, out=union)  # an empty union has no intersection: 0 / tiny = 0
    ix /= union
    return ix


def _median_rows(x: np.ndarray) -> np.ndarray:
    """``np.median(x, axis=0)`` of a (P >= 1, 2) array, by one sort (the same values: the middle element, or the
    mean of the two middle ones)."""
    s = np.sort(x, axis=0)
    p = len(s)
    if p % 2:
        return s[p // 2]
    return (s[p // 2 - 1] + s[p // 2]) / 2.0


def _check_boxes(x, name: str) -> np.ndarray:
    b = np.asarray(x, dtype=np.float64)
    if b.size == 0:
        return b.reshape(0, 4)
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4) (x1, y1, x2, y2); got {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError(f"{name} contain NaN or inf")
    return b


def frame_shift(
    tracks_xyxy, dets_xyxy, *, min_iou: float = 0.3, min_pairs: int = 5, coherence: float = 0.0,
    significance: float = 0.0, rounds: int = 1, prior=None,
) -> FrameShift:
    """The shared translation of the voting tracks' predicted boxes ``tracks_xyxy`` (N, 4) onto the detections
    ``dets_xyxy`` (M, 4) (module docstring; pixels); ``prior`` (2,) a translation to start the search from (module
    docstring)."""
    trk = _check_boxes(tracks_xyxy, "tracks_xyxy")
    det = _check_boxes(dets_xyxy, "dets_xyxy")
    if not 0.0 < float(min_iou) <= 1.0:
        raise ValueError(f"min_iou must be in (0, 1]; got {min_iou!r}")
    if int(rounds) < 1:
        raise ValueError(f"rounds must be >= 1; got {rounds!r}")
    kw = dict(min_iou=min_iou, min_pairs=min_pairs, coherence=coherence, significance=significance, rounds=rounds)
    if prior is not None:
        start = np.asarray(prior, dtype=np.float64)
        if start.shape != (2,) or not np.isfinite(start).all():
            raise ValueError(f"prior must be a finite (2,) translation in pixels; got {prior!r}")
        if start.any():
            res = _search(trk, det, start, **kw)
            if res.applied:
                return res
    return _search(trk, det, np.zeros(2), **kw)


def _search(trk: np.ndarray, det: np.ndarray, start: np.ndarray, *, min_iou, min_pairs, coherence, significance,
            rounds) -> FrameShift:
    """The rounds of :func:`frame_shift` from the translation ``start`` (zeros: the plain search; otherwise the
    first round's gates read ``start`` plus its median)."""
    total = start.copy()
    applied, pairs, spread = False, 0, float("nan")
    if len(trk) == 0 or len(det) == 0:
        return FrameShift(np.zeros(2), applied, pairs, spread)
    kernel = _translation_kernel
    if kernel is not None:
        trk, det = np.ascontiguousarray(trk), np.ascontiguousarray(det)
    else:  # the centres the NumPy round reads
        det_c = 0.5 * (det[:, :2] + det[:, 2:])
    for _ in range(int(rounds)):
        if kernel is not None:  # the same round, compiled (kernels.py): pairs and medians; the gates are shared
            pairs, m0, m1, mx, my = kernel(trk, det, float(total[0]), float(total[1]), float(min_iou))
            if pairs == 0:
                spread = float("nan")
                break
            m = np.array([m0, m1])
        else:
            if not applied and not total.any():
                moved = trk
            else:
                moved = trk + np.array([total[0], total[1], total[0], total[1]])
            iou = iou_matrix(moved, det)
            best_det = iou.argmax(axis=1)
            best_trk = iou.argmax(axis=0)
            rows = np.arange(len(moved))
            keep = (best_trk[best_det] == rows) & (iou[rows, best_det] >= min_iou)
            pairs = int(keep.sum())
            if pairs == 0:
                spread = float("nan")
                break
            pc = 0.5 * (moved[keep, :2] + moved[keep, 2:])
            zc = det_c[best_det[keep]]
            e = zc - pc
            m = _median_rows(e)
            mx, my = _median_rows(np.abs(e - m))
        spread = _MAD_TO_STD * math.hypot(mx, my)
        # the gates read the whole offset: in the first round from the start (the prior's), later the round's own
        size = math.hypot(m[0], m[1]) if applied else math.hypot(m[0] + start[0], m[1] + start[1])
        ok = pairs >= max(1, int(min_pairs)) and size > 0
        if coherence > 0:
            ok = ok and spread <= coherence * size
        if significance > 0:
            ok = ok and size >= significance * _MEDIAN_SE * spread / np.sqrt(pairs)
        if not ok:
            break
        total = np.array([total[0] + m[0], total[1] + m[1]])
        applied = True
    return FrameShift(total if applied else np.zeros(2), applied, pairs, spread)
