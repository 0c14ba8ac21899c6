"""COCO-style detection mAP (our implementation; checked against pycocotools and a hand case in the tests).

Per class and IoU threshold ``t`` in {0.50, 0.55, ..., 0.95}: detections of all images are ranked by score
(stable sort); in each image, in score order, a detection is a true positive when the unmatched ground-truth box
of the same class with the largest IoU has IoU >= t (that box becomes matched), else a false positive. Precision
is made monotone (running maximum from the right) and read at the 101 recall points 0, 0.01, ..., 1 (COCO's
interpolation; a recall point beyond the largest recall counts 0). AP50 is the value at t = 0.5, AP50-95 the mean
over the ten thresholds; mAP is the mean over classes that have ground truth. No area ranges, crowd or ignore
regions, and no per-image detection cap (pycocotools' ``maxDets=100`` agrees when images have <= 100 detections).
"""
from __future__ import annotations

import numpy as np

IOU_THRESHOLDS = np.linspace(0.5, 0.95, 10)
RECALL_POINTS = np.linspace(0.0, 1.0, 101)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) IoU of xyxy boxes."""
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.clip(rb - lt, 0, None).prod(-1)
    area_a = np.clip(a[:, 2:] - a[:, :2], 0, None).prod(-1)
    area_b = np.clip(b[:, 2:] - b[:, :2], 0, None).prod(-1)
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def _match_image(det_boxes, gt_boxes, thresholds):
    """TP flags (T, N) for detections already sorted by descending score."""
    n, m = len(det_boxes), len(gt_boxes)
    tp = np.zeros((len(thresholds), n), bool)
    if n == 0 or m == 0:
        return tp
    ious = iou_matrix(det_boxes, gt_boxes)
    for ti, t in enumerate(thresholds):
        taken = np.zeros(m, bool)
        for d in range(n):
            cand = np.where(taken, -1.0, ious[d])
            j = int(np.argmax(cand))
            if cand[j] >= t:  # pycocotools: best unmatched gt with IoU >= t
                taken[j] = True
                tp[ti, d] = True
    return tp


def average_precision(tp: np.ndarray, scores: np.ndarray, num_gt: int) -> np.ndarray:
    """AP per threshold row of ``tp`` (T, N) with COCO 101-point interpolation."""
    if num_gt == 0:
        return np.full(tp.shape[0], np.nan)
    order = np.argsort(-scores, kind="mergesort")
    tp = tp[:, order]
    ctp = np.cumsum(tp, 1)
    cfp = np.cumsum(~tp, 1)
    out = np.zeros(tp.shape[0])
    for i in range(tp.shape[0]):
        rec = ctp[i] / num_gt
        prec = ctp[i] / np.maximum(ctp[i] + cfp[i], np.finfo(np.float64).eps)
        prec = np.maximum.accumulate(prec[::-1])[::-1]
        idx = np.searchsorted(rec, RECALL_POINTS, side="left")
        q = np.zeros(len(RECALL_POINTS))
        ok = idx < len(prec)
        q[ok] = prec[idx[ok]]
        out[i] = q.mean()
    return out


def evaluate_map(detections: list[np.ndarray], ground_truth: list[np.ndarray], num_classes: int) -> dict:
    """mAP over a list of images.

    ``detections[i]``: (N, 6) ``x1, y1, x2, y2, score, cls``; ``ground_truth[i]``: (M, 5) ``cls, x1, y1, x2, y2``.
    Returns ``{"map50", "map50_95", "ap50_per_class", "ap_per_class", "num_gt_per_class"}``.
    """
    if len(detections) != len(ground_truth):
        raise ValueError(f"{len(detections)} detection arrays but {len(ground_truth)} ground-truth arrays")
    T = len(IOU_THRESHOLDS)
    ap = np.full((num_classes, T), np.nan)
    n_gt = np.zeros(num_classes, int)
    for c in range(num_classes):
        tps, scs = [], []
        for det, gt in zip(detections, ground_truth):
            det = np.asarray(det, np.float64).reshape(-1, 6)
            gt = np.asarray(gt, np.float64).reshape(-1, 5)
            d = det[det[:, 5] == c]
            g = gt[gt[:, 0] == c, 1:5]
            n_gt[c] += len(g)
            if len(d) == 0:
                continue
            d = d[np.argsort(-d[:, 4], kind="mergesort")]
            tps.append(_match_image(d[:, :4], g, IOU_THRESHOLDS))
            scs.append(d[:, 4])
        if n_gt[c] == 0:
            continue
        if not tps:
            ap[c] = 0.0
            continue
        ap[c] = average_precision(np.concatenate(tps, 1), np.concatenate(scs), int(n_gt[c]))
    valid = n_gt > 0
    return {
        "map50": float(np.nanmean(ap[valid, 0])) if valid.any() else float("nan"),
        "map50_95": float(np.nanmean(ap[valid].mean(1))) if valid.any() else float("nan"),
        "ap50_per_class": ap[:, 0].tolist(),
        "ap_per_class": ap.mean(1).tolist(),
        "num_gt_per_class": n_gt.tolist(),
    }
