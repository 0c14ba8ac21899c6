"""Evaluation sequences: detections, ground-truth location, camera motion — MOT17 halves (bundled), any
MOTChallenge-layout folder (with its detections or simulated ones), and UAVDT (:mod:`.uavdt`).

A :class:`SequenceData` carries everything one (row, sequence) job needs, as plain arrays, so it can be sent to a
worker process. Frames are 1-based and contiguous from 1 to ``length`` (the val half is renumbered from 1).
"""
from __future__ import annotations

import re

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from socialtrack_plugins.data.mot import (
    MOT17_VAL_SEQUENCES,
    line_of,
    read_detections,
    read_gmc,
    read_seqinfo,
    split_half,
)

from socialtrack_plugins.data.bundled import MOT17_SPLITS, mot17_root

BUNDLED_MOT17 = mot17_root()
"""The bundled MOT17 folder (``benchmarks/data/MOT17``, installed as package data)."""
SPLITS = tuple(MOT17_SPLITS)
"""MOT17 splits the runner knows: "val-half" (reported figures) and "train-half" (choosing settings)."""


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


def load_mot17(data: str | Path | None = None, sequences: Sequence[str] | None = None,
               split: str = "val-half") -> list[SequenceData]:
    """MOT17 half sequences of ``split`` from ``data`` (default: the bundled data, ``benchmarks/data/MOT17``).

    ``split`` is "val-half" (frames ``N//2+2 .. N`` renumbered from 1; the split every reported table uses) or
    "train-half" (frames ``1 .. N//2+1``; the YOLOX-X ablation detector was trained on these frames, so its
    detections are cleaner there than on unseen data: use it to choose settings, not to report them).

    Accepted layouts under ``data``:

    * the bundle: ``val_half/<seq>/`` and ``train_half/<seq>/`` (``gt/gt.txt``, ``seqinfo.ini``),
      ``detections/yolox_x_ablation_{valhalf,trainhalf}/MOT17-XX.txt``, ``gmc/MOT17_{ablation,trainhalf}/``;
    * for the val half also the full data: the same ``val_half`` GT, plus ``train/<seq>/seqinfo.ini`` and
      full-sequence ``detections/yolox_x_ablation/MOT17-XX.txt``, split here with the half rule.
    """
    if split not in MOT17_SPLITS:
        raise ValueError(f"unknown MOT17 split {split!r}; known: {list(MOT17_SPLITS)}")
    gt_sub, det_sub, gmc_sub, _ = MOT17_SPLITS[split]
    root = Path(data) if data is not None else mot17_root()
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: {'is a file, not a folder' if root.exists() else 'no such folder'} "
                                "(expected the MOT17 half layout, see benchmarks/data)")
    if not (root / gt_sub).is_dir():
        raise FileNotFoundError(f"{root}: no {gt_sub}/ folder (expected the MOT17 half layout, see benchmarks/data)")
    names = list(sequences) if sequences else list(MOT17_VAL_SEQUENCES)
    unknown = [n for n in names if n not in MOT17_VAL_SEQUENCES]
    if unknown:
        raise ValueError(f"unknown MOT17 sequence(s) {unknown}; known: {list(MOT17_VAL_SEQUENCES)}")
    out = []
    for name in names:
        info = read_seqinfo(root / gt_sub / name)
        key = _seq_key(name)
        half_file = root / det_sub / f"{key}.txt"
        full_file = root / "detections" / "yolox_x_ablation" / f"{key}.txt"
        if half_file.is_file():
            dets = read_detections(half_file)
        elif split == "val-half" and full_file.is_file():
            full = read_seqinfo(root / "train" / name)
            dets = split_half(read_detections(full_file), full.length, "val_half")
        else:
            raise FileNotFoundError(f"no YOLOX-X ablation detections for {name} ({split}): looked for {half_file}"
                                    + (f" and {full_file}" if split == "val-half" else ""))
        if len(dets) and (dets[:, 0].min() < 1 or dets[:, 0].max() > info.length):
            raise ValueError(f"{name}: detection frames outside 1..{info.length}")
        gmc_file = root / gmc_sub / f"GMC-{key}.txt"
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
                gt_folder=root / gt_sub,
                warps=warps,
            )
        )
    return out


def write_seqinfo(folder: str | Path, name: str, frame_rate: float, length: int, width: int, height: int) -> None:
    """``<folder>/<name>/seqinfo.ini`` in the MOTChallenge layout, as TrackEval reads it (``seqLength``)."""
    (Path(folder) / name).mkdir(parents=True, exist_ok=True)
    (Path(folder) / name / "seqinfo.ini").write_text(
        "[Sequence]\n"
        f"name={name}\nimDir=img1\nframeRate={frame_rate:g}\nseqLength={length}\n"
        f"imWidth={width}\nimHeight={height}\nimExt=.jpg\n"
    )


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
    write_seqinfo(workdir, seq.name, seq.frame_rate, num_frames, seq.width, seq.height)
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


