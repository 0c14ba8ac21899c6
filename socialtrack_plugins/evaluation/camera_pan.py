"""A synthetic camera pan laid over real sequences: a stand-in for a turning camera on training data.

The MOT17 train half has no sustained fast pan (BoT-SORT's camera-motion files: at most 26 px / frame, p90 under
10 px / frame on every sequence), so a setting chosen there is never tried on a camera that turns. ``pan_sequence``
moves every ground-truth box and every detection of a sequence by the same horizontal offset ``U(f)``, the image
motion of a camera yawing left and right, and drops the rows whose box centre leaves the image (objects leave at
one edge and come back as the camera turns back). Everything else (the detector's real misses, errors and scores)
is the sequence's own.

The offset profile: pans in alternating directions, each of displacement ``D`` pixels reached at a peak speed
``V`` pixels / frame, with raised-cosine ramps of ``ramp_s`` seconds at both ends and a rest of ``rest_s`` seconds
between pans; ``D`` and ``V`` are drawn per pair of pans (out and back, so the offset stays between 0 and
``D`` on the side of the first direction, drawn at random). The camera-motion warps (BoT-SORT's files) are composed with the pan, so that a host
which compensates camera motion sees the true total motion: ``x' = x + U`` gives
``x'_f = A_f x'_{f-1} + b_f + U(f) - A_f U(f-1)``.

The ranges (:class:`PanParams`) are image fractions, so a 640-pixel-wide sequence pans as far, relative to its
width, as a 1920-pixel one. How they were set is in ``docs/simulator.md`` ("The camera-pan stand-in").
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .datasets import SequenceData, write_seqinfo


@dataclass(frozen=True)
class PanParams:
    """The synthetic pan of :func:`pan_sequence` (module docstring). Speeds and displacements are fractions of the
    image width (per frame for speeds); times in seconds, converted with the sequence's frame rate."""

    speed: tuple[float, float] = (0.008, 0.02)
    """Range of the peak pan speed, image widths per frame (15-38 px / frame at 1920 px)."""
    displacement: tuple[float, float] = (0.2, 0.4)
    """Range of one pan's displacement, image widths."""
    ramp_s: float = 0.5
    """Duration of the raised-cosine speed-up and slow-down of a pan, seconds."""
    rest_s: tuple[float, float] = (1.0, 3.0)
    """Range of the still interval before each pan, seconds."""
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("speed", "displacement", "rest_s"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"PanParams.{name} must be a range (low, high) with 0 <= low <= high; "
                                 f"got {getattr(self, name)!r}")
        if not self.speed[0] > 0:
            raise ValueError(f"PanParams.speed must be > 0 image widths / frame; got {self.speed!r}")
        if not (np.isfinite(self.ramp_s) and self.ramp_s >= 0):
            raise ValueError(f"PanParams.ramp_s must be >= 0 seconds; got {self.ramp_s!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def pan_offsets(length: int, width: int, frame_rate: float, params: PanParams, name: str = "") -> np.ndarray:
    """The horizontal offsets ``U(f)`` in pixels of frames ``1..length`` (``(length,)``; ``U(1) = 0``), seeded by
    ``params.seed`` and the first 16 bytes of the sequence ``name``."""
    if length < 1 or width < 1 or not frame_rate > 0:
        raise ValueError(f"pan_offsets needs length >= 1, width >= 1 and frame_rate > 0; got {length}, {width}, "
                         f"{frame_rate}")
    seq_key = int.from_bytes(name.encode()[:16].ljust(16, b"\0"), "little") % (2**63)
    rng = np.random.default_rng([params.seed, seq_key])
    speed = np.zeros(length)  # pixels / frame of each frame step
    f, sign, pan = 0, (1.0 if rng.random() < 0.5 else -1.0), 0
    ramp = int(round(params.ramp_s * frame_rate))
    while f < length:
        f += int(round(rng.uniform(*params.rest_s) * frame_rate))
        if pan % 2 == 0:  # a new out-and-back pair
            v = rng.uniform(*params.speed) * width
            d = rng.uniform(*params.displacement) * width
        # the speed profile of one pan: ramp up, hold, ramp down; its sum is d
        up = 0.5 * (1 - np.cos(np.pi * (np.arange(ramp) + 0.5) / ramp)) if ramp else np.zeros(0)
        hold = max(int(np.floor((d - v * up.sum() * 2) / v)), 0)
        profile = v * np.concatenate([up, np.ones(hold), up[::-1]])
        profile *= d / profile.sum() if profile.sum() > 0 else 0.0
        seg = profile[: max(length - f, 0)]
        speed[f:f + len(seg)] = sign * seg
        f += len(profile)
        sign, pan = -sign, pan + 1
    return np.concatenate([[0.0], np.cumsum(speed[1:])])


def pan_sequence(seq: SequenceData, params: PanParams, workdir: str | Path) -> SequenceData:
    """``seq`` seen by a camera that pans (module docstring): ground truth written under ``workdir``, detections and
    warps moved; rows whose box centre leaves the image are dropped."""
    U = pan_offsets(seq.length, seq.width, seq.frame_rate, params, seq.name)
    workdir = Path(workdir)
    src = seq.gt_folder / seq.name / "gt" / "gt.txt"
    gt = np.loadtxt(src, delimiter=",", ndmin=2)
    gt[:, 2] += U[gt[:, 0].astype(int) - 1]
    keep = (gt[:, 2] + gt[:, 4] / 2 >= 0) & (gt[:, 2] + gt[:, 4] / 2 < seq.width)
    gt = gt[keep]
    dst = workdir / seq.name / "gt"
    dst.mkdir(parents=True, exist_ok=True)
    # frame, id, x, y, w, h, then (MOTChallenge) the consider flag, the class, the visibility
    fmt = (["%d", "%d"] + ["%.3f"] * 4 + ["%.6g"] * gt.shape[1])[: gt.shape[1]]
    np.savetxt(dst / "gt.txt", gt, delimiter=",", fmt=fmt)
    write_seqinfo(workdir, seq.name, seq.frame_rate, seq.length, seq.width, seq.height)
    dets = seq.detections.copy()
    dets[:, 2] += U[dets[:, 0].astype(int) - 1]
    cx = dets[:, 2] + dets[:, 4] / 2
    dets = dets[(cx >= 0) & (cx < seq.width)]
    warps = None
    if seq.warps is not None:
        warps = seq.warps.astype(float).copy()
        u = np.zeros((seq.length, 2))
        u[:, 0] = U
        prev = np.vstack([u[:1], u[:-1]])
        warps[:, :, 2] += u - np.einsum("fij,fj->fi", warps[:, :, :2], prev)
    return dataclasses.replace(seq, detections=dets, gt_folder=workdir, warps=warps)


def pan_sequences(seqs: Sequence[SequenceData], params: PanParams, workdir: str | Path) -> list[SequenceData]:
    """:func:`pan_sequence` of each sequence, ground truth under ``workdir``."""
    return [pan_sequence(s, params, workdir) for s in seqs]
