"""UAVDT sequences with simulated detections (our variant of the paper's Table 2).

No UAVDT detections (official or any detector's) are available, so the UAVDT rows run on **simulated detections**
(:mod:`.simulator`, preset "uavdt") built from the real UAVDT-M ground truth (``M*_gt.txt``; attributes from
``M*_gt_whole.txt``); every number produced with them is labelled as simulated. Sequences are cut to their first
``max_frames`` frames (default 300; the bundled subset holds exactly frames 1..300 of the 20 test and 10 of the 30
train sequences). Tracker outputs whose centre lies inside a UAVDT ignore region (``M*_gt_ignore.txt``) of that frame
are dropped before scoring, as the UAVDT toolkit ignores those areas.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from socialtrack_plugins.data.bundled import UAVDT_BUNDLED_FRAMES, uavdt_root

from .datasets import SequenceData, write_seqinfo
from .simulator import UAVDT_FPS, UAVDT_HEIGHT, UAVDT_WIDTH, SimulatorParams, simulate

__all__ = ["SimulatorParams", "load_uavdt_simulated", "simulate"]


def _read(path: Path) -> np.ndarray:
    if not path.is_file():
        raise FileNotFoundError(f"UAVDT file not found: {path}")
    if path.stat().st_size == 0:
        return np.zeros((0, 9))
    return np.loadtxt(path, delimiter=",", ndmin=2)


def load_uavdt_simulated(root: str | Path | None, workdir: str | Path, *, params: SimulatorParams | None = None,
                         sequences: Sequence[str] | None = None, split: str = "test") -> list[SequenceData]:
    """UAVDT ``split`` sequences with simulated detections; GT cut to ``params.max_frames`` written under
    ``workdir/<seq>/{gt/gt.txt,seqinfo.ini}`` (visibility column set to 1; all rows pedestrian-class 1 for
    TrackEval's MOTChallenge loader, which then evaluates every vehicle)."""
    params = params or SimulatorParams()
    bundled = root is None
    root = Path(root) if root is not None else uavdt_root()
    if bundled and (params.max_frames is None or params.max_frames > UAVDT_BUNDLED_FRAMES):
        raise ValueError(f"the bundled UAVDT subset holds frames 1..{UAVDT_BUNDLED_FRAMES} of each sequence; "
                         f"max_frames={params.max_frames} needs the full UAVDT data (--uavdt-root)")
    if split not in ("train", "test"):
        raise ValueError(f"UAVDT split must be 'train' or 'test'; got {split!r}")
    gt_dir = root / "UAV-benchmark-MOTD_v1.0" / "GT"
    split_file = root / f"{split}.txt"
    if not split_file.is_file():
        raise FileNotFoundError(f"UAVDT split list not found: {split_file}")
    in_split = split_file.read_text().split()
    names = list(sequences) if sequences else in_split
    unknown = [n for n in names if n not in in_split or not (gt_dir / f"{n}_gt.txt").is_file()]
    if unknown:
        where = "the bundled subset" if bundled else str(root)
        raise ValueError(f"unknown UAVDT sequence(s) {unknown} (not in the {split} split, or no <name>_gt.txt in "
                         f"{where}); the {split} split here: "
                         + " ".join(split_file.read_text().split()))
    workdir = Path(workdir)
    out = []
    for name in names:
        gt = _read(gt_dir / f"{name}_gt.txt")
        whole = _read(gt_dir / f"{name}_gt_whole.txt")
        ign = _read(gt_dir / f"{name}_gt_ignore.txt")
        length = int(whole[:, 0].max()) if len(whole) else int(gt[:, 0].max())
        if params.max_frames:
            length = min(length, int(params.max_frames))
        gt = gt[gt[:, 0] <= length]
        # attributes (out_of_view, occlusion) joined on (frame, id)
        attrs = np.ones((len(gt), 2))
        if len(whole):
            key_w = whole[:, 0].astype(np.int64) * 1_000_000 + whole[:, 1].astype(np.int64)
            key_g = gt[:, 0].astype(np.int64) * 1_000_000 + gt[:, 1].astype(np.int64)
            pos = {k: i for i, k in enumerate(key_w.tolist())}
            idx = np.array([pos.get(k, -1) for k in key_g.tolist()])
            ok = idx >= 0
            attrs[ok] = whole[idx[ok]][:, 6:8]
        dets = simulate(gt[:, :6], attrs, length, params, name)
        seq_dir = workdir / name
        (seq_dir / "gt").mkdir(parents=True, exist_ok=True)
        rows = np.column_stack([gt[:, :6], np.ones(len(gt)), np.ones(len(gt)), np.ones(len(gt))])
        np.savetxt(seq_dir / "gt" / "gt.txt", rows, fmt="%d,%d,%.2f,%.2f,%.2f,%.2f,%d,%d,%d")
        write_seqinfo(workdir, name, UAVDT_FPS, length, UAVDT_WIDTH, UAVDT_HEIGHT)
        regions = ign[ign[:, 0] <= length][:, [0, 2, 3, 4, 5]] if len(ign) else np.zeros((0, 5))
        out.append(SequenceData(name=name, length=length, frame_rate=UAVDT_FPS, width=UAVDT_WIDTH,
                                height=UAVDT_HEIGHT, detections=dets, gt_folder=workdir, warps=None,
                                ignore_regions=regions, benchmark="MOT17"))
    return out