# ------------------------------------------------------------------------------------------------------------------
# any MOTChallenge-layout folder
# ------------------------------------------------------------------------------------------------------------------
def _gmc_file(gmc_dir: Path, name: str) -> Path | None:
    """``GMC-<name>.txt``, else ``GMC-<name without its detector suffix>.txt`` (``MOT17-02-FRCNN`` -> ``MOT17-02``),
    else the name with a hyphen before its trailing digits (BoT-SORT's ``GMC-dancetrack-0005.txt`` for
    ``dancetrack0005``)."""
    digits = re.match(r"^(.*?[^\d-])(\d+)$", name)
    hyphenated = (f"{digits.group(1)}-{digits.group(2)}",) if digits else ()
    for cand in (name, name.rsplit("-", 1)[0], *hyphenated):
        path = gmc_dir / f"GMC-{cand}.txt"
        if path.is_file():
            return path
    return None


def _check_boxes(rows: np.ndarray, path: Path, length: int, what: str) -> None:
    if not len(rows):
        return
    bad = np.flatnonzero((rows[:, 0] < 1) | (rows[:, 0] > length) | (rows[:, 0] != np.round(rows[:, 0])))
    if bad.size:
        raise ValueError(f"{path}:{line_of(path, int(bad[0]))}: row {bad[0] + 1}: {what} frame {rows[bad[0], 0]:g} "
                         f"outside 1..{length} (seqLength)")
    bad = np.flatnonzero((rows[:, 4] <= 0) | (rows[:, 5] <= 0))
    if bad.size:
        raise ValueError(f"{path}:{line_of(path, int(bad[0]))}: row {bad[0] + 1}: {what} box with w or h <= 0 "
                         f"({rows[bad[0], 4]:g} x {rows[bad[0], 5]:g})")


GT_CLASSES = range(1, 14)
"""The MOTChallenge ground-truth classes TrackEval accepts (1 pedestrian .. 13 crowd)."""


def _check_gt(gt: np.ndarray, path: Path) -> None:
    """What TrackEval would refuse only after tracking: no rows, fewer than 8 columns
    (``frame,id,x,y,w,h,consider_flag,class[,visibility]``), an id twice in one frame, a class outside 1..13."""
    if not len(gt):
        raise ValueError(f"{path}: empty: no ground-truth rows (a sequence needs its ground truth to be scored)")
    if gt.shape[1] < 8:
        raise ValueError(f"{path}:{line_of(path, 0)}: {gt.shape[1]} columns; TrackEval needs at least 8: "
                         "frame,id,x,y,w,h,consider_flag,class[,visibility]")
    bad = np.flatnonzero(gt[:, 1] != np.round(gt[:, 1]))
    if bad.size:
        raise ValueError(f"{path}:{line_of(path, int(bad[0]))}: id {gt[bad[0], 1]:g} is not an integer")
    order = np.lexsort((gt[:, 1], gt[:, 0]))  # stable: equal keys keep the file's order
    same = (gt[order[1:], 0] == gt[order[:-1], 0]) & (gt[order[1:], 1] == gt[order[:-1], 1])
    if same.any():
        k = np.flatnonzero(same)
        later = order[k + 1]
        j = int(np.argmin(later))
        first, again = int(order[k[j]]), int(later[j])
        raise ValueError(f"{path}:{line_of(path, again)}: duplicate (frame, id) = ({gt[again, 0]:g}, "
                         f"{gt[again, 1]:g}) (also on line {line_of(path, first)}); TrackEval needs one row per id "
                         "and frame")
    cls = gt[:, 7]
    bad = np.flatnonzero((cls != np.round(cls)) | (cls < GT_CLASSES.start) | (cls >= GT_CLASSES.stop))
    if bad.size:
        raise ValueError(f"{path}:{line_of(path, int(bad[0]))}: class {cls[bad[0]]:g} is not a MOTChallenge class "
                         "(an integer 1..13, column 8)")


_SEQUENCE_PARTS = ("seqinfo.ini", "gt", "det", "img1")
"""What makes a sub-folder of a MOTChallenge root a sequence folder (it must then hold a ``seqinfo.ini``)."""


