"""Shared pieces of the stand-in: an 8-state linear Kalman filter with the official noise formulas and the
association helpers of the official ``matching`` modules (written for the tests)."""
from __future__ import annotations

import lap
import numpy as np
import scipy.linalg

STD_POS = 1.0 / 20
STD_VEL = 1.0 / 160


class LinearKF:
    """Constant-velocity KF, state (x, y, a|w, h, vx, vy, va|vw, vh); ``layout`` "xyah" or "xywh"."""

    def __init__(self, layout: str) -> None:
        self.layout = layout
        self._motion_mat = np.eye(8)
        self._motion_mat[:4, 4:] = np.eye(4)
        self._update_mat = np.eye(4, 8)
        self._std_weight_position = STD_POS
        self._std_weight_velocity = STD_VEL

    # per-state noise stds as (N, 8) / (N, 4) arrays from the current boxes
    def _scales(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = boxes[:, 3]
        if self.layout == "xyah":
            return np.stack([h, h, np.full_like(h, np.nan), h], 1), h
        w = boxes[:, 2]
        return np.stack([w, h, w, h], 1), h

    def _initial_std(self, z: np.ndarray) -> np.ndarray:
        s, _ = self._scales(z[None])
        pos = 2 * STD_POS * s[0]
        vel = 10 * STD_VEL * s[0]
        if self.layout == "xyah":
            pos[2], vel[2] = 1e-2, 1e-5
        return np.r_[pos, vel]

    def initiate(self, measurement):
        z = np.asarray(measurement, dtype=np.float64)
        mean = np.r_[z, np.zeros(4)]
        return mean, np.diag(self._initial_std(z) ** 2)

    def _process_std(self, means: np.ndarray) -> np.ndarray:
        s, _ = self._scales(means[:, :4])
        pos, vel = STD_POS * s, STD_VEL * s
        if self.layout == "xyah":
            pos[:, 2], vel[:, 2] = 1e-2, 1e-5
        return np.concatenate([pos, vel], 1)

    def multi_predict(self, mean, covariance):
        mean = np.asarray(mean, dtype=np.float64)
        covariance = np.asarray(covariance, dtype=np.float64)
        std = self._process_std(mean)
        Q = np.zeros((len(mean), 8, 8))
        Q[:, np.arange(8), np.arange(8)] = std ** 2
        F = self._motion_mat
        return mean @ F.T, F @ covariance @ F.T + Q

    def predict(self, mean, covariance):
        m, P = self.multi_predict(np.asarray(mean)[None], np.asarray(covariance)[None])
        return m[0], P[0]

    def project(self, mean, covariance):
        s, _ = self._scales(np.asarray(mean, dtype=np.float64)[None, :4])
        std = STD_POS * s[0]
        if self.layout == "xyah":
            std[2] = 1e-1
        H = self._update_mat
        return H @ mean, H @ covariance @ H.T + np.diag(std ** 2)

    def update(self, mean, covariance, measurement):
        z, S = self.project(mean, covariance)
        chol = scipy.linalg.cho_factor(S, lower=True, check_finite=False)
        gain = scipy.linalg.cho_solve(chol, (covariance @ self._update_mat.T).T, check_finite=False).T
        new_mean = mean + (np.asarray(measurement, dtype=np.float64) - z) @ gain.T
        return new_mean, covariance - gain @ S @ gain.T

    def gating_distance(self, mean, covariance, measurements, only_position=False, metric="maha"):
        z, S = self.project(mean, covariance)
        if only_position:
            z, S = z[:2], S[:2, :2]
            measurements = measurements[:, :2]
        d = np.asarray(measurements) - z
        if metric == "gaussian":
            return np.sum(d * d, axis=1)
        L = np.linalg.cholesky(S)
        y = scipy.linalg.solve_triangular(L, d.T, lower=True, check_finite=False)
        return np.sum(y * y, axis=0)


# ---------------------------------------------------------------------------------------------------------- matching
def bbox_ious(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of tlbr boxes with the +1-pixel convention of cython_bbox.bbox_overlaps."""
    out = np.zeros((len(a), len(b)), dtype=np.float64)
    if out.size == 0:
        return out
    a = np.asarray(a, dtype=np.float64)[:, None, :]
    b = np.asarray(b, dtype=np.float64)[None, :, :]
    iw = np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]) + 1
    ih = np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]) + 1
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    area_a = (a[..., 2] - a[..., 0] + 1) * (a[..., 3] - a[..., 1] + 1)
    area_b = (b[..., 2] - b[..., 0] + 1) * (b[..., 3] - b[..., 1] + 1)
    return inter / (area_a + area_b - inter)


def iou_distance(atracks, btracks):
    if (len(atracks) > 0 and isinstance(atracks[0], np.ndarray)) or (
        len(btracks) > 0 and isinstance(btracks[0], np.ndarray)
    ):
        atlbrs, btlbrs = atracks, btracks
    else:
        atlbrs = [t.tlbr for t in atracks]
        btlbrs = [t.tlbr for t in btracks]
    return 1 - bbox_ious(np.reshape(atlbrs, (-1, 4)), np.reshape(btlbrs, (-1, 4)))


def fuse_score(cost_matrix, detections):
    if cost_matrix.size == 0:
        return cost_matrix
    scores = np.array([d.score for d in detections], dtype=np.float64)
    return 1 - (1 - cost_matrix) * scores[None, :]


def linear_assignment(cost_matrix, thresh):
    if cost_matrix.size == 0:
        return (np.empty((0, 2), dtype=int), tuple(range(cost_matrix.shape[0])),
                tuple(range(cost_matrix.shape[1])))
    _, x, y = lap.lapjv(cost_matrix, extend_cost=True, cost_limit=thresh)
    matches = np.asarray([[i, j] for i, j in enumerate(x) if j >= 0], dtype=int).reshape(-1, 2)
    return matches, np.where(x < 0)[0], np.where(y < 0)[0]
