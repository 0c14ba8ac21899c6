"""How a detector's output differs from the ground truth, per object over time: the statistics that
``simulator.DegradeParams.preset("correlated")`` is fitted to (measured on the MOT17 train half's detections).

Matching: in each frame the detections with ``score >= min_score`` are matched one-to-one to the scored ground-truth
boxes (MOT17: consider flag 1, class 1) by the Hungarian assignment on IoU, pairs below ``min_iou`` dropped. Each
ground-truth row is then *found* (matched) or *missed*, and each found row has a localisation error

    e = ( (cx_det - cx_gt) / w_gt,  (cy_det - cy_gt) / h_gt,  log(w_det / w_gt),  log(h_det / h_gt) ).

Statistics over a set of sequences (:func:`error_stats`):

* ``recall`` (found / ground-truth rows), ``precision`` (matched / detections);
* ``miss_persistence``: P(missed at t | missed at t-1) over consecutive frames of one object, and
  ``miss_run``: the mean length of a run of missed frames (frames between two found frames, or before / after);
* per error component: ``sd`` (1.4826 x the median absolute deviation about the median: robust to the few gross
  errors of partly occluded boxes) and ``ac1``, the lag-1 autocorrelation of the error along an object (both frames
  found), computed on errors clipped to the median +- 4 sd (the same robustness).

The same two statistics are given for the matched detections' scores, as ``score_sd`` and ``score_ac1`` of the
score's logit ``log(s / (1 - s))`` (scores clipped to [0.005, 0.995]): how much a found object's score varies, and
how much of that persists from one frame to the next (a score-based association cue needs the latter).

A white-noise error has ``ac1`` 0; a detector whose box sticks to the same wrong part of a person for several
frames has ``ac1`` near 1. The Kalman filter assumes the former.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
from scipy.optimize import linear_sum_assignment

COMPONENTS = ("cx", "cy", "logw", "logh")
#: the statistics' columns: the error components, then the matched detection's score logit
_COLUMNS = (*COMPONENTS, "score")

__all__ = ["COMPONENTS", "MatchedSequence", "read_gt", "match_sequence", "error_stats"]


def read_gt(gt_folder: str | Path, name: str) -> np.ndarray:
    """The scored ground-truth rows ``frame, id, x, y, w, h`` of ``<gt_folder>/<name>/gt/gt.txt`` (MOT format:
    rows with consider flag 1 and class 1, or every row of a file with fewer than 8 columns)."""
    path = Path(gt_folder) / name / "gt" / "gt.txt"
    g = np.loadtxt(path, delimiter=",", ndmin=2)
    if g.shape[1] < 6:
        raise ValueError(f"{path}: ground-truth rows need >= 6 columns 'frame,id,x,y,w,h'; got {g.shape[1]}")
    if g.shape[1] >= 8:
        g = g[(g[:, 6] == 1) & (g[:, 7] == 1)]
    return g[:, :6].copy()


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of (N, 4) and (M, 4) ``x, y, w, h`` boxes."""
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2[:, None], bx2) - np.maximum(a[:, None, 0], b[:, 0]), 0, None)
    ih = np.clip(np.minimum(ay2[:, None], by2) - np.maximum(a[:, None, 1], b[:, 1]), 0, None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + b[:, 2] * b[:, 3] - inter
    return inter / np.maximum(union, 1e-12)


@dataclass(frozen=True)
class MatchedSequence:
    """One sequence's ground truth and detections, matched."""

    gt: np.ndarray
    """(G, 6) ``frame, id, x, y, w, h``, sorted by id then frame."""
    det_of_gt: np.ndarray
    """(G,) index into the detection rows of each ground-truth row's match, -1 where missed."""
    gt_of_det: np.ndarray
    """(D,) the ground-truth id each detection row was matched to, -1 where unmatched (or below ``min_score``)."""
    n_dets: int
    """Detections with ``score >= min_score``."""


def match_sequence(gt: np.ndarray, dets: np.ndarray, min_iou: float = 0.5, min_score: float = 0.0) -> MatchedSequence:
    """Match detections ``frame, idx, x, y, w, h, score`` (D, 7) to ground-truth rows ``frame, id, x, y, w, h``
    frame by frame (see the module docstring)."""
    gt = np.asarray(gt, dtype=np.float64)
    dets = np.asarray(dets, dtype=np.float64)
    if gt.ndim != 2 or gt.shape[1] < 6 or dets.ndim != 2 or dets.shape[1] < 7:
        raise ValueError(f"gt must be (G, >=6) and dets (D, >=7); got {gt.shape} and {dets.shape}")
    gt = gt[np.lexsort((gt[:, 0], gt[:, 1]))]
    det_of_gt = np.full(len(gt), -1, np.int64)
    gt_of_det = np.full(len(dets), -1, np.int64)
    usable = dets[:, 6] >= min_score
    g_frames = gt[:, 0].astype(np.int64)
    d_frames = dets[:, 0].astype(np.int64)
    g_order = np.argsort(g_frames, kind="stable")
    d_order = np.argsort(d_frames, kind="stable")
    g_bounds = np.searchsorted(g_frames[g_order], np.unique(g_frames), side="left")
    for k, f in enumerate(np.unique(g_frames)):
        gi = g_order[g_bounds[k]: (g_bounds[k + 1] if k + 1 < len(g_bounds) else len(g_order))]
        lo, hi = np.searchsorted(d_frames[d_order], [f, f + 1])
        di = d_order[lo:hi]
        di = di[usable[di]]
        if not di.size:
            continue
        iou = _iou(gt[gi, 2:6], dets[di, 2:6])
        r, c = linear_sum_assignment(-iou)
        ok = iou[r, c] >= min_iou
        det_of_gt[gi[r[ok]]] = di[c[ok]]
        gt_of_det[di[c[ok]]] = gt[gi[r[ok]], 1].astype(np.int64)
    return MatchedSequence(gt, det_of_gt, gt_of_det, int(usable.sum()))


def _errors(m: MatchedSequence, dets: np.ndarray) -> np.ndarray:
    """(G, 5) localisation errors and score logit of the found rows (NaN where missed)."""
    g = m.gt
    e = np.full((len(g), 5), np.nan)
    f = m.det_of_gt >= 0
    d = dets[m.det_of_gt[f]]
    gw, gh = g[f, 4], g[f, 5]
    e[f, 0] = ((d[:, 2] + d[:, 4] / 2) - (g[f, 2] + gw / 2)) / gw
    e[f, 1] = ((d[:, 3] + d[:, 5] / 2) - (g[f, 3] + gh / 2)) / gh
    e[f, 2] = np.log(d[:, 4] / gw)
    e[f, 3] = np.log(d[:, 5] / gh)
    sc = np.clip(d[:, 6], 0.005, 0.995)
    e[f, 4] = np.log(sc / (1.0 - sc))
    return e


def error_stats(matched: Iterable[tuple[MatchedSequence, np.ndarray]]) -> dict[str, float]:
    """The statistics of the module docstring over ``(matched sequence, its detections)`` pairs."""
    found_rows = total_rows = matched_dets = n_dets = 0
    miss_pairs = miss_after_miss = runs = run_frames = 0
    errs, pairs = [], []
    for m, dets in matched:
        g = m.gt
        found = m.det_of_gt >= 0
        total_rows += len(g)
        found_rows += int(found.sum())
        matched_dets += int((m.gt_of_det >= 0).sum())
        n_dets += m.n_dets
        same = (g[1:, 1] == g[:-1, 1]) & (g[1:, 0] == g[:-1, 0] + 1)  # consecutive frames of one object
        prev_miss = ~found[:-1] & same
        miss_pairs += int(prev_miss.sum())
        miss_after_miss += int((prev_miss & ~found[1:]).sum())
        starts = ~found & np.r_[True, ~(same & ~found[:-1])]  # a miss not preceded by a miss of the same object
        runs += int(starts.sum())
        run_frames += int((~found).sum())
        e = _errors(m, dets)
        errs.append(e[found])
        both = same & found[:-1] & found[1:]
        pairs.append(np.stack([e[:-1][both], e[1:][both]], axis=1))  # (P, 2, 5)
    out = {"gt_rows": float(total_rows), "recall": found_rows / max(total_rows, 1),
           "precision": matched_dets / max(n_dets, 1),
           "miss_persistence": miss_after_miss / max(miss_pairs, 1), "miss_run": run_frames / max(runs, 1)}
    e = np.concatenate(errs) if errs else np.zeros((0, 5))
    p = np.concatenate(pairs) if pairs else np.zeros((0, 2, 5))
    for k, name in enumerate(_COLUMNS):
        med = np.median(e[:, k]) if len(e) else 0.0
        sd = 1.4826 * np.median(np.abs(e[:, k] - med)) if len(e) else 0.0
        out[f"{name}_sd"] = float(sd)
        if len(p) > 2 and sd > 0:
            a = np.clip(p[:, 0, k], med - 4 * sd, med + 4 * sd)
            b = np.clip(p[:, 1, k], med - 4 * sd, med + 4 * sd)
            out[f"{name}_ac1"] = float(np.corrcoef(a, b)[0, 1])
        else:
            out[f"{name}_ac1"] = float("nan")
    return out
