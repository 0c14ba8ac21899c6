"""Evaluation sequences: detections, ground-truth location, camera motion — for MOT17 half-val (bundled) and UAVDT.

A :class:`SequenceData` carries everything one (row, sequence) job needs, as plain arrays, so it can be sent to a
worker process. Frames are 1-based and contiguous from 1 to ``length`` (the val half is renumbered from 1).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from socialtrack_plugins.data.mot import (
    MOT17_VAL_SEQUENCES,
    read_detections,
    read_gmc,
    read_seqinfo,
    split_half,
)

REPO_ROOT = Path(__file__).resolve().parents[2]
BUNDLED_MOT17 = REPO_ROOT / "benchmarks" / "data" / "MOT17"
SHARED_DATA = REPO_ROOT / ".." / "shared" / "data"


@dataclass(frozen=True)
class SequenceData:
    name: str
    """Sequence name as TrackEval sees it (e.g. "MOT17-02-FRCNN")."""
    length: int
    """Number of evaluated frames (1..length)."""
    frame_rate: float
    width: int
    height: int
    detections: np.ndarray
    """(M, 7) ``frame, idx, x, y, w, h, score`` with frames in 1..length."""
    gt_folder: Path
    """Folder holding ``<name>/gt/gt.txt`` (and ``seqinfo.ini``) for TrackEval."""
    warps: np.ndarray | None = None
    """(length, 2, 3) camera-motion warps, ``warps[f - 1]`` applied at frame f; None when there are none."""
    ignore_regions: np.ndarray | None = None
    """(K, 5) ``frame, x, y, w, h`` regions whose tracker output is dropped before scoring (UAVDT); None for MOT17."""
    benchmark: str = "MOT17"


def _seq_key(name: str) -> str:
    return name[:8]  # "MOT17-02"


def load_mot17(data: str | Path | None = None, sequences: Sequence[str] | None = None) -> list[SequenceData]:
    """MOT17 half-val sequences from ``data`` (default: the bundled ``benchmarks/data/MOT17``).

    Accepted layouts under ``data``:

    * the bundle: ``val_half/<seq>/{gt/gt.txt,seqinfo.ini}``, ``detections/yolox_x_ablation_valhalf/MOT17-XX.txt``
      (val-half frames numbered from 1), ``gmc/MOT17_ablation/GMC-MOT17-XX.txt``;
    * the full data: the same ``val_half`` GT, plus ``train/<seq>/seqinfo.ini`` and full-sequence
      ``detections/yolox_x_ablation/MOT17-XX.txt``, split here with the half rule (frames > N//2+1, renumbered).
    """
    root = Path(data) if data is not None else BUNDLED_MOT17
    if not (root / "val_half").is_dir():
        raise FileNotFoundError(f"{root}: no val_half/ folder (expected the MOT17 half-val layout, see benchmarks/data)")
    names = list(sequences) if sequences else list(MOT17_VAL_SEQUENCES)
    out = []
    for name in names:
        if name not in MOT17_VAL_SEQUENCES:
            raise ValueError(f"unknown MOT17 val-half sequence {name!r}; known: {list(MOT17_VAL_SEQUENCES)}")
        info = read_seqinfo(root / "val_half" / name)
        key = _seq_key(name)
        half_file = root / "detections" / "yolox_x_ablation_valhalf" / f"{key}.txt"
        full_file = root / "detections" / "yolox_x_ablation" / f"{key}.txt"
        if half_file.is_file():
            dets = read_detections(half_file)
        elif full_file.is_file():
            full = read_seqinfo(root / "train" / name)
            dets = split_half(read_detections(full_file), full.length, "val_half")
        else:
            raise FileNotFoundError(f"no YOLOX-X ablation detections for {name}: looked for {half_file} and {full_file}")
        if len(dets) and (dets[:, 0].min() < 1 or dets[:, 0].max() > info.length):
            raise ValueError(f"{name}: detection frames outside 1..{info.length}")
        gmc_file = root / "gmc" / "MOT17_ablation" / f"GMC-{key}.txt"
        warps = None
        if gmc_file.is_file():
            w = read_gmc(gmc_file)
            if len(w) < info.length:
                raise ValueError(f"{gmc_file}: {len(w)} warps for {info.length} frames")
            warps = w[: info.length]
        out.append(
            SequenceData(
                name=name,
                length=info.length,
                frame_rate=info.frame_rate,
                width=info.width,
                height=info.height,
                detections=dets,
                gt_folder=root / "val_half",
                warps=warps,
            )
        )
    return out


def slice_sequence(seq: SequenceData, num_frames: int, workdir: str | Path) -> SequenceData:
    """The first ``num_frames`` frames of ``seq``, with its ground truth cut to match and written under ``workdir``
    (TrackEval refuses GT rows beyond seqLength)."""
    if not 1 <= num_frames <= seq.length:
        raise ValueError(f"num_frames must be in 1..{seq.length}; got {num_frames}")
    workdir = Path(workdir)
    src = seq.gt_folder / seq.name / "gt" / "gt.txt"
    dst_dir = workdir / seq.name / "gt"
    dst_dir.mkdir(parents=True, exist_ok=True)
    lines = [ln for ln in src.read_text().splitlines() if ln and int(float(ln.split(",")[0])) <= num_frames]
    (dst_dir / "gt.txt").write_text("\n".join(lines) + "\n")
    (workdir / seq.name / "seqinfo.ini").write_text(
        "[Sequence]\n"
        f"name={seq.name}\nimDir=img1\nframeRate={seq.frame_rate:g}\nseqLength={num_frames}\n"
        f"imWidth={seq.width}\nimHeight={seq.height}\nimExt=.jpg\n"
    )
    dets = seq.detections[seq.detections[:, 0] <= num_frames]
    warps = None if seq.warps is None else seq.warps[:num_frames]
    ign = None
    if seq.ignore_regions is not None:
        ign = seq.ignore_regions[seq.ignore_regions[:, 0] <= num_frames]
    return SequenceData(
        name=seq.name,
        length=num_frames,
        frame_rate=seq.frame_rate,
        width=seq.width,
        height=seq.height,
        detections=dets,
        gt_folder=workdir,
        warps=warps,
        ignore_regions=ign,
        benchmark=seq.benchmark,
    )
