"""The official MOT17 half-val tracking protocols of ByteTrack and BoT-SORT, as data.

Core data (no host, no evaluation): the adapters' official-protocol helpers and the evaluation both read it.
Sources: the official repositories' evaluation scripts.

ByteTrack (``tools/track.py`` and ``yolox/evaluators/mot_evaluator.py`` of ByteTrack)
    detector conf 0.01; ``track_thresh`` 0.6 (first association: score > 0.6; second: 0.1 < score < 0.6);
    new tracks at ``track_thresh + 0.1`` = 0.7; ``match_thresh`` 0.9 (score-fused IoU); ``track_buffer`` 30, 14 for
    MOT17-05 and 25 for MOT17-13 (a tracker built with ``frame_rate=30``, so the buffer is used as is); output rows kept
    when ``w*h > 100`` and not ``w/h > 1.6``; ``tracker.update`` skipped on frames without detections.
BoT-SORT (``tools/track.py`` of BoT-SORT)
    high 0.6, low 0.1, new 0.7 (= high + 0.1), ``match_thresh`` 0.8 (score-fused IoU, proximity gate 0.5), the same
    buffer overrides, ``fps=30``; camera motion from the precomputed ``GMC_files/MOT17_ablation`` files; no ReID here
    (we have no images); output rows kept when ``w*h > 10`` and not ``w/h > 1.6``.

Both evaluate with TrackEval on the val half (frames ``N//2+2 .. N`` renumbered from 1).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class Protocol:
    name: str
    """"bytetrack" or "botsort" (the host tracker family)."""
    track_high_thresh: float
    """Detections with score > this enter the first association."""
    track_low_thresh: float
    """Detections with low < score < high enter the second association (strict, as every implementation)."""
    new_track_thresh: float
    """Unmatched first-stage detections with score >= this start a new track (official: high + 0.1)."""
    match_thresh: float
    """First-association cost threshold (1 - IoU, score-fused)."""
    track_buffer: int
    """Frames a lost track is kept (at 30 fps; every tracker here is built with frame_rate=30 as the official code)."""
    buffer_overrides: Mapping[str, int] = field(default_factory=dict)
    """Per-sequence track_buffer, keyed by the sequence prefix (e.g. "MOT17-05")."""
    min_box_area: float = 100.0
    """Output rows are kept only when w*h > this (pixels^2)."""
    max_aspect_ratio: float | None = 1.6
    """Output rows with w/h > this are dropped (None: no aspect filter)."""
    skip_empty_frames: bool = True
    """Do not call the tracker on frames without any detection (the official evaluator's behaviour)."""
    camera_motion: bool = False
    """Apply the precomputed BoT-SORT camera motion (GMC files) after the Kalman prediction."""
    frame_rate: int = 30
    """Passed to the trackers (both official protocols build their trackers at 30 fps)."""

    def buffer_for(self, seq: str) -> int:
        for prefix, buf in self.buffer_overrides.items():
            if seq.startswith(prefix):
                return int(buf)
        return int(self.track_buffer)

    def filter_output(self, tlwh: np.ndarray) -> np.ndarray:
        """Boolean mask of output rows kept by the official filter; ``tlwh`` is (N, 4) ``x, y, w, h``."""
        tlwh = np.asarray(tlwh, dtype=np.float64).reshape(-1, 4)
        w, h = tlwh[:, 2], tlwh[:, 3]
        keep = w * h > self.min_box_area
        if self.max_aspect_ratio is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                keep &= ~(w / h > self.max_aspect_ratio)
        return keep

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "track_high_thresh": self.track_high_thresh,
            "track_low_thresh": self.track_low_thresh,
            "new_track_thresh": self.new_track_thresh,
            "match_thresh": self.match_thresh,
            "track_buffer": self.track_buffer,
            "buffer_overrides": dict(self.buffer_overrides),
            "min_box_area": self.min_box_area,
            "max_aspect_ratio": self.max_aspect_ratio,
            "skip_empty_frames": self.skip_empty_frames,
            "camera_motion": self.camera_motion,
            "frame_rate": self.frame_rate,
        }


_MOT17_BUFFERS = {"MOT17-05": 14, "MOT17-06": 14, "MOT17-13": 25, "MOT17-14": 25}

BYTETRACK_MOT17 = Protocol(
    name="bytetrack",
    track_high_thresh=0.6,
    track_low_thresh=0.1,
    new_track_thresh=0.7,
    match_thresh=0.9,
    track_buffer=30,
    buffer_overrides=_MOT17_BUFFERS,
    min_box_area=100.0,
    max_aspect_ratio=1.6,
)

BOTSORT_MOT17 = Protocol(
    name="botsort",
    track_high_thresh=0.6,
    track_low_thresh=0.1,
    new_track_thresh=0.7,
    match_thresh=0.8,
    track_buffer=30,
    buffer_overrides=_MOT17_BUFFERS,
    min_box_area=10.0,
    max_aspect_ratio=1.6,
    camera_motion=True,
)

PROTOCOLS = {"bytetrack": BYTETRACK_MOT17, "botsort": BOTSORT_MOT17}


def uavdt_protocol(base: Protocol) -> Protocol:
    """The same tracker settings for UAVDT vehicles: no pedestrian aspect filter (cars seen from above are wide),
    a minimum area of 10 px^2 (UAVDT objects are small), no camera-motion files (none exist for UAVDT)."""
    return Protocol(
        name=base.name,
        track_high_thresh=base.track_high_thresh,
        track_low_thresh=base.track_low_thresh,
        new_track_thresh=base.new_track_thresh,
        match_thresh=base.match_thresh,
        track_buffer=30,
        buffer_overrides={},
        min_box_area=10.0,
        max_aspect_ratio=None,
        skip_empty_frames=True,
        camera_motion=False,
    )