def load_mot_folder(root: str | Path, *, dets: str | Path | None = None, gmc: str | Path | None = None,
                    sequences: Sequence[str] | None = None, simulate: Any = None,
                    benchmark: str = "MOT17") -> list[SequenceData]:
    """Every sequence of a MOTChallenge-layout folder: ``root/<seq>/{seqinfo.ini, gt/gt.txt, det/det.txt}``.

    ``dets``: a folder of per-sequence files ``<seq>.txt`` used instead of ``det/det.txt``. Detection rows are
    ``frame, id(-1), x, y, w, h, score, ...``. ``gmc``: a folder of BoT-SORT camera-motion files ``GMC-<seq>.txt``
    (absent: no file camera motion). ``simulate``: build the detections from the ground truth with the seeded
    simulator (:mod:`.simulator`) instead of reading any (for datasets that ship no detector output); ground-truth
    rows with consider flag 0 are not simulated. Every file is read and checked here, before any job runs: a missing
    or malformed file raises naming the file (and the line).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"--data {root}: not a folder")
    found = sorted(p.name for p in root.iterdir()
                   if p.is_dir() and any((p / part).exists() for part in _SEQUENCE_PARTS))
    if not found:
        raise FileNotFoundError(f"--data {root}: no sequence folder with a seqinfo.ini (MOTChallenge layout "
                                "<root>/<seq>/{seqinfo.ini,gt/gt.txt,det/det.txt})")
    names = list(sequences) if sequences else found
    unknown = [n for n in names if n not in found]
    if unknown:
        raise ValueError(f"unknown sequence(s) {unknown} in {root}; found: {found}")
    for name in names:  # a sequence folder is never skipped: the table would cover part of the data
        if not (root / name / "seqinfo.ini").is_file():
            raise FileNotFoundError(f"{root / name / 'seqinfo.ini'}: missing; every sequence folder of --data needs "
                                    "one (name, frameRate, seqLength, imWidth, imHeight under [Sequence]), or name "
                                    "the others with --sequences")
    dets_dir = Path(dets) if dets is not None else None
    gmc_dir = Path(gmc) if gmc is not None else None
    for label, d in (("--dets", dets_dir), ("--gmc", gmc_dir)):
        if d is not None and not d.is_dir():
            raise FileNotFoundError(f"{label} {d}: not a folder")
    if simulate is not None:
        from .simulator import simulate as _simulate
    from socialtrack_plugins.data.mot import read_gt

    out = []
    for name in names:
        seq_dir = root / name
        info = read_seqinfo(seq_dir)  # errors name the file and line
        gt_path = seq_dir / "gt" / "gt.txt"
        gt = read_gt(gt_path)
        _check_gt(gt, gt_path)
        _check_boxes(gt, gt_path, info.length, "ground-truth")
        if simulate is not None:
            keep = gt[:, 6] != 0 if gt.shape[1] > 6 else np.ones(len(gt), bool)
            det_rows = _simulate(gt[keep][:, :6], None, info.length, simulate, name, info.width, info.height)
            det_path = gt_path
        else:
            det_path = dets_dir / f"{name}.txt" if dets_dir is not None else seq_dir / "det" / "det.txt"
            if not det_path.is_file():
                raise FileNotFoundError(f"{name}: detections not found: {det_path} (or pass --simulate-dets)")
            det_rows = read_detections(det_path)
            _check_boxes(det_rows, det_path, info.length, "detection")
        warps = None
        if gmc_dir is not None:
            gmc_path = _gmc_file(gmc_dir, name)
            if gmc_path is None:
                raise FileNotFoundError(f"{name}: no camera-motion file GMC-{name}.txt in --gmc {gmc_dir}")
            w = read_gmc(gmc_path)
            if len(w) < info.length:
                raise ValueError(f"{gmc_path}: {len(w)} warps for {info.length} frames")
            warps = w[: info.length]
        out.append(SequenceData(name=name, length=info.length, frame_rate=info.frame_rate, width=info.width,
                                height=info.height, detections=det_rows, gt_folder=root, warps=warps,
                                benchmark=benchmark))
    return out


def degrade_sequences(seqs: Sequence[SequenceData], seed: int = 0, model: str = "iid") -> list[SequenceData]:
    """The sequences with their real detections made worse (``--degrade-dets``, ``--degrade-model``:
    :func:`.simulator.degrade` with ``DegradeParams.preset(model, seed=seed)``; the correlated model reads each
    sequence's ground truth from its ``gt_folder``)."""
    import dataclasses

    from .detection_stats import read_gt
    from .simulator import DegradeParams, degrade

    params = DegradeParams.preset(model, seed=seed)
    return [dataclasses.replace(s, detections=degrade(s.detections, params, s.name, s.width, s.height,
                                                      gt=read_gt(s.gt_folder, s.name) if params.correlated else None))
            for s in seqs]
