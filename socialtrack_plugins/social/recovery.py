"""Observation recovery (SocialTrack+ ``observation_recovery``): in the first association, a track that has missed
frames is scored against its last observed box as well as against its prediction, and the lower cost is kept. The
idea is OC-SORT's observation-centric recovery (Cao et al., CVPR 2023), which gives a lost track a second chance
at the box where it was last seen. Here it is folded into the host's first association rather than run as an extra
stage, because ByteTrack's lost tracks take part only in that association. This is an independent implementation.

``ObservationMemory`` keeps, per track id, the box ``(cx, cy, w, h)`` of the detection the track was last updated
with and the frame of that update. Every frame shift and camera-motion warp the pool gets afterwards moves the
stored centres too, so that a stored box stays in the current frame's coordinates (the sizes are kept). Before
the first association of frame ``f``:

* a track whose last observation is at frame ``f_o`` with ``f - f_o >= 2`` (it missed at least the previous frame)
  and, when ``max_gap`` > 0, ``f - f_o <= max_gap`` is *recoverable*;
* for a recoverable track ``i`` and a detection ``j`` the recovery cost is ``1 - IoU(o_i, d_j) * s_j`` where the
  host fuses the detection score ``s_j`` into its cost, else ``1 - IoU(o_i, d_j)``, in the host's own IoU;
* the association cost is ``min(c_ij, recovery_ij)`` on those rows and the host's ``c_ij`` elsewhere.

The host's gate (its match threshold on the cost) then applies unchanged.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from socialtrack_plugins.motion.cmc import is_identity, normalise_warp

__all__ = ["ObservationMemory", "recovery_cost"]


def recovery_cost(cost: np.ndarray, rows: np.ndarray, iou: np.ndarray, scores: np.ndarray | None = None,
                  leftover: float | None = None):
    """The first association's ``cost`` (N, M) with ``min(cost, 1 - iou * scores)`` on the track ``rows`` (K,) of
    the recoverable tracks; ``iou`` (K, M) of their last observed boxes with the detections, ``scores`` (M,) the
    detection scores where the host fuses them (None: ``1 - iou``). ``leftover``: the host's gate; when given, only
    the pairs of a recoverable track and a detection that both have no cost within the gate from the predictions
    are lowered. Returns ``(cost, lowered)``: a new array and the number of entries the recovery made lower."""
    cost = np.array(cost, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.int64).reshape(-1)
    iou = np.asarray(iou, dtype=np.float64)
    if cost.ndim != 2 or iou.shape != (len(rows), cost.shape[1]):
        raise ValueError(f"iou must be (len(rows), M) = ({len(rows)}, {cost.shape[-1]}); got {iou.shape}")
    if not len(rows) or not cost.shape[1]:
        return cost, 0
    if not np.isfinite(iou).all():
        raise ValueError("iou of the last observed boxes must be finite")
    sim = iou if scores is None else iou * np.asarray(scores, dtype=np.float64).reshape(1, -1)
    alt = 1.0 - sim
    lowered = alt < cost[rows]
    if leftover is not None:
        free_rows = (cost[rows] > leftover).all(axis=1)
        free_cols = (cost > leftover).all(axis=0)
        lowered &= free_rows[:, None] & free_cols[None, :]
    cost[rows] = np.where(lowered, alt, cost[rows])
    return cost, int(lowered.sum())


class ObservationMemory:
    """Per-track last observed box and its frame (module docstring).

    ``record`` once per frame, after the host's update, with every live track; ``translate`` / ``displace`` /
    ``apply_camera_motion`` with every move of the pool; ``query`` before the first association; ``reset`` per
    sequence. Ids that are not live at a ``record`` are forgotten."""

    def __init__(self, max_gap: int = 0) -> None:
        if isinstance(max_gap, bool) or not isinstance(max_gap, int) or max_gap < 0:
            raise ValueError(f"max_gap must be an int >= 0 frames (0 = the host's buffer); got {max_gap!r}")
        self.max_gap = max_gap
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self._ids: dict[int, int] = {}  # id -> row of _boxes / _frames
        self._boxes = np.zeros((0, 4))  # (K, 4) cx, cy, w, h in the current frame's coordinates
        self._frames = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self._ids)

    def record(self, ids: Sequence[int], frame: int, boxes_xyxy, observed) -> None:
        """The live tracks ``ids`` after frame ``frame``'s update: the (N, 4) ``x1, y1, x2, y2`` boxes of the
        detections the ``observed`` ones were updated with (rows of the others are not read)."""
        ids = [int(i) for i in ids]
        observed = np.asarray(observed, dtype=bool).reshape(-1)
        boxes = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4)
        if observed.shape != (len(ids),) or len(boxes) != len(ids):
            raise ValueError(f"record needs one box and one observed flag per track ({len(ids)}); got "
                             f"{len(boxes)} boxes and {observed.shape[0]} flags")
        if observed.any() and not np.isfinite(boxes[observed]).all():
            raise ValueError("observed boxes must be finite")
        keep_rows = [self._ids[i] for i in ids if i in self._ids]
        old_boxes, old_frames = self._boxes[keep_rows], self._frames[keep_rows]
        known = {i for i in ids if i in self._ids}
        self._ids = {i: r for r, i in enumerate(i for i in ids if i in known)}
        new = [k for k, i in enumerate(ids) if observed[k] and i not in known]
        self._boxes = np.concatenate([old_boxes, np.zeros((len(new), 4))])
        self._frames = np.concatenate([old_frames, np.zeros(len(new), dtype=np.int64)])
        for k in new:
            self._ids[ids[k]] = len(self._ids)
        rows = np.array([self._ids[ids[k]] for k in np.flatnonzero(observed)], dtype=np.int64)
        if len(rows):
            b = boxes[observed]
            self._boxes[rows] = np.column_stack([(b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2,
                                                 b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]])
            self._frames[rows] = int(frame)

    def translate(self, shift) -> None:
        """Move every stored centre by ``shift`` (2,) pixels (a frame shift)."""
        s = np.asarray(shift, dtype=np.float64).reshape(2)
        self._boxes[:, :2] += s

    def displace(self, move: Callable[[np.ndarray], np.ndarray]) -> None:
        """Move every stored centre by ``move(centres) -> (K, 2)`` displacements (a similarity frame shift)."""
        if len(self._boxes):
            self._boxes[:, :2] += np.asarray(move(self._boxes[:, :2].copy()), dtype=np.float64).reshape(-1, 2)

    def apply_camera_motion(self, warp) -> None:
        """Carry every stored centre by the camera motion ``warp`` (a (2, 3) affine, or a 3x3 matrix with last row
        ``[0, 0, 1]``); sizes are kept."""
        w = normalise_warp(warp)
        if len(self._boxes) and not is_identity(w):
            self._boxes[:, :2] = self._boxes[:, :2] @ w[:, :2].T + w[:, 2]

    def query(self, ids: Sequence[int], frame: int) -> tuple[np.ndarray, np.ndarray]:
        """For the tracks ``ids`` at frame ``frame``'s first association: ``(rows, boxes)``, the positions in
        ``ids`` of the recoverable tracks (module docstring) and their last observed boxes (K, 4) ``x1, y1, x2,
        y2``."""
        rows, found = [], []
        for k, i in enumerate(ids):
            r = self._ids.get(int(i))
            if r is None:
                continue
            gap = int(frame) - int(self._frames[r])
            if gap >= 2 and (self.max_gap == 0 or gap <= self.max_gap):
                rows.append(k)
                found.append(r)
        b = self._boxes[found]
        xyxy = np.column_stack([b[:, 0] - b[:, 2] / 2, b[:, 1] - b[:, 3] / 2, b[:, 0] + b[:, 2] / 2,
                                b[:, 1] + b[:, 3] / 2]) if len(b) else np.zeros((0, 4))
        return np.array(rows, dtype=np.int64), xyxy
